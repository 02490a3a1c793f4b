// Each fairness term fairs: a bumpy flat grid with its boundary fixed flattens; an
// in-plane jittered grid returns to regular spacing under tangential fairness.
#include <doctest/doctest.h>

#include <kappa/optimizer.h>
#include <kappa/term_check.h>

#include <kappa/testing/plugins.h>

#include <cmath>

using namespace kappa;

namespace {
double max_abs_z(const std::vector<Vec3>& p) {
  double z = 0;
  for (const auto& q : p) z = std::max(z, std::abs(q.z()));
  return z;
}

nlohmann::json fair_recipe(const std::string& term, bool quad) {
  nlohmann::json terms = {{{"term", "fixed_boundary"}}, {{"term", "face_normals"}}, {{"term", term}, {"weight", 1.0}}};
  return {{"mesh", {{"generate", "saddle"}, {"a", 0.0}, {"n", 9}, {"quad", quad}, {"perturb", 0.05}, {"seed", 2}}},
          {"terms", terms},
          {"stop", {{"max_iterations", 40}}}};
}
}  // namespace

TEST_CASE("fairness terms flatten a bumpy plane with a fixed boundary") {
  for (const std::string term : {"fairness_laplacian", "fairness_squared_midpoint", "fairness_gauss_image"}) {
    for (bool quad : {false, true}) {
      CAPTURE(term);
      CAPTURE(quad);
      Job job = test::job(fair_recipe(term, quad));
      const double before = max_abs_z(job.problem->model_positions());
      REQUIRE(before > 0.01);
      optimize(*job.problem, job.options);
      const double after = max_abs_z(job.problem->model_positions());
      MESSAGE(term << (quad ? " (quads)" : " (triangles)") << ": max |z| " << before << " -> " << after);
      CHECK(after < (term == "fairness_squared_midpoint" ? 0.5 : 0.1) * before);
    }
  }
}

TEST_CASE("tangential fairness restores the spacing of an in-plane jittered grid, not its height") {
  nlohmann::json r = {{"mesh", {{"generate", "saddle"}, {"a", 0.0}, {"n", 9}, {"quad", true}, {"perturb", 0.04},
                                {"perturb_mode", "random"}, {"seed", 4}}},
                      {"terms", {{{"term", "fixed_boundary"}}, {{"term", "fairness_tangential"}}}},
                      {"stop", {{"max_iterations", 30}}}};
  Job job = test::job(r);
  auto spread = [&](const std::vector<Vec3>& p) {  // in-plane deviation from the regular grid
    double d = 0;
    const int n = 9;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3& q = p[i * n + j];  // generator order: x outer, y inner
        d = std::max(d, std::hypot(q.x() - (-0.5 + double(i) / (n - 1)), q.y() - (-0.5 + double(j) / (n - 1))));
      }
    return d;
  };
  const auto p0 = job.problem->model_positions();
  optimize(*job.problem, job.options);
  const auto p1 = job.problem->model_positions();
  MESSAGE("in-plane deviation " << spread(p0) << " -> " << spread(p1));
  CHECK(spread(p1) < 0.2 * spread(p0));
  CHECK(max_abs_z(p1) > 0.5 * max_abs_z(p0));  // the height is not tangential
}

TEST_CASE("edge-length fairness equalises the edges of a face") {
  nlohmann::json r = {{"mesh", {{"generate", "saddle"}, {"a", 0.0}, {"n", 7}, {"perturb", 0.05},
                                {"perturb_mode", "random"}, {"seed", 9}}},
                      {"terms", {{{"term", "fixed_boundary"}}, {{"term", "fairness_edge_length"}, {"weight", 1.0}},
                                 {{"term", "fairness_laplacian"}, {"weight", 1e-3}}}},
                      {"stop", {{"max_iterations", 40}}}};
  Job job = test::job(r);
  auto ratio = [&] {  // mean over faces of (longest / shortest edge)
    const auto p = job.problem->model_positions();
    const Mesh& m = job.problem->mesh();
    double s = 0;
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      double lo = 1e300, hi = 0;
      for (size_t k = 0; k < fv.size(); ++k) {
        const double l = (p[fv[k]] - p[fv[(k + 1) % fv.size()]]).norm();
        lo = std::min(lo, l);
        hi = std::max(hi, l);
      }
      s += hi / lo;
    }
    return s / m.num_faces();
  };
  const double before = ratio();
  optimize(*job.problem, job.options);
  const double after = ratio();
  MESSAGE("mean longest/shortest edge per face " << before << " -> " << after);
  CHECK(after < before);
}

