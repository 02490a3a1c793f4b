// Factor reuse (a lagged factorisation): between iterations of a run the matrix often
// changes little (a weight schedule that has settled, a damping that moves by a factor of
// two, a geometry that converges), so the factor of an earlier matrix is an excellent
// preconditioner for the current one. factorize() keeps the values and, where reuse is
// allowed and the last stale solve was cheap, skips the numerical factorisation; solve()
// then runs conjugate gradients on the current matrix, preconditioned by the stale factor,
// started from the stale factor's own solution, to a relative residual of
// ReuseOptions::tolerance. A solve that needs more than the budget of preconditioner
// applications (the factorisation's flops over a solve's, ReuseOptions::budget_fraction of
// them) factorises the current matrix at once and solves directly; one that needed more
// than half its budget renews the factor at the next factorize(). A renewed factor that
// fails (the matrix is not positive definite) gives a NaN solution, so the caller rejects
// the step and asks again; that factorize() then reports the failure as a direct back end
// would (docs/architecture.md, "Factor reuse").
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>

#include "solver_detail.h"

namespace kappa {
namespace {

// Below this many applications a stale solve cannot pay for itself: not tried.
constexpr int kMinBudget = 4;

class ReusingSolver final : public LinearSolver {
 public:
  ReusingSolver(std::unique_ptr<LinearSolver> inner, const ReuseOptions& options)
      : inner_(std::move(inner)), options_(options) {
    if (!inner_) throw SolverError("reuse: no solver to wrap");
    if (!(options_.tolerance > 0.0) || !(options_.tolerance < 1.0))
      throw SolverError(fmt::format("reuse: tolerance must be in (0, 1), got {}", options_.tolerance));
    if (!(options_.budget_fraction > 0.0))
      throw SolverError(fmt::format("reuse: budget fraction must be positive, got {}", options_.budget_fraction));
  }

  std::string name() const override { return inner_->name(); }
  void set_lines(LineFamilies lines) override { inner_->set_lines(std::move(lines)); }
  void set_reuse_allowed(bool allowed) override { allowed_ = allowed; }

  void analyze(const SparsePattern& pattern) override {
    inner_->analyze(pattern);
    pattern_ = pattern;
    valid_ = false;
    stale_ = false;
    skip_ = 0;
    backoff_ = 1;
    // Preconditioner applications a stale solve may spend: a solve costs about 4 nnz(L)
    // flops (two triangular sweeps), the factorisation factor_flops.
    const SolverStats s = inner_->stats();
    const double solve_flops = 4.0 * static_cast<double>(std::max<std::int64_t>(s.factor_nnz, 1));
    budget_ = s.factor_flops > 0 ? static_cast<int>(options_.budget_fraction * s.factor_flops / solve_flops) : 0;
    budget_ = std::min(budget_, options_.max_iterations);
  }

