// Tests of the curvature estimators (kappa/curvature.h) on generated meshes with known
// curvature: icosphere R = 2, open cylinder R = 0.5, saddle z = x^2 - y^2, torus.
// Both the calibrated shape operator and the osculating paraboloid must reach the
// analytic values, converge under refinement, keep the sign convention (sphere H > 0
// with outward normals) and give the principal directions (cylinder).
// Set KAPPA_CURVATURE_TABLE=1 to print the error tables of docs/curvature.md.
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/generate.h>

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <numbers>
#include <string>
#include <vector>

using kappa::Mesh;
using kappa::Vec3;
using kappa::VertexCurvature;

namespace {


Mesh make(const std::string& shape, std::map<std::string, double> params) {
  kappa::ShapeSpec spec;
  spec.shape = shape;
  spec.params = std::move(params);
  return Mesh::build(kappa::generate(spec).soup, shape);
}

bool print_tables() {
  const char* e = std::getenv("KAPPA_CURVATURE_TABLE");
  return e && *e && std::string(e) != "0";
}

double median(std::vector<double> x) {
  if (x.empty()) return NAN;
  std::sort(x.begin(), x.end());
  const size_t m = x.size() / 2;
  return x.size() % 2 ? x[m] : 0.5 * (x[m - 1] + x[m]);
}
double quantile(std::vector<double> x, double q) {
  std::sort(x.begin(), x.end());
  return x[std::min(x.size() - 1, static_cast<size_t>(q * (x.size() - 1) + 0.5))];
}

struct Exact {
  double k1, k2;
};

// Error statistics of max(|k1 - k1*|, |k2 - k2*|) / scale over the interior vertices
// (and, for `skip`, not those within one ring of the boundary).
struct ErrorStats {
  double median = NAN, p90 = NAN, max = NAN;
  int count = 0, invalid = 0;
};

ErrorStats errors(const Mesh& mesh, const std::vector<VertexCurvature>& c,
                  const std::function<Exact(const Vec3&)>& exact, double scale, int skip_rings = 0) {
  std::vector<char> skip(mesh.num_vertices(), 0);
  for (int v = 0; v < mesh.num_vertices(); ++v) skip[v] = mesh.is_boundary_vertex(v);
  for (int r = 0; r < skip_rings; ++r) {
    auto s = skip;
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (skip[v])
        for (int j : mesh.vertex_neighbors(v)) s[j] = 1;
    skip = s;
  }
  std::vector<double> e;
  ErrorStats out;
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    if (skip[v]) continue;
    if (!c[v].valid) {
      ++out.invalid;
      continue;
    }
    const Exact x = exact(mesh.position(v));
    e.push_back(std::max(std::abs(c[v].k1 - x.k1), std::abs(c[v].k2 - x.k2)) / scale);
  }
  out.count = static_cast<int>(e.size());
  if (e.empty()) return out;
  out.median = median(e);
  out.p90 = quantile(e, 0.9);
  out.max = *std::max_element(e.begin(), e.end());
  return out;
}

struct Row {
  std::string label;
  int nv;
  double h;
  ErrorStats so, pb;
};

void print(const std::string& title, const std::vector<Row>& rows) {
  if (!print_tables()) return;
  std::printf("\n%s\n| mesh | V | h | shape op. median | p90 | max | order | paraboloid median | p90 | max | order |\n",
              title.c_str());
  for (size_t i = 0; i < rows.size(); ++i) {
    const Row& r = rows[i];
    auto order = [&](double e, double e_prev) {
      return i == 0 ? std::string("-")
                    : std::to_string(std::log(e_prev / e) / std::log(rows[i - 1].h / r.h)).substr(0, 4);
    };
    std::printf("| %s | %d | %.4f | %.3e | %.3e | %.3e | %s | %.3e | %.3e | %.3e | %s |\n", r.label.c_str(), r.nv, r.h,
                r.so.median, r.so.p90, r.so.max, order(r.so.median, i ? rows[i - 1].so.median : 0).c_str(),
                r.pb.median, r.pb.p90, r.pb.max, order(r.pb.median, i ? rows[i - 1].pb.median : 0).c_str());
  }
}

