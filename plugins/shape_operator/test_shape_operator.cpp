// The shape operator against analytic curvatures, and the surface classes of thesis
// 5.1-5.4 against their known solutions.
#include <doctest/doctest.h>

#include <kappa/analytic_surfaces.h>
#include <kappa/curvature.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/term_check.h>

#include <kappa/testing/analytic.h>
#include <kappa/testing/plugins.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

using namespace kappa;
using test::catenoid_neck;
using test::fit_sphere;

namespace {

const nlohmann::json kOperatorTerms = nlohmann::json::parse(R"([
  {"term": "face_normals"}, {"term": "normal_cross_normal"}, {"term": "shape_operator"},
  {"term": "principal_curvature"}, {"term": "principal_direction"}
])");

// kOperatorTerms with the shape_operator term's calibration set.
nlohmann::json operator_terms(const std::string& calibration) {
  nlohmann::json t = kOperatorTerms;
  t[2]["params"] = {{"calibration", calibration}};
  return t;
}

// The initialised curvature fields (no iteration) of a generated mesh.
Fields initial_fields(const nlohmann::json& mesh, const std::string& calibration = "cubic") {
  Job job = test::job({{"mesh", mesh}, {"terms", operator_terms(calibration)}});
  Fields f;
  job.problem->term_fields(f);
  return f;
}

const std::vector<double>& field(const Fields& f, const char* name) {
  const Field* p = f.find_vertex(name);
  REQUIRE(p != nullptr);
  return p->values;
}

double quantile(std::vector<double> v, double q) {
  REQUIRE(!v.empty());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

struct Run {
  Job job;
  RunReport report;
  std::vector<Vec3> positions;
  Fields fields;
};

Run run(const nlohmann::json& recipe) {
  Run r{test::job(recipe), {}, {}, {}};
  r.report = optimize(*r.job.problem, r.job.options);
  r.positions = r.job.problem->model_positions();
  r.job.problem->term_fields(r.fields);
  return r;
}

double catenoid_error(const Run& r) {
  const double a = catenoid_neck(1.0, 1.0);
  double e = 0;
  for (const auto& p : r.positions) {
    const double exact = a * std::cosh(p.z() / a);
    e = std::max(e, std::abs(std::hypot(p.x(), p.y()) - exact) / exact);
  }
  return e;
}

}  // namespace

TEST_CASE("shape operator: an icosphere of radius 2 has k1 = k2 = 1/2 and H > 0") {
  const Fields f = initial_fields({{"generate", "sphere"}, {"radius", 2.0}, {"subdivisions", 4}});
  const auto& k1 = field(f, "k1");
  const auto& k2 = field(f, "k2");
  const auto& h = field(f, "H");
  REQUIRE(k1.size() == 2562);
  std::vector<double> err;
  for (size_t v = 0; v < k1.size(); ++v) {
    err.push_back(std::abs(k1[v] - 0.5) / 0.5);
    err.push_back(std::abs(k2[v] - 0.5) / 0.5);
  }
  const double median = quantile(err, 0.5), p90 = quantile(err, 0.9);
  MESSAGE("icosphere R=2: median relative error " << 100 * median << "%, p90 " << 100 * p90 << "%");
  CHECK(median < 0.01);
  CHECK(p90 < 0.02);
  CHECK(*std::min_element(h.begin(), h.end()) > 0.0);
}

TEST_CASE("shape operator: a cylinder of radius 1/2 has |k1| = 2, k2 = 0, d1 around the axis") {
  const Fields f =
      initial_fields({{"generate", "cylinder"}, {"radius", 0.5}, {"height", 2.0}, {"segments", 40}, {"rings", 41}});
  const auto& k1 = field(f, "k1");
  const auto& k2 = field(f, "k2");
  const auto& d1z = field(f, "d1z");
  const auto& d2z = field(f, "d2z");
  double big = 0, small = 0, axial = 0, around = 0;
  for (size_t v = 40; v + 40 < k1.size(); ++v) {  // interior rings
    big = std::max(big, std::abs(std::abs(k1[v]) - 2.0));
    small = std::max(small, std::abs(k2[v]));
    around = std::max(around, std::abs(d1z[v]));      // d1 (of k1 = 2) circumferential
    axial = std::max(axial, 1.0 - std::abs(d2z[v]));  // d2 (of k2 = 0) along the axis
  }
  MESSAGE("cylinder R=0.5: max | |k1| - 2 | = " << big << ", max |k2| = " << small << ", max |d1.z| = " << around
                                                << ", max 1 - |d2.z| = " << axial);
  CHECK(big < 0.02);
  CHECK(small < 0.04);
  CHECK(around < 1e-6);
  CHECK(axial < 1e-6);
  CHECK(k1[100] > 0);  // normals point away from the axis: H > 0
}

