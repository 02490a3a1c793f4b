// The minimal class against the analytic catenoid (thesis 5.1, figure 5.2).
#include <doctest/doctest.h>

#include <kappa/optimizer.h>

#include "analytic.h"
#include "test_plugins.h"

#include <cmath>

using namespace kappa;
using test::catenoid_neck;

namespace {

struct Result {
  double max_error = 0;
  RunReport report;
};

Result catenoid_run(int segments, int rings, const nlohmann::json& extra = {}) {
  nlohmann::json r = {{"mesh", {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0},
                                 {"segments", segments}, {"rings", rings}}},
                      {"class", "minimal"}};
  if (extra.is_object()) r.update(extra);
  Job job = test::job(r);
  Result out;
  out.report = optimize(*job.problem, job.options);
  const double a = catenoid_neck(1.0, 1.0);
  for (const auto& p : job.problem->model_positions()) {
    const double exact = a * std::cosh(p.z() / a);
    out.max_error = std::max(out.max_error, std::abs(std::hypot(p.x(), p.y()) - exact) / exact);
  }
  return out;
}

}  // namespace

TEST_CASE("catenoid neck parameter") { CHECK(catenoid_neck(1.0, 1.0) == doctest::Approx(0.84834).epsilon(1e-5)); }

TEST_CASE("minimal: a cylinder with fixed boundary circles becomes the catenoid") {
  const Result r20 = catenoid_run(20, 11);
  const Result r40 = catenoid_run(40, 21);
  const Result r80 = catenoid_run(80, 41);
  MESSAGE("max radial error 20x11: " << 100 * r20.max_error << "%, 40x21: " << 100 * r40.max_error
                                      << "%, 80x41: " << 100 * r80.max_error << "%; iterations "
                                      << r20.report.iterations.size() << ", " << r40.report.iterations.size() << ", "
                                      << r80.report.iterations.size());
  CHECK(r20.max_error <= 0.02);
  CHECK(r40.max_error <= 0.005);
  CHECK(r40.max_error / r80.max_error >= 3.0);
  for (const Result* r : {&r20, &r40, &r80}) {
    CHECK(r->report.converged);
    CHECK(r->report.analyze_count == 1);
    CHECK(r->report.best.target < 1e-12);
  }
}

TEST_CASE("minimal: the symbolic analysis runs once in a 20-iteration run") {
  const Result r = catenoid_run(20, 11, {{"stop", {{"max_iterations", 20}, {"energy_rtol", 0.0}, {"step_tol", 0.0}}}});
  CHECK(r.report.iterations.size() == 20);
  CHECK(r.report.analyze_count == 1);
  CHECK(r.report.solver.factorize_count >= 20);
}

TEST_CASE("minimal: the same result with every linear solver") {
  const Result ref = catenoid_run(20, 11);
  for (const char* s : {"ldlt", "cg"}) {
    CAPTURE(s);
    const Result r = catenoid_run(20, 11, {{"solver", {{"name", s}}}});
    CHECK(r.max_error == doctest::Approx(ref.max_error).epsilon(0.01));
  }
}

TEST_CASE("minimal: results do not depend on the model's units (internal normalisation)") {
  auto run = [](double scale) {
    Job job = test::job({{"mesh", {{"generate", "cylinder"}, {"radius", scale}, {"height", scale},
                                   {"segments", 20}, {"rings", 11}, {"perturb", 0.03 * scale}, {"seed", 5}}},
                         {"class", "minimal"}});
    const RunReport r = optimize(*job.problem, job.options);
    auto p = job.problem->model_positions();
    for (auto& q : p) q /= scale;
    return std::make_pair(r, p);
  };
  const auto [r1, p1] = run(1.0);
  const auto [r2, p2] = run(1000.0);
  CHECK(r1.iterations.size() == r2.iterations.size());
  double diff = 0;
  for (size_t v = 0; v < p1.size(); ++v) diff = std::max(diff, (p1[v] - p2[v]).norm());
  CHECK(diff < 1e-8);
}
