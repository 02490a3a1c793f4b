// The linear solver back ends compute the same step on the same guided projection system.
#include <doctest/doctest.h>

#include <kappa/linear_solver.h>

#include <kappa/testing/plugins.h>

#include <cmath>

using namespace kappa;

TEST_CASE("cholmod, ldlt, cg and pcg give the same step on a minimal-surface system") {
  Job job = test::job({{"mesh", {{"generate", "cylinder"}, {"segments", 20}, {"rings", 11}, {"perturb", 0.05}}},
                       {"class", "minimal"}});
  Problem& p = *job.problem;
  p.refresh(0);
  p.evaluate(0);
  std::vector<double> w(p.terms().size(), 1.0), hx, rhs;
  p.assemble(w, 1e-3, hx, rhs);
  std::vector<std::vector<double>> steps;
  for (const auto& name : linear_solver_names()) {
    SolverOptions o;
    o.name = name;
    o.cg_tolerance = 1e-12;
    o.cg_max_iterations = 100000;
    auto s = make_linear_solver(o);
    s->analyze(p.hessian_pattern());
    REQUIRE(s->factorize(hx).ok);
    std::vector<double> dx(p.num_free());
    s->solve(rhs, dx);
    steps.push_back(dx);
  }
  REQUIRE(steps.size() == linear_solver_names().size());
  double norm = 0;
  for (double v : steps[0]) norm = std::max(norm, std::abs(v));
  REQUIRE(norm > 1e-6);
  for (size_t k = 1; k < steps.size(); ++k) {
    double diff = 0;
    for (size_t i = 0; i < steps[0].size(); ++i) diff = std::max(diff, std::abs(steps[k][i] - steps[0][i]));
    CHECK(diff / norm < 1e-5);
  }
}
