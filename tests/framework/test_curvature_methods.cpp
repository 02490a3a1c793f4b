// Tests of the curvature estimators added for issue 17 (kappa/curvature.h: jet fitting,
// the cotangent mean curvature, the quadratic calibration of the shape operator, the run's
// target estimate) and of the meshes with exact curvature they are measured on
// (kappa/analytic_surfaces.h). The bounds are the measured values of docs/curvature.md
// with a margin; the benchmark there (`kappa bench curvature`) has the full tables.
#include <kappa/analytic_surfaces.h>
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/geometry.h>
#include <kappa/mesh_io.h>

#include <doctest/doctest.h>

#include <kappa/testing/meshes.h>
#include <kappa/testing/plugins.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

using kappa::AnalyticMesh;
using kappa::Mesh;
using kappa::Vec3;
using kappa::VertexCurvature;

namespace {

AnalyticMesh analytic(const std::string& surface, const std::string& sampling, int vertices, double noise = 0) {
  kappa::AnalyticMeshSpec spec;
  spec.surface = surface;
  spec.sampling = sampling;
  spec.vertices = vertices;
  spec.noise = noise;
  return kappa::analytic_mesh(spec);
}

// e_k = max(|k1 - k1*|, |k2 - k2*|) / max(|k1*|, |k2*|) over the vertices at least 4 rings
// from the boundary (all of a closed mesh); invalid estimates count as infinite.
struct Errors {
  double median = NAN, max = NAN, max_valence5 = 0;
  int invalid = 0;
};

std::vector<int> measured(const Mesh& m) {
  std::vector<char> skip(m.num_vertices(), 0);
  for (int v = 0; v < m.num_vertices(); ++v) skip[v] = m.is_boundary_vertex(v);
  for (int r = 0; r < 3; ++r) {
    auto s = skip;
    for (int v = 0; v < m.num_vertices(); ++v)
      if (skip[v])
        for (int j : m.vertex_neighbors(v)) s[j] = 1;
    skip = s;
  }
  std::vector<int> out;
  for (int v = 0; v < m.num_vertices(); ++v)
    if (!skip[v]) out.push_back(v);
  return out;
}

Errors errors(const AnalyticMesh& am, const Mesh& m, const std::vector<VertexCurvature>& c) {
  std::vector<double> e;
  Errors out;
  for (int v : measured(m)) {
    if (!c[v].valid) {
      ++out.invalid;
      e.push_back(INFINITY);
      continue;
    }
    const double scale = std::max(std::abs(am.k1[v]), std::abs(am.k2[v]));
    e.push_back(std::max(std::abs(c[v].k1 - am.k1[v]), std::abs(c[v].k2 - am.k2[v])) / scale);
    if (m.valence(v) >= 5) out.max_valence5 = std::max(out.max_valence5, e.back());
  }
  REQUIRE(!e.empty());
  std::sort(e.begin(), e.end());
  out.median = e[e.size() / 2];
  out.max = e.back();
  return out;
}

double order(double e_coarse, double e_fine, double h_coarse, double h_fine) {
  return std::log(e_coarse / e_fine) / std::log(h_coarse / h_fine);
}

Mesh generated(const std::string& shape, std::map<std::string, double> params) {
  kappa::ShapeSpec spec;
  spec.shape = shape;
  spec.params = std::move(params);
  return Mesh::build(kappa::generate(spec).soup, shape);
}

}  // namespace

