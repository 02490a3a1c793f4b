// The example plugin against known answers, with kappa's test kit (kappa::testing): the
// terms' derivatives (the generic checks), the class estimates on a sphere and a cylinder,
// and both classes run on perturbed meshes.
#include <doctest/doctest.h>

#include <kappa/term_check.h>
#include <kappa/testing/analytic.h>
#include <kappa/testing/meshes.h>
#include <kappa/testing/plugins.h>
#include <kappa/testing/run.h>

#include <cmath>

using namespace kappa;

namespace {

// The class's own estimate (SurfaceClassInfo::estimate) on `mesh` as it is.
double estimate(const std::string& cls, const Mesh& mesh, const nlohmann::json& params = nlohmann::json::object()) {
  nlohmann::json recipe = {{"class", cls}};
  if (!params.empty()) recipe["params"] = params;
  const Job job = make_job(recipe, test::plugins().registry, mesh, "test mesh");
  REQUIRE(job.estimate_source == "class");
  return curvature_target_estimate(mesh, mesh.positions(), job.estimate, job.estimate_options).value;
}

}  // namespace

TEST_CASE("the weingarten terms have exact derivatives (the generic checks of kappa/term_check.h)") {
  const auto& reg = test::plugins().registry;
  for (const char* name : {"umbilicity", "linear_weingarten", "edge_strain"}) {
    const TermInfo* info = reg.find_term(name);
    REQUIRE(info);
    for (const auto& m : test::small_meshes()) {
      Problem p(Mesh::build(m.soup));
      const nlohmann::json params = info->params.empty() ? nlohmann::json::object()
                                                         : nlohmann::json{{"a", 0.7}, {"b", 0.3}, {"c", 0.2}};
      p.add_term(name, info->row_class, info->create(Registry::resolve_params(info->params, params, name)));
      p.setup();
      for (const auto& r : check_terms(p)) {
        CAPTURE(name);
        CAPTURE(m.name);
        CHECK(r.rows > 0);
        CHECK(r.gradient_error < 1e-6);
        CHECK(r.quadratic_error < 1e-9);
        CHECK(r.linearization_error < 1e-5);
      }
    }
  }
}

TEST_CASE("edge_strain is 0 on the input and 0.1 on every edge of the mesh scaled by 1.1") {
  const TermInfo* info = test::plugins().registry.find_term("edge_strain");
  REQUIRE(info);
  Problem p(Mesh::build(test::bump_quads()));
  p.add_term("edge_strain", info->row_class, info->create(nlohmann::json::object()));
  p.setup();
  REQUIRE(p.num_rows() == p.mesh().num_edges());
  p.refresh(0);
  p.evaluate(0);
  for (double r : p.residuals()) CHECK(std::abs(r) < 1e-14);
  for (double& x : p.x()) x *= 1.1;
  p.refresh(0);
  p.evaluate(0);
  for (double r : p.residuals()) CHECK(std::abs(r - 0.1) < 1e-12);
}

TEST_CASE("a sphere of radius 2 is umbilic and satisfies a H + b K = c with H = 1/2, K = 1/4") {
  const Mesh sphere = test::generated("sphere", {{"radius", 2.0}, {"subdivisions", 3}});
  CHECK(estimate("umbilic", sphere) < 0.01);  // mean |k1 - k2|, against 1/R = 0.5
  CHECK(estimate("linear-weingarten", sphere, {{"a", 1.0}, {"b", 2.0}, {"c", 1.0}}) < 0.01);
  // A wrong right-hand side is measured as the difference.
  CHECK(estimate("linear-weingarten", sphere, {{"a", 1.0}, {"b", 2.0}, {"c", 0.0}}) ==
        doctest::Approx(1.0).epsilon(0.01));
}

TEST_CASE("a cylinder of radius 1/2 has 2 H = 1/r = 2 and K = 0, and k1 - k2 = 2") {
  const Mesh cylinder = test::generated("cylinder", {{"radius", 0.5}, {"height", 1.0}, {"segments", 40}, {"rings", 21}});
  // 2% of 1/r: the one-ring paraboloid's error on this 40 x 21 cylinder.
  CHECK(estimate("linear-weingarten", cylinder, {{"a", 2.0}, {"b", 1.0}, {"c", 2.0}}) < 0.04);
  CHECK(estimate("linear-weingarten", cylinder, {{"a", 0.0}, {"b", 1.0}, {"c", 0.0}}) < 0.02);  // |K|
  CHECK(estimate("umbilic", cylinder) == doctest::Approx(2.0).epsilon(0.02));
}

TEST_CASE("linear-weingarten (a = 1, b = 0, c = 1/2) restores a perturbed cylinder of radius 1") {
  const Mesh cylinder = test::generated("cylinder", {{"radius", 1.0}, {"height", 1.0}}, 0.02);
  const auto run = test::run_class("linear-weingarten", cylinder, {{"a", 1.0}, {"b", 0.0}, {"c", 0.5}},
                                   {{"stop", {{"max_iterations", 30}}}});
  MESSAGE("mean |H - 1/2|: " << run.estimate_initial.value << " -> " << run.estimate_result.value);
  CHECK(run.report.termination != Termination::solver_failure);
  CHECK(run.estimate_result.value < 0.25 * run.estimate_initial.value);
  // The interior stays on the cylinder of radius 1 (the boundary circles are fixed).
  double worst = 0;
  for (const Vec3& p : run.positions) worst = std::max(worst, std::abs(std::hypot(p.x(), p.y()) - 1.0));
  CHECK(worst < 0.02);
}

TEST_CASE("umbilic moves a perturbed closed sphere towards a round sphere") {
  const Mesh sphere = test::generated("sphere", {{"radius", 1.0}, {"subdivisions", 2}}, 0.03);
  const auto run = test::run_class("umbilic", sphere, {}, {{"stop", {{"max_iterations", 30}}}});
  MESSAGE("mean |k1 - k2|: " << run.estimate_initial.value << " -> " << run.estimate_result.value);
  CHECK(run.report.termination != Termination::solver_failure);
  CHECK(run.estimate_result.value < 0.5 * run.estimate_initial.value);
  const auto [centre, radius] = test::fit_sphere(run.positions);
  double worst = 0;
  for (const Vec3& p : run.positions) worst = std::max(worst, std::abs((p - centre).norm() - radius));
  CHECK(worst < 0.02);
}