TEST_CASE("shape operator: z = x^2 - y^2 has k = +2 and -2 at the origin") {
  const Fields f = initial_fields({{"generate", "saddle"}, {"size", 0.5}, {"n", 41}, {"a", 1.0}});
  const int centre = 20 * 41 + 20;
  const double k1 = field(f, "k1")[centre], k2 = field(f, "k2")[centre];
  MESSAGE("saddle at the origin: k1 = " << k1 << ", k2 = " << k2);
  CHECK(k1 == doctest::Approx(2.0).epsilon(0.03));
  CHECK(k2 == doctest::Approx(-2.0).epsilon(0.03));
}

TEST_CASE("shape operator: the quadratic calibration is exact at the distorted stars of a radial cap") {
  // The radial disc pattern of sphere_cap has six "spoke" vertices per ring whose stars are
  // wedge-shaped; the area calibration splits k1, k2 wrongly there (trace right, K wrong).
  const nlohmann::json cap = {{"generate", "sphere_cap"}, {"sphere_radius", 1.0}, {"cap_radius", 0.8}};
  double worst[2] = {0, 0};
  const char* names[2] = {"area", "quadratic"};
  for (int c = 0; c < 2; ++c) {
    const Fields f = initial_fields(cap, names[c]);
    const auto& k = field(f, "K");
    const auto& k1 = field(f, "k1");  // 0 at the boundary, which carries no curvature
    for (size_t v = 0; v < k.size(); ++v)
      if (k1[v] != 0.0) worst[c] = std::max(worst[c], std::abs(k[v] - 1.0));
  }
  MESSAGE("unit sphere cap, max |K - 1|: area " << worst[0] << ", quadratic " << worst[1]);
  CHECK(worst[0] > 0.1);   // measured 0.153 (spoke vertices of ring 2)
  CHECK(worst[1] < 0.02);  // measured 0.013
}

TEST_CASE("shape operator: the term starts from the operator kappa curvature reports, weak stars included") {
  // A random sphere of 2000 vertices has 54 weak stars (valence 3 and 4 among them), whose
  // rows take the neighbours' operator as the blend target: the term's initialisation
  // solves that coupling as curvature_shape_operator() does, so both give the same k1, k2.
  kappa::AnalyticMeshSpec spec;
  spec.surface = "sphere";
  spec.vertices = 2000;
  const Mesh source = Mesh::build(kappa::analytic_mesh(spec).soup, "sphere");
  const std::string path = (std::filesystem::temp_directory_path() / "kappa_test_weak_stars.obj").string();
  write_mesh(path, source);
  const LoadedMesh in = read_mesh(path);
  ShapeOperatorCalibrationStats stats;
  // The default calibration (cubic) of both.
  const auto c = curvature_shape_operator(in.mesh, in.mesh.positions(), ShapeOperatorCalibration::cubic, &stats);
  const Fields f = initial_fields({{"file", path}});
  const auto& k1 = field(f, "k1");
  const auto& k2 = field(f, "k2");
  REQUIRE(k1.size() == c.size());
  double worst = 0, worst_weak = 0;
  for (size_t v = 0; v < c.size(); ++v) {
    REQUIRE(c[v].valid);
    const double d = std::max(std::abs(k1[v] - c[v].k1), std::abs(k2[v] - c[v].k2));
    worst = std::max(worst, d);
    if (in.mesh.valence(static_cast<int>(v)) <= 4)
      worst_weak = std::max({worst_weak, std::abs(k1[v] - 1.0), std::abs(k2[v] - 1.0)});
  }
  MESSAGE("random sphere 2000: weak stars " << stats.weak << ", max |k_term - k_curvature| " << worst
                                             << ", max e_k at valence <= 4 " << worst_weak);
  CHECK(stats.weak > 20);
  CHECK(worst < 1e-9);
  CHECK(worst_weak < 0.01);  // with the area value as the target (the rule before), max e_k was 0.59
  // After a refresh (the targets from the initialised neighbours) the rows hold exactly.
  {
    Job job = test::job({{"mesh", {{"file", path}}}, {"terms", kOperatorTerms}});
    job.problem->refresh(0);
    job.problem->evaluate(0);
    std::vector<double> sums;
    job.problem->term_sums(sums);
    REQUIRE(sums.size() == 5);
    MESSAGE("shape_operator rows after the refresh: sum of squares " << sums[2]);
    CHECK(sums[2] < 1e-20);
  }
  // The weak stars' target is a per-iteration constant: gradients stay exact, rows quadratic.
  spec.vertices = 300;
  write_mesh(path, Mesh::build(kappa::analytic_mesh(spec).soup, "small sphere"));
  const LoadedMesh small = read_mesh(path);
  curvature_shape_operator(small.mesh, small.mesh.positions(), ShapeOperatorCalibration::quadratic, &stats);
  CHECK(stats.weak > 0);
  Job job = test::job({{"mesh", {{"file", path}}}, {"terms", kOperatorTerms}});
  std::filesystem::remove(path);
  for (const auto& r : check_terms(*job.problem)) {
    CAPTURE(r.term);
    CHECK(r.gradient_error < 1e-6);
    CHECK(r.quadratic_error < 1e-9);
  }
}