TEST_CASE("analytic surfaces: exact curvatures, counts and closedness") {
  // Torus: k1 = 1/r, k2 = cos v / (R + r cos v), V - E + F = 0.
  const AnalyticMesh t = analytic("torus", "cvt", 2000);
  const Mesh tm = Mesh::build(t.soup, "torus");
  CHECK(tm.num_vertices() == 2000);
  CHECK(tm.num_interior_vertices() == 2000);
  CHECK(tm.num_vertices() - tm.num_edges() + tm.num_faces() == 0);
  for (int v = 0; v < tm.num_vertices(); v += 37) {
    const Vec3 p = tm.position(v);
    const double cv = (std::hypot(p.x(), p.y()) - 1.0) / 0.4;
    CHECK(t.k1[v] == doctest::Approx(1 / 0.4).epsilon(1e-9));
    CHECK(t.k2[v] == doctest::Approx(cv / (1 + 0.4 * cv)).epsilon(1e-9));
    CHECK(t.normal[v].dot(p - Vec3(p.x(), p.y(), 0).normalized()) > 0);  // outward
  }
  // Ellipsoid (1, 0.75, 0.5): K = 1 / (a^2 b^2 c^2 (x^2/a^4 + y^2/b^4 + z^2/c^4)^2), closed.
  const AnalyticMesh e = analytic("ellipsoid", "random", 1000);
  const Mesh em = Mesh::build(e.soup, "ellipsoid");
  CHECK(em.num_vertices() - em.num_edges() + em.num_faces() == 2);
  for (int v = 0; v < em.num_vertices(); v += 23) {
    const Vec3 p = em.position(v);
    const double a = 1, b = 0.75, c = 0.5;
    const double s = p.x() * p.x() / std::pow(a, 4) + p.y() * p.y() / std::pow(b, 4) + p.z() * p.z() / std::pow(c, 4);
    CHECK(e.k1[v] * e.k2[v] == doctest::Approx(1 / (a * a * b * b * c * c * s * s)).epsilon(1e-9));
    CHECK(e.k2[v] > 0);
  }
  // Saddle: the generator's boundary is the square's border; the origin's curvatures are +-2a.
  const AnalyticMesh s = analytic("saddle", "regular", 441);
  const Mesh sm = Mesh::build(s.soup, "saddle");
  for (int v = 0; v < sm.num_vertices(); ++v) CHECK(static_cast<bool>(s.boundary[v]) == sm.is_boundary_vertex(v));
  CHECK(s.k1[220] == doctest::Approx(2.0));
  CHECK(s.k2[220] == doctest::Approx(-2.0));
  // Noise moves the vertices off the surface but keeps the exact curvatures of the clean point.
  const AnalyticMesh clean = analytic("sphere", "random", 500), noisy = analytic("sphere", "random", 500, 0.01);
  double moved = 0;
  for (size_t v = 0; v < clean.soup.points.size(); ++v) {
    moved = std::max(moved, std::abs(noisy.soup.points[v].norm() - 1));
    CHECK(noisy.k1[v] == clean.k1[v]);
  }
  CHECK(moved > 0);
  CHECK(moved < 0.01);  // 0.01 h, h ~ 0.16: a few standard deviations of 1.6e-3
  CHECK_THROWS_AS(analytic("cube", "random", 500), kappa::InputError);
  CHECK_THROWS_AS(analytic("sphere", "grid", 500), kappa::InputError);
  CHECK_THROWS_AS(analytic("sphere", "random", 10), kappa::InputError);
}

TEST_CASE("jet fitting of degree 4: spheres and a saddle within tight bounds") {
  // Icosphere, 2562 vertices: measured median 4.9e-5, max 1.7e-4 (2-ring, the default).
  const Mesh ico = generated("sphere", {{"radius", 2.0}, {"subdivisions", 4}});
  const auto jet = kappa::curvature_jet(ico, ico.positions());
  double median_ico = 0, max_ico = 0;
  {
    std::vector<double> e;
    for (int v = 0; v < ico.num_vertices(); ++v) {
      REQUIRE(jet[v].valid);
      CHECK(jet[v].H() > 0);  // outward normals: H = +1/R
      CHECK(jet[v].normal.dot(ico.position(v).normalized()) > 0.999);
      e.push_back(std::max(std::abs(jet[v].k1 - 0.5), std::abs(jet[v].k2 - 0.5)) / 0.5);
    }
    std::sort(e.begin(), e.end());
    median_ico = e[e.size() / 2];
    max_ico = e.back();
  }
  MESSAGE("jet 4 icosphere 2562: median " << median_ico << ", max " << max_ico);
  CHECK(median_ico < 1e-4);
  CHECK(max_ico < 3e-4);
  // An irregular (random-relaxed) sphere, 8000 vertices: measured median 6.2e-6, max 6.3e-5.
  const AnalyticMesh s = analytic("sphere", "random", 8000);
  const Mesh sm = Mesh::build(s.soup, "sphere");
  const Errors es = errors(s, sm, kappa::curvature_jet(sm, sm.positions()));
  MESSAGE("jet 4 random sphere 8000: median " << es.median << ", max " << es.max);
  CHECK(es.invalid == 0);
  CHECK(es.median < 2e-5);
  CHECK(es.max < 2e-4);
  // The saddle z = x^2 - y^2 on its regular grid, 2025 vertices: measured median 5.5e-6,
  // max 1.9e-5 at least 4 rings from the boundary; at the origin +-2 to 1e-6.
  const AnalyticMesh sad = analytic("saddle", "regular", 2000);
  const Mesh sadm = Mesh::build(sad.soup, "saddle");
  const auto c = kappa::curvature_jet(sadm, sadm.positions());
  const Errors ed = errors(sad, sadm, c);
  MESSAGE("jet 4 saddle 2025: median " << ed.median << ", max " << ed.max);
  CHECK(ed.median < 2e-5);
  CHECK(ed.max < 6e-5);
  const int origin = (45 / 2) * 45 + 45 / 2;
  REQUIRE(sadm.position(origin).norm() < 1e-12);
  CHECK(c[origin].k1 == doctest::Approx(2.0).epsilon(1e-5));
  CHECK(c[origin].k2 == doctest::Approx(-2.0).epsilon(1e-5));
  CHECK(std::abs(c[origin].d1.y()) > 0.999);  // bends away from +z along y
  // Degree 2 is an order-2 method: on the same icosphere at least 10x worse than degree 4.
  kappa::JetOptions two;
  two.degree = 2;
  const auto jet2 = kappa::curvature_jet(ico, ico.positions(), two);
  CHECK(std::abs(jet2[100].k1 - 0.5) / 0.5 > 10 * median_ico);
  // A radius neighbourhood; invalid options.
  kappa::JetOptions radius;
  radius.radius = 3 * kappa::mean_edge_length(ico, ico.positions().data());
  const auto jr = kappa::curvature_jet(ico, ico.positions(), radius);
  CHECK(jr[7].valid);
  CHECK(jr[7].k1 == doctest::Approx(0.5).epsilon(1e-3));
  kappa::JetOptions bad;
  bad.degree = 5;
  CHECK_THROWS_AS(kappa::curvature_jet(ico, ico.positions(), bad), kappa::InputError);
  bad.degree = 4;
  bad.radius = -1;
  CHECK_THROWS_AS(kappa::curvature_jet(ico, ico.positions(), bad), kappa::InputError);
  // Boundary vertices are not estimated.
  for (int v = 0; v < sadm.num_vertices(); ++v)
    if (sadm.is_boundary_vertex(v)) CHECK_FALSE(c[v].valid);
}