double order(const Row& coarse, const Row& fine, double ErrorStats::*field, bool shape_op) {
  const double a = shape_op ? coarse.so.*field : coarse.pb.*field;
  const double b = shape_op ? fine.so.*field : fine.pb.*field;
  return std::log(a / b) / std::log(coarse.h / fine.h);
}

}  // namespace

TEST_CASE("shape operator calibration and sign on the icosphere R = 2") {
  const double radius = 2;
  std::vector<Row> rows;
  for (int s : {3, 4, 5}) {
    const Mesh m = make("sphere", {{"radius", radius}, {"subdivisions", s}});
    const auto so = kappa::curvature_shape_operator(m, m.positions());
    const auto pb = kappa::curvature_paraboloid(m, m.positions());
    auto exact = [&](const Vec3&) { return Exact{1 / radius, 1 / radius}; };
    const double h = kappa::mean_edge_length(m, m.positions().data());  // the h of the orders
    rows.push_back({"s=" + std::to_string(s), m.num_vertices(), h, errors(m, so, exact, 1 / radius),
                    errors(m, pb, exact, 1 / radius)});
    // Every vertex of a closed mesh is estimated; outward normals give H > 0, K > 0.
    for (int v = 0; v < m.num_vertices(); ++v) {
      REQUIRE(so[v].valid);
      REQUIRE(pb[v].valid);
      CHECK(so[v].H() > 0);
      CHECK(pb[v].H() > 0);
      CHECK(so[v].k1 >= so[v].k2);
      CHECK(pb[v].k1 >= pb[v].k2);
      CHECK(so[v].normal.dot(m.position(v).normalized()) > 0.999);
    }
    // The 12 valence-5 vertices (the icosahedron's corners) keep an O(1) error of the
    // shape operator that does not shrink under refinement (the normal-cycle estimate
    // converges as a measure, not pointwise at irregular vertices): report them apart.
    double worst6 = 0, worst5_lo = 1e9, worst5_hi = 0;
    for (int v = 0; v < m.num_vertices(); ++v) {
      const double e = std::max(std::abs(so[v].k1 - 0.5), std::abs(so[v].k2 - 0.5)) / 0.5;
      if (m.valence(v) == 5) {
        worst5_lo = std::min(worst5_lo, e);
        worst5_hi = std::max(worst5_hi, e);
      } else {
        worst6 = std::max(worst6, e);
      }
    }
    if (print_tables())
      std::printf("sphere s=%d shape op: max error at valence 6 %.3e; at the valence-5 vertices %.4e .. %.4e "
                  "(k1 %.5f k2 %.5f at vertex 0, valence %d)\n",
                  s, worst6, worst5_lo, worst5_hi, so[0].k1, so[0].k2, m.valence(0));
    if (s == 5) {
      // The thesis's normalisation (whole one-ring area, full edge lengths) is 2/3 of
      // the calibrated operator: its median k would be 0.667 / R.
      kappa::GeometryCache g;
      g.update(m, m.positions().data());
      const Eigen::Matrix3d w = kappa::shape_operator(m, m.positions().data(), g, 100);
      const Vec3 n = g.vertex_normal[100];
      CHECK(std::abs((w * n).norm()) < 1e-2 / radius);  // eigenvalue ~ 0 along the normal
      CHECK(w.trace() == doctest::Approx(2 / radius).epsilon(0.01));
    }
  }
  print("sphere R=2 (error / (1/R))", rows);
  // Fine sphere (s = 5): median relative error of k over all vertices below 0.15%
  // (measured 0.062% shape operator, 0.040% paraboloid); p90 below 0.3%.
  CHECK(rows[2].so.median < 1.5e-3);
  CHECK(rows[2].pb.median < 1e-3);
  CHECK(rows[2].so.p90 < 3e-3);
  CHECK(rows[2].pb.p90 < 1e-3);
  // The paraboloid converges everywhere; the shape operator's maximum (at and next to
  // the 12 valence-5 vertices) stays near 14.5% (asserted < 16%, docs/curvature.md).
  CHECK(rows[2].pb.max < 1e-3);
  CHECK(rows[2].so.max < 0.16);
  // Observed order of the median error (h halves per subdivision): about 2.
  CHECK(order(rows[1], rows[2], &ErrorStats::median, true) > 1.8);
  CHECK(order(rows[1], rows[2], &ErrorStats::median, false) > 1.8);
  CHECK(order(rows[1], rows[2], &ErrorStats::max, false) > 1.8);
}