TEST_CASE("shape operator: every calibration has exact gradients and quadratic rows on a distorted mesh") {
  for (const std::string calibration : {"area", "quadratic", "cubic"}) {
    CAPTURE(calibration);
    Job job = test::job({{"mesh", {{"generate", "sphere_cap"}, {"rings", 3}, {"perturb", 0.05}, {"seed", 2}}},
                         {"terms", operator_terms(calibration)}});
    for (const auto& r : check_terms(*job.problem)) {
      CAPTURE(r.term);
      CHECK(r.gradient_error < 1e-6);
      CHECK(r.quadratic_error < 1e-9);
    }
  }
}

TEST_CASE("minimal-curvature and minimal-trace reproduce the catenoid at 40 x 21") {
  for (const std::string cls : {"minimal-curvature", "minimal-trace"}) {
    CAPTURE(cls);
    const Run r = run({{"mesh", {{"generate", "cylinder"}, {"segments", 40}, {"rings", 21}}}, {"class", cls}});
    const double e = catenoid_error(r);
    MESSAGE(cls << ": max radial error " << 100 * e << "% after " << r.report.iterations.size() << " iterations ("
                << r.report.reason << ")");
    CHECK(e <= 0.01);
  }
}

namespace {
// Distance of p to the helicoid x = u cos v, y = u sin v, z = pitch v / (2 pi): for fixed v
// the best u is the projection, so minimise over v near z / c by a fine 1D search.
double helicoid_distance(const Vec3& p, double pitch) {
  const double c = pitch / (2 * M_PI), v0 = p.z() / c;
  double best = INFINITY;
  for (int d = -800; d <= 800; ++d) {
    const double v = v0 + 1e-3 * d;
    best = std::min(best, std::hypot(-p.x() * std::sin(v) + p.y() * std::cos(v), p.z() - c * v));
  }
  return best;
}
}  // namespace

TEST_CASE("minimal-curvature: a perturbed helicoid with fixed boundary returns to the helicoid") {
  const nlohmann::json mesh = {{"generate", "helicoid"}, {"pitch", 4.0}, {"nu", 21}, {"nv", 37},
                               {"perturb", 0.02},        {"seed", 3}};
  Job start = test::job({{"mesh", mesh}, {"class", "minimal-curvature"}});
  double before = 0;
  for (const auto& p : start.problem->model_positions()) before = std::max(before, helicoid_distance(p, 4.0));
  const Run r = run({{"mesh", mesh}, {"class", "minimal-curvature"}});
  double after = 0;
  for (const auto& p : r.positions) after = std::max(after, helicoid_distance(p, 4.0));
  MESSAGE("helicoid (width 2): max distance " << before << " -> " << after << " after "
                                              << r.report.iterations.size() << " iterations");
  CHECK(before > 0.015);
  CHECK(after <= 0.01);  // 0.5% of the width
}

