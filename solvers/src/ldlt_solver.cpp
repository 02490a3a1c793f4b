// Back end without SuiteSparse: Eigen's SimplicialLDLT on the lower triangle, with the
// fill-reducing ordering and elimination tree computed once by analyzePattern().
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "solver_detail.h"

namespace kappa::detail {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

// Ordering is AMDOrdering<int> ("amd") or NaturalOrdering<int> ("natural").
template <class Ordering>
class LdltSolver final : public LinearSolver {
 public:
  LdltSolver(std::string ordering_name, bool shift_on_failure)
      : shift_on_failure_(shift_on_failure), ordering_name_(std::move(ordering_name)) {}

  std::string name() const override { return "ldlt"; }

  void analyze(const SparsePattern& pattern) override {
    validate_pattern(pattern);
    pattern_ = pattern;
    factor_valid_ = false;
    // The Eigen matrix is compressed with exactly the pattern's column starts and row
    // indices, so values[k] of factorize() is valuePtr()[k]; explicit zeros stay stored.
    matrix_ = SparseMatrix(pattern.n, pattern.n);
    matrix_.resizeNonZeros(static_cast<Eigen::Index>(pattern.nnz()));
    std::copy(pattern.col_start.begin(), pattern.col_start.end(), matrix_.outerIndexPtr());
    std::copy(pattern.row_index.begin(), pattern.row_index.end(), matrix_.innerIndexPtr());
    std::fill_n(matrix_.valuePtr(), pattern.nnz(), 0.0);
    ldlt_.analyzePattern(matrix_);
    ++stats_.analyze_count;
    if (ldlt_.info() != Eigen::Success)
      throw SolverError("ldlt: analyzePattern failed");
    stats_.ordering = ordering_name_;
    stats_.factor_nnz = 0;
  }

  FactorResult factorize(std::span<const double> values) override {
    if (stats_.analyze_count == 0) throw SolverError("ldlt: factorize() before analyze()");
    check_value_count("ldlt", pattern_, values);
    factor_valid_ = false;
    ++stats_.factorize_count;

    return factorize_with_shifts(
        pattern_, values, [&](std::span<const double> v) { std::copy(v.begin(), v.end(), matrix_.valuePtr()); },
        [&](double shift, FactorResult& result, int& column) { return try_factorize(shift, values, result, column); },
        shift_on_failure_);
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!factor_valid_) throw SolverError("ldlt: solve() without a successful factorize()");
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("ldlt: solve() needs vectors of size {}, got {} and {}", n,
                                    rhs.size(), solution.size()));
    Eigen::Map<const Eigen::VectorXd> b(rhs.data(), pattern_.n);
    Eigen::Map<Eigen::VectorXd> x(solution.data(), pattern_.n);
    x = ldlt_.solve(b);
  }

  SolverStats stats() const override { return stats_; }

 private:
  bool shift_on_failure_ = true;
  // Factorises A + shift I (the shift is added to the diagonal values copied in). Eigen's
  // LDL^T does not fail on indefinite matrices, so positive definiteness is judged from
  // D: success iff info() == Success and every D_kk > 0 (and finite). On failure sets
  // `column` to the original column of the first bad pivot in elimination order.
  bool try_factorize(double shift, std::span<const double> values, FactorResult& result,
                     int& column) {
    for (int j = 0; j < pattern_.n; ++j) {
      const int diagonal = pattern_.col_start[j];
      matrix_.valuePtr()[diagonal] = values[diagonal] + shift;
    }
    ++result.attempts;
    ldlt_.factorize(matrix_);
    const auto& d = ldlt_.vectorD();
    Eigen::Index bad = -1;
    for (Eigen::Index k = 0; k < d.size(); ++k)
      if (!(d[k] > 0.0)) {  // also catches NaN
        bad = k;
        break;
      }
    if (bad < 0 && ldlt_.info() == Eigen::Success) {
      factor_valid_ = true;
      stats_.factor_nnz = static_cast<std::int64_t>(ldlt_.matrixL().nestedExpression().nonZeros())
                          + pattern_.n;  // strictly lower part of L plus its diagonal
      return true;
    }
    if (bad < 0) {
      column = -1;
    } else {
      // P A P^T = L D L^T; permuted index k is original column Pinv(k). Natural ordering
      // leaves the permutation empty (identity).
      const auto& pinv = ldlt_.permutationPinv().indices();
      column = pinv.size() > 0 ? pinv[bad] : static_cast<int>(bad);
    }
    return false;
  }

  std::string ordering_name_;
  Eigen::SimplicialLDLT<SparseMatrix, Eigen::Lower, Ordering> ldlt_;
  SparseMatrix matrix_;
  SparsePattern pattern_;
  SolverStats stats_;
  bool factor_valid_ = false;
};

}  // namespace

std::unique_ptr<LinearSolver> make_ldlt_solver(const SolverOptions& options) {
  if (options.ordering == "amd" || options.ordering == "auto")  // auto: AMD, the one fill-reducing choice here
    return std::make_unique<LdltSolver<Eigen::AMDOrdering<int>>>("amd", options.shift_on_failure);
  if (options.ordering == "natural")
    return std::make_unique<LdltSolver<Eigen::NaturalOrdering<int>>>("natural", options.shift_on_failure);
  throw SolverError(fmt::format("ldlt: unknown ordering '{}'; valid orderings: auto, amd, natural",
                                options.ordering));
}

}  // namespace kappa::detail