TEST_CASE("the classes' operators converge at order >= 1 on an irregular sphere") {
  // Random-relaxed spheres of 2000 and 8000 vertices. The one-ring paraboloid (the default
  // classes' operator): measured median order 2.00, maximum order 2.03. The shape
  // operator W with the quadratic calibration (the thesis-route classes): median order
  // 2.02, maximum 7.5e-3 -> 2.0e-3 (order 1.9). With the area value as the weak stars'
  // blend target (the rule before) the maximum stayed at 0.59 -> 1.05 at the valence-3
  // and -4 vertices, whose stars cannot see one or two quadratics (docs/curvature.md).
  const AnalyticMesh coarse = analytic("sphere", "random", 2000), fine = analytic("sphere", "random", 8000);
  const Mesh mc = Mesh::build(coarse.soup, "coarse"), mf = Mesh::build(fine.soup, "fine");
  const double hc = kappa::mean_edge_length(mc, mc.positions().data());
  const double hf = kappa::mean_edge_length(mf, mf.positions().data());
  const Errors pc = errors(coarse, mc, kappa::curvature_paraboloid(mc, mc.positions()));
  const Errors pf = errors(fine, mf, kappa::curvature_paraboloid(mf, mf.positions()));
  const Errors wc = errors(coarse, mc, kappa::curvature_shape_operator(mc, mc.positions()));
  const Errors wf = errors(fine, mf, kappa::curvature_shape_operator(mf, mf.positions()));
  const double op = order(pc.median, pf.median, hc, hf), opx = order(pc.max, pf.max, hc, hf);
  const double ow = order(wc.median, wf.median, hc, hf), owx = order(wc.max, wf.max, hc, hf);
  MESSAGE("paraboloid: median " << pc.median << " -> " << pf.median << " (order " << op << "), max " << pc.max
                                << " -> " << pf.max << " (order " << opx << ")");
  MESSAGE("shape operator: median " << wc.median << " -> " << wf.median << " (order " << ow << "), max "
                                    << wc.max << " -> " << wf.max << " (order " << owx << ")");
  CHECK(op >= 1.5);
  CHECK(opx >= 1.5);
  CHECK(ow >= 1.5);
  CHECK(owx >= 1.0);
  CHECK(wf.median < 1e-3);
  CHECK(wf.max < 0.01);
  // The area calibration does not converge on these stars (median about 17%).
  const Errors af = errors(fine, mf, kappa::curvature_shape_operator(mf, mf.positions(),
                                                                     kappa::ShapeOperatorCalibration::area));
  CHECK(af.median > 0.1);
}

