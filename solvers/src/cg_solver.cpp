// The benchmark baseline (the thesis's solver): Eigen's conjugate gradients with a
// Jacobi (diagonal) preconditioner on the full symmetric matrix. There is no factor:
// factorize() scatters the values into the full matrix and refreshes the preconditioner;
// every solve starts from a zero guess (Gauss-Newton steps are independent).
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <limits>
#include <fmt/format.h>

#include "solver_detail.h"

namespace kappa::detail {
namespace {

using SparseMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

class CgSolver final : public LinearSolver {
 public:
  explicit CgSolver(const SolverOptions& options)
      : tolerance_(options.cg_tolerance), max_iterations_(options.cg_max_iterations) {
    if (!(tolerance_ > 0.0))
      throw SolverError(fmt::format("cg: tolerance must be positive, got {}", tolerance_));
    if (max_iterations_ < 0)
      throw SolverError(fmt::format("cg: max iterations must be >= 0, got {}", max_iterations_));
  }

  std::string name() const override { return "cg"; }

  // Builds the full (both triangles) matrix once and, for each pattern entry k, the
  // positions lower_slot_[k] and upper_slot_[k] (-1 on the diagonal) it fills.
  void analyze(const SparsePattern& pattern) override {
    validate_pattern(pattern);
    pattern_ = pattern;
    ready_ = false;
    const int n = pattern.n;
    FullPattern full = full_pattern(pattern);
    if (full.start[n] > std::numeric_limits<int>::max())
      throw SolverError(fmt::format("cg: {} entries exceed Eigen's int index", full.start[n]));
    matrix_ = SparseMatrix(n, n);
    matrix_.resizeNonZeros(static_cast<int>(full.start[n]));
    std::copy(full.start.begin(), full.start.end(), matrix_.outerIndexPtr());
    std::copy(full.index.begin(), full.index.end(), matrix_.innerIndexPtr());
    std::fill_n(matrix_.valuePtr(), full.start[n], 0.0);
    full_ = std::move(full);
    ++stats_.analyze_count;
    stats_.ordering = "none";
    stats_.factor_nnz = 0;
  }

  // No factorisation, so positive definiteness cannot be checked; only the necessary
  // condition "every diagonal entry > 0" is. If it fails, the first shift of the schedule
  // that makes the whole diagonal positive is applied and reported.
  FactorResult factorize(std::span<const double> values) override {
    if (stats_.analyze_count == 0) throw SolverError("cg: factorize() before analyze()");
    check_value_count("cg", pattern_, values);
    ready_ = false;
    ++stats_.factorize_count;
    const FactorResult result = load_full("cg", pattern_, full_, values, matrix_.valuePtr());
    if (!result.ok) return result;
    cg_.setTolerance(tolerance_);
    cg_.setMaxIterations(max_iterations_ > 0 ? max_iterations_ : 2 * pattern_.n);
    cg_.compute(matrix_);  // Jacobi preconditioner; keeps a reference to matrix_
    ready_ = true;
    return result;
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!ready_) throw SolverError("cg: solve() without a successful factorize()");
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("cg: solve() needs vectors of size {}, got {} and {}", n,
                                    rhs.size(), solution.size()));
    Eigen::Map<const Eigen::VectorXd> b(rhs.data(), pattern_.n);
    Eigen::Map<Eigen::VectorXd> x(solution.data(), pattern_.n);
    x = cg_.solve(b);  // zero initial guess
    stats_.last_iterations = static_cast<int>(cg_.iterations());
    stats_.total_iterations += stats_.last_iterations;
    stats_.last_residual = cg_.error();
    if (!std::isfinite(stats_.last_residual) || !x.allFinite())
      throw SolverError("cg: solve produced a non-finite result");
  }

  SolverStats stats() const override { return stats_; }

 private:
  double tolerance_;
  int max_iterations_;
  SparsePattern pattern_;
  SparseMatrix matrix_;
  FullPattern full_;
  Eigen::ConjugateGradient<SparseMatrix, Eigen::Lower | Eigen::Upper,
                           Eigen::DiagonalPreconditioner<double>>
      cg_;
  SolverStats stats_;
  bool ready_ = false;
};

}  // namespace

std::unique_ptr<LinearSolver> make_cg_solver(const SolverOptions& options) {
  return std::make_unique<CgSolver>(options);
}

}  // namespace kappa::detail
