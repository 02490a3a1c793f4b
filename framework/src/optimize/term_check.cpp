#include <kappa/term_check.h>

#include <kappa/error.h>
#include <kappa/registry.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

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
  for (const auto& t : problem.terms()) {
    results.push_back({t.name, t.row_count});
    results.back().elements = t.element_count;
  }
  const std::vector<double> e0 = problem.element_energies();
  const std::vector<double> eg0 = problem.element_gradients();
  const std::vector<double> eh0 = problem.element_hessians();
  const auto& estart = problem.element_start();
  const auto& hstart = problem.element_hessian_start();
  const auto& esupport = problem.element_support();
  const int ne = problem.num_elements();
  std::vector<int> element_term(ne, -1);
  for (size_t k = 0; k < problem.terms().size(); ++k) {
    const auto& t = problem.terms()[k];
    for (int e = t.first_element; e < t.first_element + t.element_count; ++e) element_term[e] = static_cast<int>(k);
  }
  auto term_of = [&](int row) {
    for (size_t k = 0; k < problem.terms().size(); ++k) {
      const auto& t = problem.terms()[k];
      if (row >= t.first_row && row < t.first_row + t.row_count) return static_cast<int>(k);
    }
    return -1;
  };
  std::vector<int> row_term(m);
  for (int i = 0; i < m; ++i) row_term[i] = term_of(i);

  std::vector<double> d(x.size()), rp, rm, r1, r2, r3, ep, em, egp, egm;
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
    ep = problem.element_energies();
    egp = problem.element_gradients();
    eval_at(-o.fd_step, rm);
    em = problem.element_energies();
    egm = problem.element_gradients();
    for (int e = 0; e < ne; ++e) {
      auto& res = results[element_term[e]];
      const auto s0 = estart[e], k = estart[e + 1] - s0;
      double gd = 0;
      for (std::int64_t a = 0; a < k; ++a) gd += eg0[s0 + a] * d[esupport[s0 + a]];
      const double fd = (ep[e] - em[e]) / (2 * o.fd_step);
      const double ge = std::abs(fd - gd) / (1.0 + std::abs(gd));
      if (!(ge <= res.element_gradient_error)) {
        res.element_gradient_error = std::isfinite(ge) ? ge : 1e300;
        res.element_worst = e - problem.terms()[element_term[e]].first_element;
      }
      for (std::int64_t a = 0; a < k; ++a) {
        double hd = 0;
        for (std::int64_t b = 0; b < k; ++b) hd += eh0[hstart[e] + a * k + b] * d[esupport[s0 + b]];
        const double fdg = (egp[s0 + a] - egm[s0 + a]) / (2 * o.fd_step);
        const double he = std::abs(fdg - hd) / (1.0 + std::abs(hd));
        if (!(he <= res.element_hessian_error)) {
          res.element_hessian_error = std::isfinite(he) ? he : 1e300;
          res.element_worst = e - problem.terms()[element_term[e]].first_element;
        }
      }
    }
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
  // Linearized terms: the function itself, re-linearised at x0 +- h d.
  bool any_linearized = false;
  for (const auto& t : problem.terms()) any_linearized = any_linearized || t.term->linearized();
  if (any_linearized) {
    std::mt19937_64 rng2(o.seed + 1);
    for (int dir = 0; dir < o.directions; ++dir) {
      for (double& v : d) v = uniform(rng2);
      auto relinearised = [&](double t, std::vector<double>& out) {
        for (size_t k = 0; k < x.size(); ++k) x[k] = x0[k] + t * d[k];
        problem.refresh(0);
        problem.evaluate(0);
        out = problem.residuals();
      };
      relinearised(o.fd_step, rp);
      relinearised(-o.fd_step, rm);
      for (int i = 0; i < m; ++i) {
        if (!problem.terms()[row_term[i]].term->linearized()) continue;
        double jd = 0;
        for (auto q = start[i]; q < start[i + 1]; ++q) jd += g0[q] * d[support[q]];
        const double fd = (rp[i] - rm[i]) / (2 * o.fd_step);
        const double le = std::abs(fd - jd) / (1.0 + std::abs(jd));
        auto& res = results[row_term[i]];
        if (!(le <= res.linearization_error)) res.linearization_error = std::isfinite(le) ? le : 1e300;
      }
    }
  }
  x = saved;
  problem.refresh(0);
  problem.evaluate(0);
  return results;
}

}  // namespace kappa

namespace kappa {

std::string term_check_failures(const TermCheckResult& r, const TermCheckTolerances& t) {
  std::string s;
  const auto bound = [&s](const char* what, double error, double limit) {
    if (!(error < limit)) s += fmt::format("{}{} error {:.3g} >= {:.0e}", s.empty() ? "" : "; ", what, error, limit);
  };
  bound("gradient", r.gradient_error, t.gradient);
  bound("quadratic", r.quadratic_error, t.quadratic);
  bound("element gradient", r.element_gradient_error, t.element_gradient);
  bound("element Hessian", r.element_hessian_error, t.element_hessian);
  bound("linearization", r.linearization_error, t.linearization);
  return s;
}

TermCheckSetup::TermCheckSetup(const Registry& registry, const Mesh& mesh) : registry_(registry), mesh_(mesh) {
  for (const auto& [name, info] : registry.terms()) {
    Problem p(mesh);
    p.add_term(name, info.row_class, info.create(Registry::resolve_params(info.params, {}, name)));
    try {
      p.setup();
    } catch (const Error&) {
    }
    for (const auto& b : p.variables().blocks())
      if (b.owner == name) providers_.emplace(b.name, name);
  }
}

std::unique_ptr<Problem> TermCheckSetup::problem_for(const std::string& term, std::string& why) const {
  std::vector<std::string> names{term};
  for (int attempt = 0; attempt < 16; ++attempt) {
    auto p = std::make_unique<Problem>(mesh_);
    for (const auto& n : names) {
      const TermInfo* info = registry_.find_term(n);
      if (!info) throw RecipeError(fmt::format("unknown term '{}'", n));
      p->add_term(n, info->row_class, info->create(Registry::resolve_params(info->params, {}, n)));
    }
    try {
      p->setup();
      return p;
    } catch (const MissingBlockError& e) {
      auto it = providers_.find(e.block);
      if (it == providers_.end())
        throw RecipeError(fmt::format("term '{}' needs block '{}', which no registered term creates", term, e.block));
      names.insert(names.begin(), it->second);
    } catch (const InputError& e) {
      why = e.what();
      return nullptr;
    }
  }
  throw RecipeError(fmt::format("the blocks term '{}' needs do not resolve", term));
}

}  // namespace kappa