TEST_CASE("cubic correction: the classes' operator is second order on an irregular saddle and ellipsoid") {
  // Random-relaxed saddle and ellipsoid, 2000 and 8000 vertices (docs/curvature.md, "The
  // cubic correction"). Measured (2026-12-25) median e_k and order: saddle cubic 6.1e-4 ->
  // 1.3e-4 (2.22), quadratic 5.5e-3 -> 2.7e-3 (0.98); ellipsoid cubic 1.7e-3 -> 4.2e-4
  // (1.98), quadratic 5.6e-3 -> 2.6e-3 (1.12). A cubic term of the surface adds O(h) to the
  // quadratic calibration at stars that are not point-symmetric; the correction removes it.
  for (const std::string surface : {"saddle", "ellipsoid"}) {
    CAPTURE(surface);
    const AnalyticMesh coarse = analytic(surface, "random", 2000), fine = analytic(surface, "random", 8000);
    const Mesh mc = Mesh::build(coarse.soup, "coarse"), mf = Mesh::build(fine.soup, "fine");
    const double hc = kappa::mean_edge_length(mc, mc.positions().data());
    const double hf = kappa::mean_edge_length(mf, mf.positions().data());
    kappa::ShapeOperatorCalibrationStats stats;
    const Errors cc = errors(coarse, mc, kappa::curvature_shape_operator(mc, mc.positions()));
    const Errors cf = errors(fine, mf, kappa::curvature_shape_operator(mf, mf.positions(),
                                                                       kappa::ShapeOperatorCalibration::cubic, &stats));
    const auto quadratic = kappa::ShapeOperatorCalibration::quadratic;
    const Errors qc = errors(coarse, mc, kappa::curvature_shape_operator(mc, mc.positions(), quadratic));
    const Errors qf = errors(fine, mf, kappa::curvature_shape_operator(mf, mf.positions(), quadratic));
    const double oc = order(cc.median, cf.median, hc, hf), oq = order(qc.median, qf.median, hc, hf);
    MESSAGE(surface << " cubic: median " << cc.median << " -> " << cf.median << " (order " << oc << "), max "
                    << cf.max << "; quadratic: " << qc.median << " -> " << qf.median << " (order " << oq << ")");
    CHECK(oc >= 1.8);
    CHECK(oq < 1.4);
    CHECK(cf.median < 0.25 * qf.median);
    // The weak stars take the fit's operator as their blend target: measured max at 8k
    // 1.1e-3 (saddle), 6.5e-3 (ellipsoid) against 2.1e-2 and 2.6e-2 with the quadratic
    // calibration (6.6e-3 and 1.9e-2 with the cubic correction and the neighbours' target).
    CHECK(cf.max < 0.4 * qf.max);
    CHECK(stats.no_cubic <= stats.interior / 100);
  }
}

TEST_CASE("quadratic calibration: weak stars take their neighbours' operator where they see nothing") {
  // Random ellipsoid (semi-axes of analytic_surfaces.h), 8000 vertices: 249 stars of
  // valence <= 4, 255 weak stars. Measured: max e_k 2.6e-2 over all vertices, 1.7e-2 at
  // valence <= 4; with the area value as the target (the rule before) the max was 2.2.
  const AnalyticMesh am = analytic("ellipsoid", "random", 8000);
  const Mesh m = Mesh::build(am.soup, "ellipsoid");
  kappa::ShapeOperatorCalibrationStats stats;
  const auto c = kappa::curvature_shape_operator(m, m.positions(), kappa::ShapeOperatorCalibration::quadratic, &stats);
  const Errors e = errors(am, m, c);
  double low_valence = 0;
  int count = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (m.valence(v) > 4) continue;
    REQUIRE(c[v].valid);
    const double scale = std::max(std::abs(am.k1[v]), std::abs(am.k2[v]));
    low_valence = std::max(low_valence, std::max(std::abs(c[v].k1 - am.k1[v]), std::abs(c[v].k2 - am.k2[v])) / scale);
    ++count;
  }
  MESSAGE("random ellipsoid 8000: weak stars " << stats.weak << ", valence <= 4: " << count << ", max e_k there "
                                                << low_valence << ", max " << e.max << ", median " << e.median);
  CHECK(count > 100);
  CHECK(stats.weak >= count);
  CHECK(low_valence < 0.05);
  CHECK(e.max < 0.05);
  CHECK(e.median < 5e-3);
  // The target itself: the mean of the interior neighbours' entries.
  std::vector<double> w(6 * static_cast<size_t>(m.num_vertices()));
  for (size_t i = 0; i < w.size(); ++i) w[i] = static_cast<double>(i % 6 + 1);
  Eigen::Matrix3d target;
  REQUIRE(kappa::shape_operator_blend_target(m, w.data(), 0, target));
  CHECK(target(0, 0) == 1.0);
  CHECK(target(1, 1) == 2.0);
  CHECK(target(2, 2) == 3.0);
  CHECK(target(0, 1) == 4.0);
  CHECK(target(2, 0) == 5.0);
  CHECK(target(1, 2) == 6.0);
}

