// Factory of the linear solver back ends, and the helpers they share (solver_detail.h).
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "solver_detail.h"

namespace kappa {

std::vector<std::string> linear_solver_names() { return {"cholmod", "ldlt", "cg", "pcg"}; }

std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& options) {
  if (options.name == "cholmod") return detail::make_cholmod_solver(options);
  if (options.name == "ldlt") return detail::make_ldlt_solver(options);
  if (options.name == "cg") return detail::make_cg_solver(options);
  if (options.name == "pcg") return detail::make_pcg_solver(options);
  throw SolverError(fmt::format("unknown linear solver '{}'; valid names: {}", options.name,
                                detail::join_names(linear_solver_names())));
}

namespace detail {

std::string join_names(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

void validate_pattern(const SparsePattern& p) {
  if (p.n < 0) throw SolverError(fmt::format("sparse pattern: negative size n = {}", p.n));
  if (p.col_start.size() != static_cast<std::size_t>(p.n) + 1)
    throw SolverError(fmt::format("sparse pattern: col_start has {} entries, expected n + 1 = {}",
                                  p.col_start.size(), p.n + 1));
  if (p.col_start.front() != 0)
    throw SolverError("sparse pattern: col_start[0] must be 0");
  if (static_cast<std::int64_t>(p.col_start.back()) != p.nnz())
    throw SolverError(fmt::format("sparse pattern: col_start[n] = {} but row_index has {} entries",
                                  p.col_start.back(), p.nnz()));
  for (int j = 0; j < p.n; ++j) {
    const int begin = p.col_start[j], end = p.col_start[j + 1];
    if (end < begin)
      throw SolverError(fmt::format("sparse pattern: col_start decreases at column {}", j));
    if (begin == end || p.row_index[begin] != j)
      throw SolverError(fmt::format(
          "sparse pattern: column {} does not start with its diagonal entry", j));
    for (int k = begin + 1; k < end; ++k) {
      const int row = p.row_index[k];
      if (row >= p.n)
        throw SolverError(fmt::format("sparse pattern: row {} out of range in column {} (n = {})",
                                      row, j, p.n));
      if (row <= p.row_index[k - 1])
        throw SolverError(fmt::format(
            "sparse pattern: rows of column {} are not strictly ascending below the diagonal "
            "(row {} after {})",
            j, row, p.row_index[k - 1]));
    }
  }
}

void check_value_count(const char* who, const SparsePattern& pattern,
                       std::span<const double> values) {
  if (static_cast<std::int64_t>(values.size()) != pattern.nnz())
    throw SolverError(fmt::format("{}: factorize got {} values for a pattern with {} entries",
                                  who, values.size(), pattern.nnz()));
}

std::int64_t first_non_finite(std::span<const double> values) {
  for (std::size_t k = 0; k < values.size(); ++k)
    if (!std::isfinite(values[k])) return static_cast<std::int64_t>(k);
  return -1;
}

int column_of_entry(const SparsePattern& pattern, std::int64_t entry) {
  // Last column whose start is <= entry.
  auto it = std::upper_bound(pattern.col_start.begin(), pattern.col_start.end(), entry);
  return static_cast<int>(it - pattern.col_start.begin()) - 1;
}

double diagonal_scale(const SparsePattern& pattern, std::span<const double> values) {
  double scale = 0.0;
  for (int j = 0; j < pattern.n; ++j)
    scale = std::max(scale, std::abs(values[pattern.col_start[j]]));
  return scale > 0.0 ? scale : 1.0;
}

std::vector<double> shift_schedule(double scale) {
  std::vector<double> shifts;
  for (int exponent = -10; exponent <= 0; exponent += 2)
    shifts.push_back(scale * std::pow(10.0, exponent));  // pow(10, 0) == 1 exactly
  return shifts;
}

std::string shift_message(int column, double shift, bool ok) {
  const std::string where = column >= 0 ? fmt::format(" at column {}", column) : std::string();
  return ok ? fmt::format("not positive definite{}; shifted by {:.3g}", where, shift)
            : fmt::format("not positive definite{}; failed even with shift {:.3g}", where, shift);
}

FullPattern full_pattern(const SparsePattern& pattern) {
  const int n = pattern.n;
  FullPattern f;
  f.start.assign(n + 1, 0);
  for (int j = 0; j < n; ++j)
    for (int k = pattern.col_start[j]; k < pattern.col_start[j + 1]; ++k) {
      ++f.start[j + 1];
      if (pattern.row_index[k] != j) ++f.start[pattern.row_index[k] + 1];
    }
  for (int j = 0; j < n; ++j) f.start[j + 1] += f.start[j];
  f.index.assign(f.start[n], 0);
  f.lower_slot.assign(pattern.nnz(), -1);
  f.upper_slot.assign(pattern.nnz(), -1);
  // Visiting lower columns in ascending order fills each full column with its upper rows
  // (< j, from earlier columns) before its own lower rows (>= j): indices stay sorted.
  std::vector<std::int64_t> next(f.start.begin(), f.start.end() - 1);
  for (int j = 0; j < n; ++j)
    for (int k = pattern.col_start[j]; k < pattern.col_start[j + 1]; ++k) {
      const int i = pattern.row_index[k];
      if (i != j) {
        f.upper_slot[k] = next[i];
        f.index[next[i]++] = j;
      }
      f.lower_slot[k] = next[j];
      f.index[next[j]++] = i;
    }
  return f;
}

FactorResult load_full(const char* who, const SparsePattern& pattern, const FullPattern& f,
                       std::span<const double> values, double* full) {
  const FactorResult result = check_diagonal(who, pattern, values);
  if (!result.ok) return result;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, values.size(), 1 << 14),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t k = r.begin(); k < r.end(); ++k) {
                        full[f.lower_slot[k]] = values[k];
                        if (f.upper_slot[k] >= 0) full[f.upper_slot[k]] = values[k];
                      }
                    });
  for (int j = 0; j < pattern.n; ++j) full[f.lower_slot[pattern.col_start[j]]] += result.shift;
  return result;
}

