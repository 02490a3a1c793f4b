// Curvature energies (thesis 5.5, 5.6), curvature fairness (4.3) and closeness to the
// input, against known values and the behaviour the thesis reports on kink-and-buckle.
#include <doctest/doctest.h>

#include <kappa/geometry.h>
#include <kappa/optimizer.h>

#include <kappa/testing/analytic.h>
#include <kappa/testing/plugins.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>

using namespace kappa;
using test::fit_sphere;

namespace {


struct Run {
  Job job;
  RunReport report;
  std::vector<Vec3> positions;
};

Run run(const nlohmann::json& recipe) {
  Run r{test::job(recipe), {}, {}};
  r.report = optimize(*r.job.problem, r.job.options);
  r.positions = r.job.problem->model_positions();
  return r;
}

double metric(const std::vector<Metric>& ms, const std::string& name) {
  for (const auto& m : ms)
    if (m.name == name) return m.value;
  FAIL("no metric " << name);
  return 0;
}

// Kink-and-buckle (generator defaults: width 1, length 2, n 16, crease 30.6 degrees along
// the y axis at x = 0, bump of height 0.1 on the half x > 0 around s = 0.5).
// Crease angle: angle between the mean normals of the faces touching a crease vertex with
// |y| <= 0.3 on either side (the bump starts 0.1 away from the crease).
double crease_angle_deg(const Mesh& m, const std::vector<Vec3>& initial, const std::vector<Vec3>& p) {
  Vec3 left = Vec3::Zero(), right = Vec3::Zero();
  for (int f = 0; f < m.num_faces(); ++f) {
    bool touches = false;
    double side = 0;
    for (int v : m.face_vertices(f)) {
      if (std::abs(initial[v].x()) < 1e-9 && std::abs(initial[v].y()) <= 0.3) touches = true;
      side += initial[v].x();
    }
    if (!touches) continue;
    (side < 0 ? left : right) += face_vector_area2(m, p.data(), f).normalized();
  }
  return std::acos(std::clamp(left.normalized().dot(right.normalized()), -1.0, 1.0)) * 180 / std::numbers::pi;
}

// Height of the bump: largest distance above the plane of the half x > 0 (the plane of the
// fixed boundary of that half, through the crease line, normal (-sin b, 0, cos b)).
double buckle_height(const std::vector<Vec3>& initial, const std::vector<Vec3>& p) {
  const double b = 30.6 * std::numbers::pi / 360;
  const Vec3 n(-std::sin(b), 0, std::cos(b));
  double h = 0;
  for (size_t v = 0; v < p.size(); ++v)
    if (initial[v].x() > 0.05) h = std::max(h, n.dot(p[v]));
  return h;
}

const nlohmann::json kKink = {{"generate", "kink_buckle"}};

struct KinkResult {
  double angle0, angle, height0, height;
  Run r;
};

KinkResult kink_run(const std::string& cls, int iterations) {
  Job start = test::job({{"mesh", kKink}, {"class", cls}});
  const std::vector<Vec3> initial = start.problem->model_positions();
  const Mesh& m0 = start.problem->mesh();
  const double a0 = crease_angle_deg(m0, initial, initial), h0 = buckle_height(initial, initial);
  Run r = run({{"mesh", kKink}, {"class", cls}, {"stop", {{"max_iterations", iterations}}}});
  const double a = crease_angle_deg(r.job.problem->mesh(), initial, r.positions);
  const double h = buckle_height(initial, r.positions);
  MESSAGE(cls << " on kink-and-buckle (" << r.job.problem->mesh().num_vertices() << " V): crease " << a0 << " -> " << a
              << " deg, buckle height " << h0 << " -> " << h << " after " << r.report.iterations.size()
              << " iterations, " << r.report.seconds << " s (" << r.report.reason << ")");
  return {a0, a, h0, h, std::move(r)};
}

}  // namespace