TEST_CASE("cotan mean curvature on the icosphere") {
  // R = 2, 10242 vertices: measured median |H - 1/2| / (1/2) 6.6e-9, max 1.8e-6.
  const Mesh m = generated("sphere", {{"radius", 2.0}, {"subdivisions", 5}});
  const auto h = kappa::mean_curvature_cotan(m, m.positions());
  std::vector<double> e;
  for (int v = 0; v < m.num_vertices(); ++v) {
    REQUIRE(std::isfinite(h[v]));
    CHECK(h[v] > 0);  // outward normals
    e.push_back(std::abs(h[v] - 0.5) / 0.5);
  }
  std::sort(e.begin(), e.end());
  MESSAGE("cotan H, icosphere 10242: median " << e[e.size() / 2] << ", max " << e.back());
  CHECK(e[e.size() / 2] < 1e-7);
  CHECK(e.back() < 1e-5);
  // A cylinder of radius 1/2: H = 1 inside, NaN on the boundary.
  const Mesh cyl = generated("cylinder", {{"radius", 0.5}, {"segments", 40}, {"rings", 11}});
  const auto hc = kappa::mean_curvature_cotan(cyl, cyl.positions());
  for (int v = 0; v < cyl.num_vertices(); ++v) {
    if (cyl.is_boundary_vertex(v))
      CHECK(std::isnan(hc[v]));
    else
      CHECK(hc[v] == doctest::Approx(1.0).epsilon(0.02));
  }
  // Quads: not a triangle mesh, no estimate.
  const Mesh quads = Mesh::build(kappa::test::bump_quads(), "quads");
  const auto hq = kappa::mean_curvature_cotan(quads, quads.positions());
  CHECK(std::none_of(hq.begin(), hq.end(), [](double x) { return std::isfinite(x); }));
}

TEST_CASE("quadratic calibration: no fallback on a regular grid sheet with a crease") {
  // A (2n+1)^2 grid on [-1, 1]^2 with alternating diagonals (half the interior vertices
  // have valence 4) folded along x = 0: z = 0.3 |x| + 0.1 exp(-4 r^2). The rule before
  // (fallback where the map has a singular value outside [A/4, 4A]) used the area rows at
  // every valence-4 star; the blend does not fall back there.
  const Mesh m = Mesh::build(
      kappa::test::grid(24, false, [](double x, double y) { return 0.3 * std::abs(x) + 0.1 * std::exp(-4 * (x * x + y * y)); }),
      "crease");
  kappa::ShapeOperatorCalibrationStats stats;
  const auto c = kappa::curvature_shape_operator(m, m.positions(), kappa::ShapeOperatorCalibration::quadratic, &stats);
  kappa::GeometryCache g;
  g.update(m, m.positions().data());
  int before = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    if (!kappa::is_interior_vertex(m, v)) continue;
    Vec3 t1, t2;
    kappa::tangent_basis(g.vertex_normal[v], t1, t2);
    Eigen::Matrix3d map;
    if (!kappa::shape_operator_quadratic_map(m, m.positions().data(), v, t1, t2, g.vertex_normal[v], map)) {
      ++before;
      continue;
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(map.transpose() * map, Eigen::EigenvaluesOnly);
    const double lo = std::sqrt(std::max(es.eigenvalues()(0), 0.0)), hi = std::sqrt(es.eigenvalues()(2));
    if (!(lo > 0.25 * g.vertex_area[v] && hi < 4.0 * g.vertex_area[v])) ++before;
  }
  MESSAGE("crease grid: " << stats.interior << " interior vertices, fallback before " << before << ", now "
                          << stats.area_fallback << ", weak stars " << stats.weak);
  CHECK(before > 0.4 * stats.interior);  // the hard case: measured 50%
  CHECK(stats.area_fallback <= 0.01 * stats.interior);
  for (int v = 0; v < m.num_vertices(); ++v)
    if (kappa::is_interior_vertex(m, v)) CHECK(c[v].valid);
  // The generator's crease sheet (one diagonal per cell): no fallback either.
  const Mesh kb = generated("kink_buckle", {});
  kappa::curvature_shape_operator(kb, kb.positions(), kappa::ShapeOperatorCalibration::quadratic, &stats);
  CHECK(stats.area_fallback == 0);
}

