#include <kappa/term_check.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace kappa {

namespace {
// Portable uniform in [-1, 1) from a 64-bit engine.
double uniform(std::mt19937_64& rng) { return (rng() >> 11) * 0x1.0p-53 * 2.0 - 1.0; }
}  // namespace

std::vector<TermCheckResult> check_terms(Problem& problem, const TermCheckOptions& o) {
  std::vector<double>& x = problem.x();
  const std::vector<double> saved = x;
  std::mt19937_64 rng(o.seed);
  for (double& v : x) v += o.perturbation * uniform(rng);
  problem.refresh(0);
  problem.evaluate(0);
  const std::vector<double> r0 = problem.residuals();
  const std::vector<double> g0 = problem.gradients();
  const auto& start = problem.row_start();
  const auto& support = problem.row_support();
  const int m = problem.num_rows();
  const std::vector<double> x0 = x;

  std::vector<TermCheckResult> results;
  for (const auto& t : problem.terms()) results.push_back({t.name, t.row_count});
  auto term_of = [&](int row) {
    for (size_t k = 0; k < problem.terms().size(); ++k) {
      const auto& t = problem.terms()[k];
      if (row >= t.first_row && row < t.first_row + t.row_count) return static_cast<int>(k);
    }
    return -1;
  };
  std::vector<int> row_term(m);
  for (int i = 0; i < m; ++i) row_term[i] = term_of(i);

  std::vector<double> d(x.size()), rp, rm, r1, r2, r3;
  auto eval_at = [&](double t, std::vector<double>& out) {
    for (size_t k = 0; k < x.size(); ++k) x[k] = x0[k] + t * d[k];
    problem.evaluate(0);
    out = problem.residuals();
  };
  for (int dir = 0; dir < o.directions; ++dir) {
    double norm = 0;
    for (double& v : d) {
      v = uniform(rng);
      norm += v * v;
    }
    // Unit length per row support is what matters; scale so typical entries are O(1).
    const double s = 1.0 / std::sqrt(std::max(norm / std::max<size_t>(d.size(), 1), 1e-300));
    for (double& v : d) v *= s;
    eval_at(o.fd_step, rp);
    eval_at(-o.fd_step, rm);
    eval_at(o.quadratic_step, r1);
    eval_at(2 * o.quadratic_step, r2);
    eval_at(3 * o.quadratic_step, r3);
    for (int i = 0; i < m; ++i) {
      double jd = 0;
      for (auto q = start[i]; q < start[i + 1]; ++q) jd += g0[q] * d[support[q]];
      const double fd = (rp[i] - rm[i]) / (2 * o.fd_step);
      auto& res = results[row_term[i]];
      const int local = i - problem.terms()[row_term[i]].first_row;
      const double ge = std::abs(fd - jd) / (1.0 + std::abs(jd));
      if (!(ge <= res.gradient_error)) {
        res.gradient_error = std::isfinite(ge) ? ge : 1e300;
        res.gradient_worst_row = local;
      }
      const double third = r3[i] - 3 * r2[i] + 3 * r1[i] - r0[i];
      const double scale = 1.0 + std::max({std::abs(r0[i]), std::abs(r1[i]), std::abs(r2[i]), std::abs(r3[i])});
      const double qe = std::abs(third) / scale;
      if (!(qe <= res.quadratic_error)) {
        res.quadratic_error = std::isfinite(qe) ? qe : 1e300;
        res.quadratic_worst_row = local;
      }
    }
  }
  x = saved;
  problem.refresh(0);
  problem.evaluate(0);
  return results;
}

}  // namespace kappa