TEST_CASE("paraboloid on the sphere with the two-ring option") {
  const Mesh m = make("sphere", {{"radius", 2.0}, {"subdivisions", 4}});
  const auto pb2 = kappa::curvature_paraboloid(m, m.positions(), 2);
  auto e = errors(m, pb2, [](const Vec3&) { return Exact{0.5, 0.5}; }, 0.5);
  if (print_tables()) std::printf("sphere s=4 two-ring paraboloid: median %.3e max %.3e\n", e.median, e.max);
  CHECK(e.invalid == 0);
  CHECK(e.median < 0.01);
  CHECK_THROWS_AS(kappa::curvature_paraboloid(m, m.positions(), 3), kappa::InputError);
}

TEST_CASE("open cylinder R = 0.5: k = 1/R and 0, directions along the circle and the axis") {
  const double radius = 0.5;
  std::vector<Row> rows;
  for (int segments : {20, 40, 80}) {
    // Ring spacing matched to the segment length (near-equilateral triangles).
    const double seg = 2 * radius * std::sin(std::numbers::pi / segments);
    const double spacing = seg * std::sqrt(3.0) / 2;
    const int rings = std::max(5, static_cast<int>(std::lround(1.0 / spacing)) + 1);
    const Mesh m = make("cylinder", {{"radius", radius},
                                     {"height", spacing * (rings - 1)},
                                     {"segments", segments},
                                     {"rings", rings}});
    const auto so = kappa::curvature_shape_operator(m, m.positions());
    const auto pb = kappa::curvature_paraboloid(m, m.positions());
    auto exact = [&](const Vec3&) { return Exact{1 / radius, 0}; };
    const double h = kappa::mean_edge_length(m, m.positions().data());  // the h of the orders
    rows.push_back({std::to_string(segments) + "x" + std::to_string(rings), m.num_vertices(), h,
                    errors(m, so, exact, 1 / radius), errors(m, pb, exact, 1 / radius)});
    int boundary = 0;
    double worst_so = 1, worst_pb = 1;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (m.is_boundary_vertex(v)) {
        ++boundary;
        CHECK_FALSE(so[v].valid);
        CHECK_FALSE(pb[v].valid);
        CHECK(std::isnan(so[v].k1));
        continue;
      }
      const Vec3 p = m.position(v);
      const Vec3 circle = Vec3(-p.y(), p.x(), 0).normalized(), axis = Vec3::UnitZ();
      for (const auto* c : {&so[v], &pb[v]}) {
        CHECK(std::abs(c->d1.norm() - 1) < 1e-12);
        CHECK(std::abs(c->d1.dot(c->d2)) < 1e-12);
      }
      worst_so = std::min({worst_so, std::abs(so[v].d1.dot(circle)), std::abs(so[v].d2.dot(axis))});
      worst_pb = std::min({worst_pb, std::abs(pb[v].d1.dot(circle)), std::abs(pb[v].d2.dot(axis))});
    }
    CHECK(boundary == 2 * segments);
    if (print_tables())
      std::printf("cylinder %d segments: min |d1.circle|,|d2.axis| shape op %.6f paraboloid %.6f\n", segments,
                  worst_so, worst_pb);
    CHECK(worst_so > 0.999);
    CHECK(worst_pb > 0.999);
  }
  print("cylinder R=0.5 (error / (1/R))", rows);
  // 80 segments: max error (relative to 1/R, over all interior vertices) measured
  // 0.039% (shape operator) and 0.15% (paraboloid); order about 2.
  CHECK(rows[2].so.max < 1e-3);
  CHECK(rows[2].pb.max < 3e-3);
  CHECK(order(rows[1], rows[2], &ErrorStats::max, true) > 1.8);
  CHECK(order(rows[1], rows[2], &ErrorStats::max, false) > 1.8);
}