TEST_CASE("shared data: the quadratic calibration falls back at <= 1% of the interior vertices of every mesh" *
          kappa::test::needs_shared("open")) {
  int read = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(kappa::test::shared_data(""))) {
    const std::string ext = entry.path().extension().string();
    if (ext != ".obj" && ext != ".off" && ext != ".ply") continue;
    kappa::LoadedMesh in;
    try {
      in = kappa::read_mesh(entry.path().string());
    } catch (const kappa::InputError&) {
      continue;  // the defective files of SOURCES.md (non-manifold, 1-based, ...)
    }
    ++read;
    kappa::ShapeOperatorCalibrationStats stats;
    kappa::curvature_shape_operator(in.mesh, in.mesh.positions(), kappa::ShapeOperatorCalibration::quadratic, &stats);
    CAPTURE(entry.path().string());
    CAPTURE(stats.area_fallback);
    CAPTURE(stats.interior);
    CHECK(stats.area_fallback <= 0.01 * stats.interior);  // measured at most 0.43% (mannequin-devil)
  }
  CHECK(read >= 40);  // 46 of the files are readable
}

TEST_CASE("the run's target estimate: jet fitting between the size limits, else the shape operator or the paraboloid") {
  const Mesh m = generated("sphere", {{"radius", 2.0}, {"subdivisions", 4}});  // 2562 vertices
  const auto e = kappa::curvature_target_estimate(m, m.positions(), "H");
  CHECK(e.method == "jet fitting (degree 4, 2-ring)");
  CHECK(e.value == doctest::Approx(0.5).epsilon(1e-4));
  CHECK(kappa::curvature_target_estimate(m, m.positions(), "K-c", 0.25).value < 1e-4);
  const Mesh coarse = generated("sphere", {{"radius", 2.0}, {"subdivisions", 2}});  // 162 vertices
  const auto c = kappa::curvature_target_estimate(coarse, coarse.positions(), "H");
  CHECK(c.method == "the shape operator (cubic calibration)");
  const double para = kappa::paraboloid_target_estimate(coarse, coarse.positions(), "H");
  MESSAGE("162-vertex icosphere, H = 0.5: shape operator " << c.value << ", paraboloid " << para);
  CHECK(c.value == doctest::Approx(0.5).epsilon(0.01));
  CHECK(std::abs(c.value - 0.5) < std::abs(para - 0.5));  // measured 0.0039 against 0.0114
  CHECK(kappa::target_estimate_method(kappa::kTargetEstimateJetMaxVertices + 1) ==
        "the shape operator (cubic calibration)");
  // Runs that optimise the shape operator (TargetEstimateOptions::shape_operator false) and,
  // outside the jet's range, meshes with other faces than triangles keep the paraboloid.
  kappa::TargetEstimateOptions own;
  own.shape_operator = false;
  CHECK(kappa::target_estimate_method(100, true, own) == "the osculating paraboloid (one-ring)");
  CHECK(kappa::curvature_target_estimate(coarse, coarse.positions(), kappa::target_quantity("H"), own).value ==
        kappa::paraboloid_target_estimate(coarse, coarse.positions(), "H"));
  CHECK(kappa::target_estimate_method(kappa::kTargetEstimateJetMaxVertices + 1, false) ==
        "the osculating paraboloid (one-ring)");
  const Mesh quads = Mesh::build(kappa::test::bump_quads(), "quads");
  REQUIRE(quads.num_vertices() < kappa::kTargetEstimateJetMinVertices);
  const auto q = kappa::curvature_target_estimate(quads, quads.positions(), "H");
  CHECK(q.method == "the osculating paraboloid (one-ring)");
  CHECK(q.value == kappa::paraboloid_target_estimate(quads, quads.positions(), "H"));
  CHECK(kappa::target_estimate_method(kappa::kTargetEstimateJetMinVertices) == "jet fitting (degree 4, 2-ring)");
  CHECK_THROWS_AS(kappa::curvature_target_estimate(m, m.positions(), "bogus"), kappa::InputError);
}
