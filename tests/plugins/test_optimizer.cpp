// Optimizer options that need real terms: the linear model behind adaptive damping, the
// adaptive damping itself and stopping on metric tolerances.
#include <doctest/doctest.h>

#include <kappa/optimizer.h>

#include "test_plugins.h"

#include <cmath>
#include <random>

using namespace kappa;
using nlohmann::json;

namespace {

// A perturbed quad saddle under the planar class with constant weights, so that energies
// of different iterations are comparable.
json planar_saddle(const json& solver) {
  return {{"mesh", {{"generate", "saddle"}, {"quad", true}, {"perturb", 0.002}, {"seed", 4}}},
          {"class", "planar"},
          {"terms", {{{"term", "closeness_reference"}, {"weight", 0.01}},
                     {{"term", "fairness_polyline"}, {"weight", 1e-4}},
                     {{"term", "fairness_laplacian"}, {"weight", 1e-5}}}},
          {"solver", solver},
          {"stop", {{"max_iterations", 12}, {"metrics", json::object()}}}};
}

double total(const std::vector<double>& sums) {
  double e = 0;
  for (double s : sums) e += s;
  return e;
}

}  // namespace

TEST_CASE("the predicted energies are the linear model: exact at dx = 0, second-order accurate") {
  Job job = test::job(planar_saddle({{"eps", 1e-3}}));
  Problem& p = *job.problem;
  p.refresh(0);
  p.evaluate(0);
  std::vector<double> sums, predicted;
  p.term_sums(sums);
  std::vector<double> dx(p.num_free(), 0.0);
  p.predicted_term_sums(dx, predicted);
  REQUIRE(predicted.size() == sums.size());
  for (size_t t = 0; t < sums.size(); ++t) CHECK(predicted[t] == doctest::Approx(sums[t]).epsilon(1e-14));

  // Along a random direction the model error of the face-normal rows shrinks like h^2
  // (they are bilinear), so halving h divides it by about 4.
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  std::vector<double> dir(p.num_free());
  for (double& d : dir) d = n01(rng);
  const std::vector<double> x0 = p.x();
  auto model_error = [&](double h) {
    std::vector<double> step(dir.size());
    for (size_t k = 0; k < dir.size(); ++k) step[k] = h * dir[k];
    p.predicted_term_sums(step, predicted);
    p.apply_step(step);
    p.evaluate(0);  // per-iteration constants kept: the model is of these rows
    std::vector<double> actual;
    p.term_sums(actual);
    p.x() = x0;
    p.evaluate(0);
    return std::abs(total(actual) - total(predicted));
  };
  const double e1 = model_error(1e-3), e2 = model_error(5e-4);
  MESSAGE("model error " << e1 << " at h = 1e-3, " << e2 << " at h = 5e-4");
  CHECK(e1 > 0);
  CHECK(e2 < 0.35 * e1);
}

TEST_CASE("adaptive damping: every step lowers the energy, eps stays at or above the schedule, the gain is recorded") {
  Job job = test::job(planar_saddle({{"eps", 1e-3}, {"damping", "adaptive"}}));
  REQUIRE(job.options.adaptive_damping);
  const RunReport r = optimize(*job.problem, job.options);
  REQUIRE(!r.iterations.empty());
  double previous = r.initial.total;
  for (const auto& it : r.iterations) {
    CHECK(it.energy.total <= previous);
    CHECK(it.eps >= 1e-3);
    CHECK(std::isfinite(it.gain));
    previous = it.energy.total;
  }
  CHECK(history_json(r, job.problem->mesh())["iterations"][0].contains("gain"));
  CHECK(r.iterations.back().energy.total < 0.01 * r.initial.total);

  // Without it, the history has no gain and the step is not required to lower the energy.
  Job plain = test::job(planar_saddle({{"eps", 1e-3}, {"damping", "schedule"}}));
  const RunReport rp = optimize(*plain.problem, plain.options);
  CHECK(!history_json(rp, plain.problem->mesh())["iterations"][0].contains("gain"));
}

TEST_CASE("stop.metrics: converged when the metrics reach their tolerances, on the input too") {
  json r = planar_saddle({{"eps", 1e-3}, {"damping", "adaptive"}});
  r["stop"]["max_iterations"] = 30;
  r["stop"]["metrics"] = {{"planarity_max", 1e-4}};
  Job job = test::job(r);
  const RunReport run = optimize(*job.problem, job.options);
  CHECK(run.converged);
  CHECK(run.reason.find("planarity_max") != std::string::npos);
  CHECK(run.iterations.size() < 30);

  // A mesh that already meets them is not touched.
  r["stop"]["metrics"] = {{"planarity_max", 1.0}};
  Job met = test::job(r);
  const auto before = met.problem->x();
  const RunReport none = optimize(*met.problem, met.options);
  CHECK(none.converged);
  CHECK(none.iterations.empty());
  CHECK(none.reason.find("already meets") != std::string::npos);
  CHECK(met.problem->x() == before);

  // A metric no term reports is an error naming it and the reported ones.
  r["stop"]["metrics"] = {{"planarity", 1e-4}};
  Job bad = test::job(r);
  try {
    optimize(*bad.problem, bad.options);
    FAIL("expected a RecipeError");
  } catch (const RecipeError& e) {
    CHECK(std::string(e.what()).find("'planarity'") != std::string::npos);
    CHECK(std::string(e.what()).find("planarity_max") != std::string::npos);
  }
  CHECK_THROWS_AS(test::job({{"mesh", {{"generate", "saddle"}}}, {"class", "planar"},
                             {"stop", {{"metrics", {{"planarity_max", "small"}}}}}}),
                  RecipeError);
  CHECK_THROWS_AS(test::job({{"mesh", {{"generate", "saddle"}}}, {"class", "planar"},
                             {"solver", {{"damping", "trust"}}}}),
                  RecipeError);
}