TEST_CASE("shape regularity opens the smallest angles of a jittered planar triangulation") {
  nlohmann::json r = {{"mesh", {{"generate", "saddle"}, {"a", 0.0}, {"n", 9}, {"quad", false}, {"perturb", 0.04},
                                {"perturb_mode", "random"}, {"seed", 5}}},
                      {"terms", {{{"term", "fixed_boundary"}}, {{"term", "shape_regularity"}, {"weight", 1.0}},
                                 {{"term", "fairness_laplacian"}, {"weight", 1e-3}}}},
                      {"stop", {{"max_iterations", 40}}}};
  Job job = test::job(r);
  auto smallest_angle = [&] {  // degrees, over every corner
    const auto p = job.problem->model_positions();
    const Mesh& m = job.problem->mesh();
    double lo = 180;
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      for (size_t k = 0; k < 3; ++k) {
        const Vec3 u = p[fv[(k + 1) % 3]] - p[fv[k]], w = p[fv[(k + 2) % 3]] - p[fv[k]];
        lo = std::min(lo, std::acos(u.dot(w) / (u.norm() * w.norm())) * 180 / M_PI);
      }
    }
    return lo;
  };
  const double before = smallest_angle();
  optimize(*job.problem, job.options);
  const double after = smallest_angle();
  MESSAGE("smallest angle " << before << " -> " << after << " degrees");
  // Measured 18.4 -> 23.2 (the boundary is fixed, so its corners cannot open).
  CHECK(after > before + 3);
}

namespace {

// A problem of one fairness term and its positions scaled about the origin: the total
// area of the unscaled triangles (problem units) and the term's energy at scale s.
struct ScaledEnergy {
  Problem& p;
  std::vector<double> x0 = p.x();
  double input_area() const {
    double area = 0;
    const Mesh& m = p.mesh();
    const auto* q = reinterpret_cast<const Vec3*>(x0.data());
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      area += 0.5 * (q[fv[1]] - q[fv[0]]).cross(q[fv[2]] - q[fv[0]]).norm();
    }
    return area;
  }
  double operator()(double s) {
    for (size_t i = 0; i < x0.size(); ++i) p.x()[i] = s * x0[i];
    p.refresh(0);
    p.evaluate(0);
    std::vector<double> sums;
    p.term_sums(sums);
    REQUIRE(sums.size() == 1);
    return sums[0];
  }
};

}  // namespace

TEST_CASE("area distortion: sum A0 log^2(A / A0), zero at the input, what a uniform shrink costs") {
  // The icosphere scaled about the origin by s: every triangle's area by s^2, so the energy
  // is the total input area times (2 log s)^2, whatever the shape (conformal_distortion:
  // zero for any scaling).
  Job job = test::job({{"mesh", {{"generate", "sphere"}, {"subdivisions", 2}}},
                       {"terms", {{{"term", "area_distortion"}, {"weight", 1.0}}}}});
  ScaledEnergy energy{*job.problem};
  const double area = energy.input_area();
  CHECK(energy(1.0) == doctest::Approx(0.0).epsilon(1e-12));
  for (const double s : {0.5, 0.9, 2.0}) {
    CAPTURE(s);
    CHECK(energy(s) == doctest::Approx(area * std::pow(2 * std::log(s), 2)).epsilon(1e-9));
  }
  // A barrier: shrinking by 1e-4 costs (2 log 1e-4)^2 = 339 times the area.
  CHECK(energy(1e-4) > 300 * area);
  // closed_only: the sphere keeps its rows, a disc (a boundary) has none.
  auto rows = [](const nlohmann::json& mesh) {
    Job j = test::job({{"mesh", mesh},
                       {"terms", {{{"term", "area_distortion"}, {"params", {{"closed_only", true}}}}}}});
    return j.problem->num_rows();
  };
  CHECK(rows({{"generate", "sphere"}, {"subdivisions", 2}}) == 320);
  CHECK(rows({{"generate", "disc"}, {"rings", 4}}) == 0);
}

TEST_CASE("area floor: free above ratio A0, sum A0 (ratio A0 / A - 1)^2 below, exact gradients where it acts") {
  // The icosphere scaled by s: every triangle's area by s^2, so with ratio 0.01 the energy
  // is 0 while s^2 >= 0.01 and the total input area times (0.01 / s^2 - 1)^2 below.
  auto make = [](double ratio) {
    return test::job({{"mesh", {{"generate", "sphere"}, {"subdivisions", 2}}},
                      {"terms", {{{"term", "area_floor"}, {"weight", 1.0}, {"params", {{"ratio", ratio}}}}}}});
  };
  Job job = make(1e-2);
  ScaledEnergy energy{*job.problem};
  const double area = energy.input_area();
  CHECK(energy(1.0) == 0.0);
  CHECK(energy(0.2) == 0.0);  // s^2 = 0.04: above the floor
  CHECK(energy(0.05) == doctest::Approx(area * 9.0).epsilon(1e-9));  // 0.01 / 0.0025 - 1 = 3
  CHECK(energy(0.005) == doctest::Approx(area * std::pow(399.0, 2)).epsilon(1e-9));
  // Gradients where the rows act: ratio 1 and the sphere shrunk by 0.9 (at the input every
  // row is inactive, where a check cannot fail).
  Job active = make(1.0);
  for (double& v : active.problem->x()) v *= 0.9;
  const auto results = check_terms(*active.problem);
  REQUIRE(results.size() == 1);
  CHECK(term_check_failures(results[0]) == "");
  CHECK_THROWS_AS(make(0.0), RecipeError);
  CHECK_THROWS_AS(make(2.0), RecipeError);
}