TEST_CASE("saddle z = a (x^2 - y^2): k = +-2a at the origin") {
  const double a = 1;
  // Monge patch z = f(x, y) with the upward normal; our sign: k = -(normal curvature
  // towards the upward normal).
  auto exact = [&](const Vec3& p) {
    const double fx = 2 * a * p.x(), fy = -2 * a * p.y(), fxx = 2 * a, fyy = -2 * a;
    const double g = 1 + fx * fx + fy * fy;
    const double kk = fxx * fyy / (g * g);
    const double hh = -((1 + fy * fy) * fxx + (1 + fx * fx) * fyy) / (2 * std::pow(g, 1.5));
    const double d = std::sqrt(std::max(0.0, hh * hh - kk));
    return Exact{hh + d, hh - d};
  };
  std::vector<Row> rows;
  for (int n : {21, 41, 81}) {
    const Mesh m = make("saddle", {{"size", 1.0}, {"n", n}, {"a", a}});
    const auto so = kappa::curvature_shape_operator(m, m.positions());
    const auto pb = kappa::curvature_paraboloid(m, m.positions());
    const double h = kappa::mean_edge_length(m, m.positions().data());  // the h of the orders
    rows.push_back({"n=" + std::to_string(n), m.num_vertices(), h, errors(m, so, exact, 2 * a),
                    errors(m, pb, exact, 2 * a)});
    const int origin = (n / 2) * n + n / 2;
    REQUIRE(m.position(origin).norm() < 1e-12);
    if (print_tables())
      std::printf("saddle n=%d origin: shape op k1 %.6f k2 %.6f d1 (%.3f %.3f %.3f); paraboloid k1 %.6f k2 %.6f\n", n,
                  so[origin].k1, so[origin].k2, so[origin].d1.x(), so[origin].d1.y(), so[origin].d1.z(),
                  pb[origin].k1, pb[origin].k2);
    if (n == 81) {
      // Measured: shape operator +-1.99906, paraboloid +-2 to rounding (the neighbours lie
      // on the fitted quadric and the vertex normal is exact by symmetry).
      CHECK(so[origin].k1 == doctest::Approx(2 * a).epsilon(2e-3));
      CHECK(so[origin].k2 == doctest::Approx(-2 * a).epsilon(2e-3));
      CHECK(pb[origin].k1 == doctest::Approx(2 * a).epsilon(1e-9));
      CHECK(pb[origin].k2 == doctest::Approx(-2 * a).epsilon(1e-9));
      // With normals towards +z the surface bends away from the normal along y: d1 = +-y.
      CHECK(std::abs(pb[origin].d1.y()) > 0.999);
      CHECK(std::abs(so[origin].d1.y()) > 0.99);
      CHECK(std::abs(so[origin].H()) < 0.02);
    }
  }
  print("saddle z = x^2 - y^2 on [-1/2, 1/2]^2 (error / 2a)", rows);
  // n = 81, over all interior vertices: max error / 2a measured 4.7e-4 (shape operator)
  // and 9.0e-5 (paraboloid); order about 2.
  CHECK(rows[2].so.max < 1e-3);
  CHECK(rows[2].pb.max < 2e-4);
  CHECK(order(rows[1], rows[2], &ErrorStats::median, true) > 1.8);
  CHECK(order(rows[1], rows[2], &ErrorStats::median, false) > 1.8);
}