TEST_CASE("curvature energies of a sphere of radius 2: Willmore 0, total 8 pi, total absolute 16 pi") {
  // total_absolute_curvature: the shape-operator term (added to class total-curvature);
  // edge_total_absolute_curvature: sum l_e theta_e, the energy of class total-absolute-curvature.
  const nlohmann::json sphere = {{"generate", "sphere"}, {"radius", 2.0}, {"subdivisions", 3}};
  const nlohmann::json shape_operator_tac = {{{"term", "total_absolute_curvature_energy"}, {"weight", 1e-5}}};
  std::map<std::string, double> value;
  for (const auto& [cls, name] : std::vector<std::pair<std::string, std::string>>{
           {"willmore-thesis", "willmore_energy"},
           {"total-curvature-thesis", "total_curvature"},
           {"total-curvature-thesis", "total_absolute_curvature"},
           {"total-absolute-curvature", "edge_total_absolute_curvature"}}) {
    nlohmann::json recipe = {{"mesh", sphere}, {"class", cls}, {"stop", {{"max_iterations", 1}}}};
    if (name == "total_absolute_curvature") recipe["terms"] = shape_operator_tac;
    Job job = test::job(recipe);
    const RunReport rep = optimize(*job.problem, job.options);
    value[name] = metric(rep.initial_metrics, name);
  }
  MESSAGE("sphere R=2 (642 V): Willmore " << value["willmore_energy"] << ", total " << value["total_curvature"]
                                          << " (8 pi = " << 8 * std::numbers::pi << "), total absolute "
                                          << value["total_absolute_curvature"] << ", on the edges "
                                          << value["edge_total_absolute_curvature"] << " (16 pi = " << 16 * std::numbers::pi
                                          << ")");
  CHECK(value["willmore_energy"] < 0.05);
  CHECK(value["total_curvature"] == doctest::Approx(8 * std::numbers::pi).epsilon(0.02));
  CHECK(value["total_absolute_curvature"] == doctest::Approx(16 * std::numbers::pi).epsilon(0.02));
  CHECK(value["edge_total_absolute_curvature"] == doctest::Approx(16 * std::numbers::pi).epsilon(0.02));
}

TEST_CASE("total-absolute-curvature on kink-and-buckle: the buckle goes, the crease stays, the L1 energy falls") {
  const KinkResult k = kink_run("total-absolute-curvature", 30);
  CHECK(k.angle0 == doctest::Approx(30.6).epsilon(0.001));
  CHECK(k.height0 == doctest::Approx(0.1).epsilon(0.001));
  CHECK(k.angle >= 0.8 * k.angle0);
  CHECK(k.height <= 0.2 * k.height0);
  // The reweighted rows minimise sum l_e abs(theta_e) (plus the soft closeness).
  const double e0 = metric(k.r.report.initial_metrics, "edge_total_absolute_curvature");
  const double e = metric(k.r.report.best_metrics, "edge_total_absolute_curvature");
  std::vector<double> per_iteration;
  for (const auto& it : k.r.report.iterations) per_iteration.push_back(metric(it.metrics, "edge_total_absolute_curvature"));
  REQUIRE(per_iteration.size() >= 10);
  MESSAGE("edge total absolute curvature " << e0 << " -> " << e << " (best iterate " << k.r.report.best_iteration
                                           << "; iteration 1: " << per_iteration[0] << ", 5: " << per_iteration[4]
                                           << ", last: " << per_iteration.back() << ")");
  CHECK(e < 0.5 * e0);
  CHECK(per_iteration.back() < 0.5 * e0);
}

TEST_CASE("total-absolute-curvature-shape-operator (the thesis's route) on kink-and-buckle: the same behaviour") {
  const KinkResult k = kink_run("total-absolute-curvature-shape-operator", 60);
  CHECK(k.angle >= 0.8 * k.angle0);
  CHECK(k.height <= 0.2 * k.height0);
  const double e0 = metric(k.r.report.initial_metrics, "total_absolute_curvature");
  const double e = metric(k.r.report.best_metrics, "total_absolute_curvature");
  MESSAGE("shape-operator total absolute curvature " << e0 << " -> " << e);
  CHECK(e < e0);
}

TEST_CASE("willmore and total-curvature on kink-and-buckle round the crease") {
  for (const std::string cls : {"willmore-thesis", "total-curvature-thesis"}) {
    CAPTURE(cls);
    const KinkResult k = kink_run(cls, cls == "willmore-thesis" ? 80 : 60);
    CHECK(k.angle <= 0.5 * k.angle0);
  }
}

TEST_CASE("willmore on a bulgy cylinder with both circles fixed gives a sphere zone") {
  // Tangential fairness 1e-3 instead of the class's 1e-2: with 1e-2 this anisotropic
  // 20 x 11 mesh (edges 0.31 around, 0.1 along) diverges at iteration 3.
  const Run r = run({{"mesh", {{"generate", "bulgy_cylinder"}}},
                     {"class", "willmore-thesis"},
                     {"terms", {{{"term", "fairness_tangential"}, {"weight", 1e-3}}}}});
  const auto [centre, radius] = fit_sphere(r.positions);
  double rms = 0;
  for (const auto& p : r.positions) rms += std::pow((p - centre).norm() - radius, 2);
  rms = std::sqrt(rms / static_cast<double>(r.positions.size()));
  MESSAGE("willmore bulgy cylinder: sphere fit R = " << radius << ", centre " << centre.transpose() << ", rms "
                                                     << 100 * rms / radius << "% of R after "
                                                     << r.report.iterations.size() << " iterations, "
                                                     << r.report.seconds << " s");
  CHECK(rms <= 0.01 * radius);
}


