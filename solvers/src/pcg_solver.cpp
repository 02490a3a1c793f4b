// "pcg": preconditioned conjugate gradients for systems whose Cholesky factor does not
// fit in memory or takes too long (a million-face planarisation). Unlike "cg" (Eigen's,
// the thesis's baseline) it
//   - multiplies by the matrix in parallel, row by row, from a full CSR copy;
//   - preconditions with block Jacobi: the dense 3 x 3 diagonal blocks of consecutive
//     unknowns (a vertex's coordinates), 1 x 1 where there is none;
//   - starts from the previous solution when that is a better guess than zero (the
//     Levenberg-Marquardt steps of consecutive iterations are alike);
//   - is eliminated onto by make_schur_solver with eliminate "auto" (the face normals'
//     3 x 3 blocks are solved exactly, cg then runs on the vertex system).
// Tolerance: ||b - A x|| <= cg_tolerance ||b||, at most cg_max_iterations (0: 2 n).
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>

#include "solver_detail.h"

namespace kappa::detail {
namespace {

constexpr int kGrain = 4096;

double parallel_dot(const std::vector<double>& a, const std::vector<double>& b) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, a.size(), kGrain), 0.0,
      [&](const tbb::blocked_range<std::size_t>& r, double s) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) s += a[i] * b[i];
        return s;
      },
      [](double x, double y) { return x + y; });
}

class PcgSolver final : public LinearSolver {
 public:
  explicit PcgSolver(const SolverOptions& options)
      : tolerance_(options.cg_tolerance), max_iterations_(options.cg_max_iterations) {
    if (!(tolerance_ > 0.0)) throw SolverError(fmt::format("pcg: tolerance must be positive, got {}", tolerance_));
    if (max_iterations_ < 0)
      throw SolverError(fmt::format("pcg: max iterations must be >= 0, got {}", max_iterations_));
  }

  std::string name() const override { return "pcg"; }

  void analyze(const SparsePattern& pattern) override {
    validate_pattern(pattern);
    pattern_ = pattern;
    ready_ = false;
    const int n = pattern.n;
    // Full CSR (both triangles); slot_lower / slot_upper: where pattern entry k goes.
    row_start_.assign(n + 1, 0);
    for (int j = 0; j < n; ++j)
      for (int k = pattern.col_start[j]; k < pattern.col_start[j + 1]; ++k) {
        ++row_start_[j + 1];
        if (pattern.row_index[k] != j) ++row_start_[pattern.row_index[k] + 1];
      }
    for (int j = 0; j < n; ++j) row_start_[j + 1] += row_start_[j];
    column_.assign(row_start_[n], 0);
    value_.assign(row_start_[n], 0.0);
    slot_lower_.assign(pattern.nnz(), -1);
    slot_upper_.assign(pattern.nnz(), -1);
    std::vector<std::int64_t> next(row_start_.begin(), row_start_.end() - 1);
    // Row i holds the upper entries (columns < i, from earlier lower columns) first, then
    // its own lower column: columns stay ascending.
    for (int j = 0; j < n; ++j)
      for (int k = pattern.col_start[j]; k < pattern.col_start[j + 1]; ++k) {
        const int i = pattern.row_index[k];
        if (i != j) {
          slot_upper_[k] = next[i];
          column_[next[i]++] = j;
        }
        slot_lower_[k] = next[j];
        column_[next[j]++] = i;
      }
    // Diagonal blocks: j, j+1, j+2 form one when the 3 x 3 block is dense in the pattern.
    block_start_.clear();
    for (int j = 0; j < n;) {
      block_start_.push_back(j);
      const auto has = [&](int row, int col) {
        const auto b = pattern.row_index.begin() + pattern.col_start[col];
        const auto e = pattern.row_index.begin() + pattern.col_start[col + 1];
        return std::binary_search(b, e, row);
      };
      j += (j + 2 < n && has(j + 1, j) && has(j + 2, j) && has(j + 2, j + 1)) ? 3 : 1;
    }
    block_start_.push_back(n);
    inverse_.assign(9 * (block_start_.size() - 1), 0.0);
    diagonal_entry_.assign(n, 0);
    for (int j = 0; j < n; ++j) diagonal_entry_[j] = pattern.col_start[j];
    x_.assign(n, 0.0);
    r_.assign(n, 0.0);
    z_.assign(n, 0.0);
    p_.assign(n, 0.0);
    q_.assign(n, 0.0);
    have_previous_ = false;
    ++stats_.analyze_count;
    stats_.ordering = "none";
    stats_.factor_nnz = 0;
  }

