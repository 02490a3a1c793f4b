// The shape operator against analytic curvatures, and the surface classes of thesis
// 5.1-5.4 against their known solutions.
#include <doctest/doctest.h>

#include <kappa/optimizer.h>

#include "test_plugins.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

using namespace kappa;

namespace {

const nlohmann::json kOperatorTerms = nlohmann::json::parse(R"([
  {"term": "face_normals"}, {"term": "normal_cross_normal"}, {"term": "shape_operator"},
  {"term": "principal_curvature"}, {"term": "principal_direction"}
])");

// The initialised curvature fields (no iteration) of a generated mesh.
Fields initial_fields(const nlohmann::json& mesh) {
  Job job = test::job({{"mesh", mesh}, {"terms", kOperatorTerms}});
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

// Algebraic least-squares sphere through the points: returns (centre, radius).
std::pair<Vec3, double> fit_sphere(const std::vector<Vec3>& p) {
  Eigen::MatrixXd a(p.size(), 4);
  Eigen::VectorXd b(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    a.row(i) << 2 * p[i].x(), 2 * p[i].y(), 2 * p[i].z(), 1.0;
    b[i] = p[i].squaredNorm();
  }
  const Eigen::Vector4d s = a.colPivHouseholderQr().solve(b);
  const Vec3 c = s.head<3>();
  return {c, std::sqrt(s[3] + c.squaredNorm())};
}

double catenoid_neck(double radius, double height) {
  double a = 0.85 * radius;
  for (int i = 0; i < 100; ++i) {
    const double u = 0.5 * height / a;
    a -= (a * std::cosh(u) - radius) / (std::cosh(u) - u * std::sinh(u));
  }
  return a;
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

std::vector<Vec3> interior(const Run& r) {
  std::vector<Vec3> out;
  const Mesh& m = r.job.problem->mesh();
  for (int v = 0; v < m.num_vertices(); ++v)
    if (!m.is_boundary_vertex(v)) out.push_back(r.positions[v]);
  return out;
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

TEST_CASE("minimal-curvature and minimal-trace reproduce the catenoid at 40 x 21") {
  for (const char* cls : {"minimal-curvature", "minimal-trace"}) {
    CAPTURE(cls);
    const Run r = run({{"mesh", {{"generate", "cylinder"}, {"segments", 40}, {"rings", 21}}}, {"class", cls}});
    const double e = catenoid_error(r);
    MESSAGE(cls << ": max radial error " << 100 * e << "% after " << r.report.iterations.size() << " iterations ("
                << r.report.reason << ")");
    CHECK(e <= 0.01);
  }
}