FactorResult check_diagonal(const char* who, const SparsePattern& pattern, std::span<const double> values) {
  FactorResult result;
  if (const auto bad = first_non_finite(values); bad >= 0) {
    result.ok = false;
    result.message = fmt::format("non-finite matrix value at entry {} (column {})", bad, column_of_entry(pattern, bad));
    return result;
  }
  double min_diagonal = INFINITY;
  int column = -1;
  for (int j = 0; j < pattern.n; ++j) {
    const double d = values[pattern.col_start[j]];
    if (d <= 0.0 && column < 0) column = j;
    min_diagonal = std::min(min_diagonal, d);
  }
  if (column < 0) return result;
  result.ok = false;
  for (const double shift : shift_schedule(diagonal_scale(pattern, values))) {
    result.shift = shift;
    if (min_diagonal + shift > 0.0) {
      result.ok = true;
      break;
    }
  }
  result.message = fmt::format("{}: diagonal not positive at column {}; ", who, column) +
                   shift_message(column, result.shift, result.ok);
  return result;
}

FactorResult factorize_with_shifts(
    const SparsePattern& pattern, std::span<const double> values,
    const std::function<void(std::span<const double>)>& load,
    const std::function<bool(double shift, FactorResult& result, int& column)>& attempt, bool shift_allowed) {
  FactorResult result;
  result.attempts = 0;
  if (const auto bad = first_non_finite(values); bad >= 0) {
    result.ok = false;
    result.message = fmt::format("non-finite matrix value at entry {} (column {})", bad,
                                 column_of_entry(pattern, bad));
    return result;
  }
  load(values);
  int column = -1;
  if (attempt(0.0, result, column)) return result;
  if (!shift_allowed) {
    result.ok = false;
    result.not_positive_definite = true;
    result.message = column >= 0 ? fmt::format("not positive definite at column {}", column) : "not positive definite";
    return result;
  }
  for (const double shift : shift_schedule(diagonal_scale(pattern, values))) {
    result.shift = shift;
    if (attempt(shift, result, column)) {
      result.message = shift_message(column, shift, true);
      return result;
    }
  }
  result.ok = false;
  result.not_positive_definite = true;
  result.message = shift_message(column, result.shift, false);
  return result;
}

}  // namespace detail
}  // namespace kappa
