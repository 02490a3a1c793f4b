// The fitted shape operator against kappa curvature's paraboloid and analytic surfaces,
// the exact derivatives of every kind of curvature_fit_energy, and the classes on known
// answers.
#include <doctest/doctest.h>

#include <kappa/curvature.h>
#include <kappa/generate.h>
#include <kappa/paraboloid_fit.h>
#include <kappa/recipe.h>
#include <kappa/term_check.h>

#include <kappa/testing/analytic.h>
#include <kappa/testing/meshes.h>
#include <kappa/testing/plugins.h>

#include <cmath>

using namespace kappa;

namespace {

Mesh icosphere(double radius, int subdivisions) {
  ShapeSpec spec;
  spec.shape = "sphere";
  spec.params["radius"] = radius;
  spec.params["subdivisions"] = subdivisions;
  return Mesh::build(generate(spec).soup);
}

FittedShapeOperator<double> fit_at(const Mesh& m, int v) {
  std::vector<int> vertices, fit;
  std::vector<std::array<int, 3>> fan;
  REQUIRE(paraboloid_neighbourhood(m, v, 1, vertices, fan, fit));
  std::vector<detail::V3<double>> q;
  for (int u : vertices) q.push_back({m.position(u).x(), m.position(u).y(), m.position(u).z()});
  return fit_shape_operator<double>(q, fan, fit);
}

}  // namespace

TEST_CASE("the fitted shape operator is kappa curvature's osculating paraboloid") {
  const Mesh m = Mesh::build(test::grid(8, false, [](double x, double y) { return 0.3 * x * x - 0.2 * x * y + 0.1 * y * y * y; }));
  const auto reference = curvature_paraboloid(m, m.positions(), 1);
  int compared = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (!reference[v].valid) continue;
    const auto s = fit_at(m, v);
    REQUIRE(s.valid);
    const double half = 0.5 * (s.s00 - s.s11), root = std::sqrt(half * half + s.s01 * s.s01);
    CHECK(0.5 * s.trace() + root == doctest::Approx(reference[v].k1).epsilon(1e-9));
    CHECK(0.5 * s.trace() - root == doctest::Approx(reference[v].k2).epsilon(1e-9));
    ++compared;
  }
  CHECK(compared == 49);
}

TEST_CASE("the fitted shape operator of a sphere of radius 2 is I / 2") {
  const Mesh m = icosphere(2.0, 3);
  double worst = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const auto s = fit_at(m, v);
    REQUIRE(s.valid);
    worst = std::max({worst, std::abs(s.s00 - 0.5), std::abs(s.s11 - 0.5), std::abs(s.s01)});
  }
  MESSAGE("icosphere R = 2, 642 vertices: max |S - I/2| = " << worst);
  CHECK(worst < 5e-3);
}

TEST_CASE("every kind of curvature_fit_energy has exact derivatives") {
  const auto& reg = test::plugins().registry;
  const TermInfo* info = reg.find_term("curvature_fit_energy");
  REQUIRE(info);
  for (const char* kind : {"total", "umbilic", "gaussian", "mean"}) {
    for (const auto& soup : {test::bump_triangles(), test::bump_quads()}) {
      Problem p(Mesh::build(soup));
      p.add_term("e", RowClass::target,
                 info->create(Registry::resolve_params(info->params, {{"kind", kind}, {"K", 0.3}, {"H", 0.2}}, "e")));
      p.setup();
      for (const auto& r : check_terms(p)) {
        CAPTURE(kind);
        CHECK(r.rows > 0);
        CHECK(r.gradient_error < 1e-6);
        CHECK(r.linearization_error < 1e-5);
      }
    }
  }
}

TEST_CASE("cgc: a flat disc becomes the sphere cap of K = c (the dome start)") {
  // A flat input is a stationary point of cgc's energy (its rows are quadratic in the
  // normal offsets there): without the dome no step leaves it. A jittered Delaunay disc
  // of radius 1; for K = c the answer is the cap of the sphere of radius 1 / sqrt(c)
  // through the boundary circle, apex R - sqrt(R^2 - 1).
  const nlohmann::json disc = {{"generate", "disc"}, {"rings", 20}, {"delaunay", 1}, {"jitter", 0.3}};
  for (const double c : {0.25, 0.8}) {
    CAPTURE(c);
    Job job = test::job({{"mesh", disc}, {"class", "cgc"}, {"params", {{"K", c}}}});
    CHECK(job.recipe["start"] == "dome");
    REQUIRE_MESSAGE(job.start.used, job.start.reason);
    const std::vector<Vec3> input = job.problem->mesh().positions();
    const JobRun run = execute_job(job, false);
    REQUIRE(run.defect == RunDefect::none);
    CHECK(run.report.converged);
    const double R = 1 / std::sqrt(c), apex = R - std::sqrt(R * R - 1);
    const auto [centre, radius] = test::fit_sphere(run.positions);
    CHECK(radius == doctest::Approx(R).epsilon(2e-3));
    double top = 0, off = 0;
    for (size_t v = 0; v < input.size(); ++v) {
      top = std::max(top, std::abs(run.positions[v].z()));
      off = std::max(off, std::abs((run.positions[v] - centre).norm() - radius));
      if (job.problem->mesh().is_boundary_vertex(static_cast<int>(v))) CHECK(run.positions[v] == input[v]);
    }
    CHECK(top == doctest::Approx(apex).epsilon(5e-3));
    CHECK(off < 1e-3 * R);
    // The independent estimate (jet fitting) agrees: |K - c| fell by more than 100x.
    CHECK(run.estimate.result_median < 1e-2 * run.estimate.initial_median);
    // The dome itself is already near the cap: its height within 5% of the apex.
    CHECK(std::abs(job.start.height) == doctest::Approx(apex).epsilon(0.05));
    const nlohmann::json h = job_history_json(job, run);
    CHECK(h["start"]["method"] == "dome");
    CHECK(h["start"]["used"] == true);
    CHECK(h["start"]["height"] == job.start.height);
  }
  // K = 1.2: no cap through the unit circle (R < 1): no dome reaches the mean, the input stays.
  Job high = test::job({{"mesh", disc}, {"class", "cgc"}, {"params", {{"K", 1.2}}}});
  CHECK_FALSE(high.start.used);
  CHECK(high.start.reason.find("no dome has the target's mean Gaussian curvature 1.2") != std::string::npos);
  // A curved input is not the dome's business.
  const nlohmann::json cap = {{"generate", "sphere_cap"}};
  Job curved = test::job({{"mesh", cap}, {"class", "cgc"}, {"params", {{"K", 1.0}}}});
  CHECK_FALSE(curved.start.used);
  CHECK(curved.start.reason.find("not flat") != std::string::npos);
  // K <= 0 has no dome.
  Job zero = test::job({{"mesh", disc}, {"class", "cgc"}, {"params", {{"K", -1.0}}}});
  CHECK_FALSE(zero.start.used);
  CHECK(zero.start.reason.find("positive Gaussian curvature target") != std::string::npos);
}