  FactorResult factorize(std::span<const double> values) override {
    if (stats_.analyze_count == 0) throw SolverError("pcg: factorize() before analyze()");
    check_value_count("pcg", pattern_, values);
    ready_ = false;
    ++stats_.factorize_count;
    // As cg: no factor, so only a positive diagonal can be checked (shifted where not).
    const FactorResult result = check_diagonal("pcg", pattern_, values);
    if (!result.ok) return result;
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, values.size(), kGrain),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t k = r.begin(); k < r.end(); ++k) {
                          value_[slot_lower_[k]] = values[k];
                          if (slot_upper_[k] >= 0) value_[slot_upper_[k]] = values[k];
                        }
                      });
    for (int j = 0; j < pattern_.n; ++j) value_[slot_lower_[diagonal_entry_[j]]] += result.shift;
    // Block inverses; a block that is not positive definite falls back to its diagonal.
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, blocks, 1024), [&](const tbb::blocked_range<int>& r) {
      for (int b = r.begin(); b < r.end(); ++b) {
        const int j0 = block_start_[b], d = block_start_[b + 1] - j0;
        double* inv = inverse_.data() + 9 * b;
        std::fill(inv, inv + 9, 0.0);
        if (d == 3) {
          Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
          for (int c = 0; c < 3; ++c)
            for (int k = pattern_.col_start[j0 + c]; k < pattern_.col_start[j0 + c + 1]; ++k) {
              const int row = pattern_.row_index[k] - j0;
              if (row >= 3) break;
              a(row, c) = a(c, row) = values[k] + (row == c ? result.shift : 0.0);
            }
          const Eigen::LLT<Eigen::Matrix3d> llt(a);
          if (llt.info() == Eigen::Success) {
            const Eigen::Matrix3d inverse = llt.solve(Eigen::Matrix3d::Identity());
            std::copy(inverse.data(), inverse.data() + 9, inv);
            continue;
          }
        }
        for (int c = 0; c < d; ++c) inv[4 * c] = 1.0 / (values[diagonal_entry_[j0 + c]] + result.shift);
      }
    });
    ready_ = true;
    return result;
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!ready_) throw SolverError("pcg: solve() without a successful factorize()");
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("pcg: solve() needs vectors of size {}, got {} and {}", n, rhs.size(),
                                    solution.size()));
    std::vector<double> b(rhs.begin(), rhs.end());
    const double b_norm = std::sqrt(parallel_dot(b, b));
    if (b_norm == 0.0) {
      std::fill(solution.begin(), solution.end(), 0.0);
      stats_.last_iterations = 0;
      stats_.last_residual = 0.0;
      return;
    }
    // Warm start from the previous solution when it beats zero: r = b - A x.
    bool warm = false;
    if (have_previous_) {
      multiply(x_, q_);
      for (std::size_t i = 0; i < n; ++i) r_[i] = b[i] - q_[i];
      warm = parallel_dot(r_, r_) < b_norm * b_norm;
    }
    if (!warm) {
      std::fill(x_.begin(), x_.end(), 0.0);
      r_ = b;
    }
    precondition(r_, z_);
    p_ = z_;
    double rz = parallel_dot(r_, z_);
    const int limit = max_iterations_ > 0 ? max_iterations_ : 2 * pattern_.n;
    double residual = std::sqrt(parallel_dot(r_, r_)) / b_norm;
    int it = 0;
    while (residual > tolerance_ && it < limit) {
      multiply(p_, q_);
      const double pq = parallel_dot(p_, q_);
      if (!(pq > 0.0)) break;  // not positive definite along p (or p = 0): keep x
      const double alpha = rz / pq;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          x_[i] += alpha * p_[i];
          r_[i] -= alpha * q_[i];
        }
      });
      ++it;
      residual = std::sqrt(parallel_dot(r_, r_)) / b_norm;
      if (residual <= tolerance_) break;
      precondition(r_, z_);
      const double rz_next = parallel_dot(r_, z_);
      const double beta = rz_next / rz;
      rz = rz_next;
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, kGrain), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i < r.end(); ++i) p_[i] = z_[i] + beta * p_[i];
      });
    }
    stats_.last_iterations = it;
    stats_.last_residual = residual;
    stats_.total_iterations += it;
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(x_[i])) throw SolverError("pcg: solve produced a non-finite result");
    std::copy(x_.begin(), x_.end(), solution.begin());
    have_previous_ = true;
  }

  SolverStats stats() const override { return stats_; }

 private:
  void multiply(const std::vector<double>& v, std::vector<double>& out) const {
    tbb::parallel_for(tbb::blocked_range<int>(0, pattern_.n, 2048), [&](const tbb::blocked_range<int>& r) {
      for (int i = r.begin(); i < r.end(); ++i) {
        double s = 0.0;
        for (std::int64_t k = row_start_[i]; k < row_start_[i + 1]; ++k) s += value_[k] * v[column_[k]];
        out[i] = s;
      }
    });
  }
  void precondition(const std::vector<double>& r, std::vector<double>& z) const {
    const int blocks = static_cast<int>(block_start_.size()) - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, blocks, 4096), [&](const tbb::blocked_range<int>& range) {
      for (int b = range.begin(); b < range.end(); ++b) {
        const int j0 = block_start_[b], d = block_start_[b + 1] - j0;
        const double* inv = inverse_.data() + 9 * b;
        for (int c = 0; c < d; ++c) {
          double s = 0.0;
          for (int k = 0; k < d; ++k) s += inv[3 * k + c] * r[j0 + k];  // column-major, symmetric
          z[j0 + c] = s;
        }
      }
    });
  }

  double tolerance_;
  int max_iterations_;
  SparsePattern pattern_;
  std::vector<std::int64_t> row_start_, slot_lower_, slot_upper_;
  std::vector<int> column_, block_start_, diagonal_entry_;
  std::vector<double> value_, inverse_, x_, r_, z_, p_, q_;
  bool have_previous_ = false, ready_ = false;
  SolverStats stats_;
};

}  // namespace

std::unique_ptr<LinearSolver> make_pcg_solver(const SolverOptions& options) {
  return std::make_unique<PcgSolver>(options);
}

}  // namespace kappa::detail