// Figure 5.5 at the thesis's size (209 vertices): its recipe (smaller damping, shorter ramp)
// converges where the class's defaults end at the 60-iteration limit with the energy still
// falling by a quarter per iteration, and reaches the same discrete minimiser. At this size
// that minimiser lies up to 0.045 from the smooth helicoid (measured; the 777-vertex case
// above comes within 0.01), farther than the 0.02 perturbation: the one-ring shape operator
// on so coarse a grid, not the solver (the class's defaults reach the same surface).
TEST_CASE("minimal-curvature: the thesis-size helicoid recipe converges to the class's minimiser") {
#ifndef KAPPA_SOURCE_DIR
  MESSAGE("skipped: docs/recipes is not at hand outside the source tree");
#else
  const auto path = std::filesystem::path(KAPPA_SOURCE_DIR) / "docs" / "recipes" / "helicoid_thesis_size.json";
  std::ifstream in(path);
  REQUIRE(in.good());
  nlohmann::json recipe = nlohmann::json::parse(in);
  recipe.erase("output");
  const Run fast = run(recipe);
  nlohmann::json defaults = {{"mesh", recipe["mesh"]}, {"class", recipe["class"]}};
  const Run slow = run(defaults);
  REQUIRE(fast.positions.size() == 209);
  double apart = 0, distance = 0;
  for (size_t i = 0; i < fast.positions.size(); ++i) {
    apart = std::max(apart, (fast.positions[i] - slow.positions[i]).norm());
    distance = std::max(distance, helicoid_distance(fast.positions[i], 4.0));
  }
  MESSAGE("helicoid at 209 vertices: the recipe " << fast.report.iterations.size() << " iterations ("
          << fast.report.reason << "), the class's defaults " << slow.report.iterations.size() << " ("
          << slow.report.reason << "); results apart by " << apart << ", distance to the helicoid " << distance);
  CHECK(fast.report.converged);
  CHECK(fast.report.iterations.size() <= 40);  // measured 26
  CHECK_FALSE(slow.report.converged);          // what the recipe is for
  CHECK(apart <= 2e-3);                        // measured 4.3e-4 (of a width of 2)
  CHECK(distance <= 0.05);                     // measured 0.0447
#endif
}

TEST_CASE("developable: a hyperboloid between two unit circles becomes the cylinder") {
  const Run r = run({{"mesh", {{"generate", "hyperboloid"}}}, {"class", "developable-thesis"}});
  double worst = 0;
  for (const auto& p : r.positions) worst = std::max(worst, std::abs(std::hypot(p.x(), p.y()) - 1.0));
  const auto& k = field(r.fields, "K");
  const auto& k1 = field(r.fields, "k1");
  const Mesh& m = r.job.problem->mesh();
  double kmax = 0, k1min = INFINITY;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (!m.is_boundary_vertex(v)) {
      kmax = std::max(kmax, std::abs(k[v]));
      k1min = std::min(k1min, k1[v]);
    }
  MESSAGE("developable: max |r - 1| = " << worst << ", max |k1 k2| = " << kmax << ", min k1 = " << k1min << " after "
                                         << r.report.iterations.size() << " iterations (" << r.report.reason << ")");
  CHECK(worst <= 0.02);
  CHECK(kmax <= 1e-3);
  CHECK(k1min > 0.9);  // the non-zero curvature of the unit cylinder is 1
  // The independent check: Gaussian curvature by the osculating paraboloid (thesis 2.2.4),
  // issue 3's bound. The default hyperboloid has aligned rings (stagger = 0), so the
  // cylinder is a developable polyhedron; measured max 1.2e-6, max |r - 1| 1.3e-7.
  std::vector<double> kps;
  for (const auto& c : curvature_paraboloid(m, r.positions))
    if (c.valid) kps.push_back(std::abs(c.K()));
  std::sort(kps.begin(), kps.end());
  const double kp = kps.back(), kmed = kps[kps.size() / 2];
  MESSAGE("developable: |K| by the osculating paraboloid: max " << kp << ", median " << kmed);
  CHECK(kp <= 1e-3);
  CHECK(worst <= 1e-3);  // far inside the issue's 2%
}