  FactorResult factorize(std::span<const double> values) override {
    detail::check_value_count("reuse", pattern_, values);
    const bool skip = skip_ > 0;
    if (skip) --skip_;
    if (allowed_ && valid_ && !renew_ && !skip && budget_ >= kMinBudget) {
      // Non-finite values or a diagonal entry <= 0 (no positive definite matrix has one):
      // the factorisation says what is wrong.
      const FactorResult checked = detail::check_diagonal("reuse", pattern_, values);
      if (checked.ok && checked.shift == 0.0) {
        values_.assign(values.begin(), values.end());
        stale_ = true;
        ++reused_;
        return checked;
      }
    }
    return renew(values);
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!stale_) {
      inner_->solve(rhs, solution);
      return;
    }
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("reuse: solve() needs vectors of size {}, got {} and {}", n, rhs.size(),
                                    solution.size()));
    Eigen::Map<const Eigen::VectorXd> b(rhs.data(), pattern_.n);
    Eigen::Map<Eigen::VectorXd> x(solution.data(), pattern_.n);
    const double b_norm = b.norm();
    inner_->solve(rhs, solution);
    int applications = 1;
    bool ok = b_norm == 0.0 || x.allFinite();
    if (ok && b_norm > 0.0) {
      multiply(x, q_);
      r_ = b - q_;
      double r_norm = r_.norm();
      const double r0_norm = r_norm;
      if (r_norm > options_.tolerance * b_norm) {
        z_.resize(pattern_.n);
        inner_->solve(std::span<const double>(r_.data(), n), std::span<double>(z_.data(), n));
        ++applications;
        p_ = z_;
        double rz = r_.dot(z_);
        for (;;) {
          multiply(p_, q_);
          const double pq = p_.dot(q_);
          if (!(pq > 0.0) || !(rz > 0.0) || !std::isfinite(pq)) {
            ok = false;  // not positive definite along p (or rounding): renew
            break;
          }
          const double alpha = rz / pq;
          x += alpha * p_;
          r_ -= alpha * q_;
          r_norm = r_.norm();
          if (r_norm <= options_.tolerance * b_norm) break;
          // Out of budget, or off course: at the mean rate so far the tolerance would take more
          // applications than the budget has, so a failing solve stops early. (How far the
          // stale factor's own solution is off says little: on the icospheres, solves that
          // started 300 |b| away finished in 12 applications.)
          const double rate = std::pow(r_norm / r0_norm, 1.0 / (applications - 1));
          const double needed = rate < 1.0 ? std::log(options_.tolerance * b_norm / r_norm) / std::log(rate) : 1e30;
          if (applications >= budget_ || (applications >= 3 && applications + needed > budget_)) {
            ok = false;
            break;
          }
          inner_->solve(std::span<const double>(r_.data(), n), std::span<double>(z_.data(), n));
          ++applications;
          const double rz_new = r_.dot(z_);
          p_ = z_ + (rz_new / rz) * p_;
          rz = rz_new;
        }
      }
    }
    stats_refine_ += applications;
    if (ok) {
      if (2 * applications > budget_) renew_ = true;
      backoff_ = 1;
      return;
    }
    // The stale factor is not good enough for this matrix: factorise it now, and do not
    // try an old factor for the next 1, 2, 4, ... factorisations (a matrix that changes
    // fast, as under a weight schedule, wastes at most log2 of them).
    ++stats_refine_failed_;
    skip_ = backoff_;
    backoff_ = std::min(2 * backoff_, 1 << 20);
    const FactorResult fr = renew(values_);
    if (!fr.ok) {
      std::fill(solution.begin(), solution.end(), std::numeric_limits<double>::quiet_NaN());
      return;
    }
    inner_->solve(rhs, solution);
  }

  SolverStats stats() const override {
    SolverStats s = inner_->stats();
    s.reused = reused_;
    s.reuse_applications = stats_refine_;
    s.reuse_renewed = stats_refine_failed_;
    return s;
  }

 private:
  // y = A v with A the symmetric matrix of values_ (lower triangle stored). Not the full
  // matrix of detail::full_pattern that cg and pcg multiply by (in parallel, by rows): that
  // costs about 40 bytes per stored entry against the 12 of this copy, and here the two
  // triangular solves on the factor, with nnz(L) 18x nnz(H) (willmore at 400k vertices),
  // take the time, not this product.
  void multiply(const Eigen::VectorXd& v, Eigen::VectorXd& y) const {
    y.setZero(pattern_.n);
    for (int j = 0; j < pattern_.n; ++j) {
      const int begin = pattern_.col_start[j], end = pattern_.col_start[j + 1];
      double sum = values_[begin] * v[j];
      for (int k = begin + 1; k < end; ++k) {
        const int i = pattern_.row_index[k];
        y[i] += values_[k] * v[j];
        sum += values_[k] * v[i];
      }
      y[j] += sum;
    }
  }

  FactorResult renew(std::span<const double> values) {
    stale_ = false;
    renew_ = false;
    FactorResult r = inner_->factorize(values);
    // A factor of a shifted matrix solves another system; it is not reused.
    valid_ = r.ok && r.shift == 0.0;
    return r;
  }

  std::unique_ptr<LinearSolver> inner_;
  ReuseOptions options_;
  SparsePattern pattern_;
  std::vector<double> values_;  // the current matrix while the factor is stale
  Eigen::VectorXd r_, z_, p_, q_;
  int budget_ = 0, skip_ = 0, backoff_ = 1;
  bool allowed_ = false, valid_ = false, stale_ = false, renew_ = false;
  std::int64_t reused_ = 0, stats_refine_ = 0, stats_refine_failed_ = 0;
};

}  // namespace

std::unique_ptr<LinearSolver> make_reusing_solver(std::unique_ptr<LinearSolver> inner, const ReuseOptions& options) {
  return std::make_unique<ReusingSolver>(std::move(inner), options);
}

}  // namespace kappa