TEST_CASE("torus R = 1, r = 0.4") {
  const double big = 1, small = 0.4;
  auto exact = [&](const Vec3& p) {
    const double cv = std::clamp((std::hypot(p.x(), p.y()) - big) / small, -1.0, 1.0);
    const double k_parallel = cv / (big + small * cv);
    return Exact{1 / small, k_parallel};
  };
  std::vector<Row> rows;
  for (int rings : {20, 40, 80}) {
    const int segments = static_cast<int>(std::lround(rings * big / small));
    const Mesh m = make("torus", {{"R", big}, {"r", small}, {"segments", segments}, {"rings", rings}});
    const auto so = kappa::curvature_shape_operator(m, m.positions());
    const auto pb = kappa::curvature_paraboloid(m, m.positions());
    const double h = kappa::mean_edge_length(m, m.positions().data());  // the h of the orders
    rows.push_back({std::to_string(segments) + "x" + std::to_string(rings), m.num_vertices(), h,
                    errors(m, so, exact, 1 / small), errors(m, pb, exact, 1 / small)});
    // Gaussian curvature sign: K > 0 outside (cos v > 0.2), K < 0 inside (cos v < -0.2).
    for (int v = 0; v < m.num_vertices(); ++v) {
      const Exact x = exact(m.position(v));
      if (std::abs(x.k2) < 0.3) continue;
      CHECK((so[v].K() > 0) == (x.k2 > 0));
      CHECK((pb[v].K() > 0) == (x.k2 > 0));
    }
  }
  print("torus R=1 r=0.4 (error / (1/r))", rows);
  // 200 x 80: max error / (1/r) measured 2.1e-3 (shape operator), 1.5e-3 (paraboloid).
  CHECK(rows[2].so.max < 4e-3);
  CHECK(rows[2].pb.max < 4e-3);
  CHECK(order(rows[1], rows[2], &ErrorStats::max, true) > 1.8);
  CHECK(order(rows[1], rows[2], &ErrorStats::max, false) > 1.8);
}

TEST_CASE("summarize and paraboloid_target_estimate") {
  const Mesh m = make("sphere", {{"radius", 2.0}, {"subdivisions", 3}});
  const auto pb = kappa::curvature_paraboloid(m, m.positions());
  std::vector<double> h(m.num_vertices());
  for (int v = 0; v < m.num_vertices(); ++v) h[v] = pb[v].H();
  const auto s = kappa::summarize(h, pb);
  CHECK(s.count == m.num_vertices());
  CHECK(s.min <= s.median);
  CHECK(s.median <= s.max);
  CHECK(s.median == doctest::Approx(0.5).epsilon(0.01));
  CHECK(s.mean_abs == doctest::Approx(0.5).epsilon(0.01));
  // Only valid vertices count; none valid gives NaN.
  std::vector<VertexCurvature> none(m.num_vertices());
  CHECK(kappa::summarize(h, none).count == 0);
  CHECK(std::isnan(kappa::summarize(h, none).median));
  // Exact small cases: median of an even count is the mean of the middle two.
  std::vector<VertexCurvature> four(4);
  for (auto& c : four) c.valid = true;
  const auto s4 = kappa::summarize({3, -1, 2, 10}, four);
  CHECK(s4.median == doctest::Approx(2.5));
  CHECK(s4.min == -1);
  CHECK(s4.max == 10);
  CHECK(s4.mean_abs == doctest::Approx(4));

  const auto& P = m.positions();
  CHECK(kappa::paraboloid_target_estimate(m, P, "H", 0) == doctest::Approx(0.5).epsilon(0.01));
  CHECK(kappa::paraboloid_target_estimate(m, P, "H-c", 0.5) < 0.01);
  CHECK(kappa::paraboloid_target_estimate(m, P, "K", 0) == doctest::Approx(0.25).epsilon(0.02));
  CHECK(kappa::paraboloid_target_estimate(m, P, "K-c", 0.25) < 0.01);
  CHECK(kappa::paraboloid_target_estimate(m, P, "willmore", 0) < 1e-3);
  CHECK(kappa::paraboloid_target_estimate(m, P, "abs", 0) == doctest::Approx(1.0).epsilon(0.01));
  CHECK_THROWS_AS(kappa::paraboloid_target_estimate(m, P, "bogus", 0), kappa::InputError);
  // A cylinder: |H| = 1/(2R), K = 0, Willmore integrand (1/R)^2 / 4.
  const Mesh cyl = make("cylinder", {{"radius", 1.0}, {"height", 1.0}, {"segments", 60}, {"rings", 19}});
  CHECK(kappa::paraboloid_target_estimate(cyl, cyl.positions(), "H", 0) == doctest::Approx(0.5).epsilon(0.01));
  CHECK(kappa::paraboloid_target_estimate(cyl, cyl.positions(), "K", 0) < 0.01);
  CHECK(kappa::paraboloid_target_estimate(cyl, cyl.positions(), "willmore", 0) ==
        doctest::Approx(0.25).epsilon(0.02));
}