TEST_CASE("developable: on the staggered hyperboloid the limit is the mesh, not the class") {
  // Staggered rings (the cylinder's pattern): polyhedra inscribed in the cylinder are
  // Schwarz-lantern-like, and both estimators read |K| ~ 0.04 on the exact cylinder of this
  // resolution (docs/surface-classes.md); the class still gets within 2% of the radius.
  const Run r = run({{"mesh", {{"generate", "hyperboloid"}, {"stagger", 1}}}, {"class", "developable-thesis"}});
  double worst = 0;
  for (const auto& p : r.positions) worst = std::max(worst, std::abs(std::hypot(p.x(), p.y()) - 1.0));
  MESSAGE("developable, staggered 20 x 11: max |r - 1| = " << worst << " after " << r.report.iterations.size()
                                                            << " iterations");
  CHECK(worst <= 0.004);  // measured 0.0020 (area calibration: 0.0062)
}

TEST_CASE("cgc: K = 1 on a cap of the radius-1.5 sphere gives a cap of the unit sphere") {
  const Run r = run({{"mesh", {{"generate", "sphere_cap"}, {"sphere_radius", 1.5}, {"cap_radius", 0.8}}},
                     {"class", "cgc-thesis"},
                     {"params", {{"K", 1.0}}}});
  const auto [centre, radius] = fit_sphere(r.positions);
  const auto& k = field(r.fields, "K");
  const Mesh& m = r.job.problem->mesh();
  double worst = 0;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (!m.is_boundary_vertex(v)) worst = std::max(worst, std::abs(k[v] - 1.0));
  MESSAGE("cgc K=1: sphere-fit R = " << radius << ", max |K - 1| (own k1 k2) = " << worst << " after "
                                     << r.report.iterations.size() << " iterations");
  CHECK(radius == doctest::Approx(1.0).epsilon(0.01));
  CHECK(worst <= 0.03);  // measured 0.015
  // The independent check, issue 3's bound: K by the osculating paraboloid within 5% of 1
  // at every interior vertex (measured max 2.9%, median 1.3%; the paraboloid itself reads
  // about +1% on the exact unit cap of this mesh).
  std::vector<double> kps;
  for (const auto& c : curvature_paraboloid(m, r.positions))
    if (c.valid) kps.push_back(std::abs(c.K() - 1.0));
  std::sort(kps.begin(), kps.end());
  const double kp = kps.back(), kmed = kps[kps.size() / 2];
  MESSAGE("cgc K=1: |K - 1| by the osculating paraboloid: max " << kp << ", median " << kmed);
  CHECK(kp <= 0.05);
  CHECK(kmed <= 0.025);
}

TEST_CASE("cmc: H = 1 on the unit disc gives a spherical cap of radius 1") {
  const Run r = run({{"mesh", {{"generate", "disc"}}}, {"class", "cmc-thesis"}, {"params", {{"H", 1.0}}}});
  const auto [centre, radius] = fit_sphere(r.positions);
  double rms = 0;
  for (const auto& p : r.positions) rms += std::pow((p - centre).norm() - radius, 2);
  rms = std::sqrt(rms / static_cast<double>(r.positions.size())) / radius;
  const auto& h = field(r.fields, "H");
  MESSAGE("cmc H=1: sphere-fit R = " << radius << ", rms " << 100 * rms << "%, centre z " << centre.z() << ", H[0] = "
                                     << h[0] << " after " << r.report.iterations.size() << " iterations");
  CHECK(radius == doctest::Approx(1.0).epsilon(0.01));
  CHECK(rms < 0.005);
  CHECK(h[0] == doctest::Approx(1.0).epsilon(0.05));  // the centre vertex, docs/architecture.md, Conventions
}

TEST_CASE("re-initialisation: a 20 x 11 catenoid run ends where the run without it ends") {
  const nlohmann::json mesh = {{"generate", "cylinder"}, {"segments", 20}, {"rings", 11}};
  const Run plain = run({{"mesh", mesh}, {"class", "minimal-curvature"}});
  const Run re = run({{"mesh", mesh}, {"class", "minimal-curvature"}, {"stop", {{"reinitialize_at", {5, 20}}}}});
  const double e0 = catenoid_error(plain), e1 = catenoid_error(re);
  MESSAGE("minimal-curvature 20x11: max radial error " << 100 * e0 << "%, with re-initialisation at 5 and 20: "
                                                       << 100 * e1 << "%");
  CHECK(e0 <= 0.035);  // coarse mesh: discretisation error of the (k1 + k2) target
  CHECK(e1 == doctest::Approx(e0).epsilon(0.1));
}