TEST_CASE("fairness_curvature evens out the principal curvatures of a perturbed cylinder") {
  // Hard rows plus curvature fairness only; boundary fixed. Spread of k1 over the interior
  // vertices (model units) before and after.
  const nlohmann::json mesh = {{"generate", "cylinder"}, {"segments", 30}, {"rings", 15},
                               {"perturb", 0.01},        {"seed", 2}};
  auto spread = [](const Run& r) {
    Fields f;
    r.job.problem->term_fields(f);
    const Field* k1 = f.find_vertex("k1");
    REQUIRE(k1 != nullptr);
    const Mesh& m = r.job.problem->mesh();
    double sum = 0, sq = 0;
    int n = 0;
    for (int v = 0; v < m.num_vertices(); ++v)
      if (!m.is_boundary_vertex(v)) {
        sum += k1->values[v];
        sq += k1->values[v] * k1->values[v];
        ++n;
      }
    return std::sqrt(std::max(0.0, sq / n - (sum / n) * (sum / n)));
  };
  const nlohmann::json terms = nlohmann::json::parse(R"([
    {"term": "fixed_boundary"}, {"term": "face_normals"}, {"term": "normal_cross_normal"},
    {"term": "shape_operator", "weight": 0.5}, {"term": "principal_curvature", "weight": 0.5},
    {"term": "principal_direction"}, {"term": "fairness_curvature", "weight": 1e-2},
    {"term": "fairness_tangential", "weight": 1e-2}])");
  Run before{test::job({{"mesh", mesh}, {"terms", terms}}), {}, {}};
  const double s0 = spread(before);
  const Run r = run({{"mesh", mesh}, {"terms", terms}, {"stop", {{"max_iterations", 15}}}});
  const double s1 = spread(r);
  nlohmann::json control_terms = terms;
  control_terms[6]["enabled"] = false;  // the same run without curvature fairness
  const Run c = run({{"mesh", mesh}, {"terms", control_terms}, {"stop", {{"max_iterations", 15}}}});
  const double s2 = spread(c);
  MESSAGE("perturbed cylinder: std of k1 " << s0 << " -> " << s1 << " after " << r.report.iterations.size()
                                           << " iterations; without fairness_curvature " << s2);
  CHECK(s1 < 0.5 * s0);
  CHECK(s1 < 0.5 * s2);
}

TEST_CASE("willmore: solves on a stale factor (solver.reuse) give the iterates of a factorisation per step") {
  // The perturbed icosphere: its convexified Newton models change little from one step to
  // the next, so most steps are solved by conjugate gradients on the previous factor.
  const nlohmann::json mesh = {{"generate", "sphere"}, {"subdivisions", 3}, {"perturb", 0.05}, {"seed", 1}};
  auto run = [&](bool reuse) {
    Job job = test::job({{"mesh", mesh}, {"class", "willmore"}, {"solver", {{"reuse", reuse}}}});
    job.options.max_iterations = 20;
    return optimize(*job.problem, job.options);
  };
  const RunReport with = run(true), without = run(false);
  MESSAGE("reuse: " << with.solver.factorize_count << " factorisations, " << with.solver.reused << " reused, "
                    << with.solver.reuse_applications << " preconditioner applications; without: "
                    << without.solver.factorize_count << " factorisations");
  CHECK(with.solver.reused > 0);
  CHECK(with.solver.factorize_count < without.solver.factorize_count);
  CHECK(without.solver.reused == 0);
  REQUIRE(with.iterations.size() == without.iterations.size());
  CHECK(with.best_iteration == without.best_iteration);
  for (size_t k = 0; k < with.iterations.size(); ++k) {
    CAPTURE(k);
    CHECK(with.iterations[k].energy.total == doctest::Approx(without.iterations[k].energy.total).epsilon(1e-9));
  }
  CHECK_THROWS_WITH_AS(test::job({{"mesh", mesh}, {"class", "willmore"}, {"solver", {{"reuse", "yes"}}}}),
                       doctest::Contains("solver.reuse must be true or false"), RecipeError);
}
