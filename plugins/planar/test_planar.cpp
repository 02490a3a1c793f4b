// Class planar: the planarity measure, planarisation of the shared quad meshes, the
// boundary modes, closeness to the input, mixed degrees and bad input (issue 5).
#include <doctest/doctest.h>

#include <kappa/closest_point.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>

#include "planarity.h"
#include <kappa/testing/plugins.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

using namespace kappa;

namespace {

double metric(const std::vector<Metric>& ms, const std::string& name) {
  for (const auto& m : ms)
    if (m.name == name) return m.value;
  FAIL("no metric " << name);
  return NAN;
}

struct PlanarRun {
  RunReport report;
  std::vector<Vec3> input, result;
  double diagonal = 0, max_surface_distance = 0, max_displacement = 0;
  double max_polyline_distance = 0;  // of boundary vertices, to the input's boundary polylines
  int first_below_1e4 = -1;  // first iteration with planarity_max <= 1e-4
};

// Runs class planar; distances are measured against the input surface in model units.
PlanarRun run_planar(const std::string& file, const nlohmann::json& extra = {}) {
  nlohmann::json r = {{"mesh", {{"file", file}}}, {"class", "planar"}};
  if (extra.is_object()) r.update(extra);
  Job job = test::job(r);
  PlanarRun out;
  out.input = job.problem->mesh().positions();
  out.report = optimize(*job.problem, job.options);
  out.result = job.problem->model_positions();
  const Mesh& mesh = job.problem->mesh();
  ClosestPointTree tree(mesh, out.input);
  out.diagonal = tree.bbox_diagonal();
  for (size_t v = 0; v < out.result.size(); ++v) {
    out.max_surface_distance = std::max(out.max_surface_distance, tree.closest(out.result[v]).distance);
    out.max_displacement = std::max(out.max_displacement, (out.result[v] - out.input[v]).norm());
  }
  for (const auto& loop : mesh.boundary_loops())
    for (int v : loop) {
      double best = INFINITY;
      for (size_t i = 0; i < loop.size(); ++i) {
        const Vec3 a = out.input[loop[i]], e = out.input[loop[(i + 1) % loop.size()]] - a;
        const double t = std::clamp((out.result[v] - a).dot(e) / e.squaredNorm(), 0.0, 1.0);
        best = std::min(best, (out.result[v] - (a + t * e)).norm());
      }
      out.max_polyline_distance = std::max(out.max_polyline_distance, best);
    }
  for (const auto& it : out.report.iterations)
    if (out.first_below_1e4 < 0 && metric(it.metrics, "planarity_max") <= 1e-4) out.first_below_1e4 = it.iteration;
  return out;
}

const char* kTutorial = "quad/inspired_mesh_quads_Conjugate.off";

}  // namespace

TEST_CASE("planarity of hand-made quads and polygons") {
  using planar::quad_planarity;
  const Vec3 a(0, 0, 0), b(1, 0, 0), c(1, 1, 0), d(0, 1, 0);
  CHECK(quad_planarity(a, b, c, d) == 0.0);
  // Lifting v1 and v3 by h puts the diagonals in the planes z = 0 and z = h: distance h,
  // both of length sqrt(2) in plan; the lifted one has length sqrt(2) too.
  for (double h : {1e-4, 1e-2, 0.3}) {
    const double expected = h / std::sqrt(2.0);
    CHECK(quad_planarity(a, Vec3(1, 0, h), c, Vec3(0, 1, h)) == doctest::Approx(expected).epsilon(1e-12));
    // Scale and translation invariant.
    const Vec3 t(3, -2, 7);
    CHECK(quad_planarity(5 * a + t, 5 * Vec3(1, 0, h) + t, 5 * c + t, 5 * Vec3(0, 1, h) + t) ==
          doctest::Approx(expected).epsilon(1e-12));
  }
  // A trapezoid and a planar quad in a tilted plane are planar.
  CHECK(quad_planarity(Vec3(0, 0, 0), Vec3(4, 0, 0), Vec3(3, 1, 0), Vec3(1, 1, 0)) == doctest::Approx(0.0));
  const Vec3 u = Vec3(1, 2, 3).normalized(), w = u.cross(Vec3(0, 0, 1)).normalized();
  CHECK(quad_planarity(0 * u, u, u + w, w) < 1e-15);
  // Triangles are planar; a regular hexagon with alternating heights +-h: the best plane
  // is z = 0, the short diagonals have length sqrt(3) R.
  const std::vector<Vec3> tri = {a, b, Vec3(0, 1, 5)};
  CHECK(planar::polygon_planarity(tri) == 0.0);
  std::vector<Vec3> hex, flat;
  const double R = 2.0, h = 0.05;
  for (int i = 0; i < 6; ++i) {
    const double t = M_PI / 3 * i;
    hex.emplace_back(R * std::cos(t), R * std::sin(t), i % 2 ? h : -h);
    flat.emplace_back(R * std::cos(t), R * std::sin(t), 0.0);
  }
  CHECK(planar::polygon_planarity(hex) == doctest::Approx(h / (std::sqrt(3.0) * R)).epsilon(1e-9));
  CHECK(planar::polygon_planarity(flat) < 1e-15);
}

// Issue 5's target: max planarity <= 1e-4 within 30 iterations, every vertex within 1% of
// the diagonal of the input surface. The class reaches it in 12 iterations (measured
// 3.8e-5). Gliding vertices may leave their polyline a little: the gliding rows fade to a
// tenth, so the staircase teeth (two fixed corners, two gliders at polyline corners) can
// become planar; measured 2.4e-4 of the diagonal, reported as boundary_distance_max.
TEST_CASE("planar: the tutorial mesh gets more planar and stays on the input surface" *
          test::needs_shared(kTutorial)) {
  const PlanarRun r = run_planar(test::shared_data(kTutorial));
  const double initial = metric(r.report.initial_metrics, "planarity_max");
  const double final_max = metric(r.report.best_metrics, "planarity_max");
  MESSAGE("planarity_max " << initial << " -> " << final_max << ", mean "
                           << metric(r.report.best_metrics, "planarity_mean") << "; 1e-4 first at iteration "
                           << r.first_below_1e4 << " of " << r.report.iterations.size() << "; "
                           << r.report.seconds << " s; max distance to the input surface "
                           << r.max_surface_distance / r.diagonal << " of the diagonal (vertex displacement "
                           << r.max_displacement / r.diagonal << "); reference_distance_max "
                           << metric(r.report.best_metrics, "reference_distance_max")
                           << "; boundary vertices within " << r.max_polyline_distance / r.diagonal
                           << " of the diagonal from the input's boundary polyline");
  CHECK(initial == doctest::Approx(1.37e-2).epsilon(0.01));
  CHECK(final_max <= 1e-4);
  CHECK(r.report.converged);
  CHECK(r.first_below_1e4 > 0);
  CHECK(r.first_below_1e4 <= 30);
  CHECK(metric(r.report.best_metrics, "planarity_mean") <= 5e-6);
  CHECK(r.max_polyline_distance <= 5e-4 * r.diagonal);  // gliding rows are soft and fade
  CHECK(metric(r.report.best_metrics, "boundary_distance_max") == doctest::Approx(r.max_polyline_distance / r.diagonal).epsilon(1e-6));
  CHECK(r.max_surface_distance <= 0.01 * r.diagonal);
  CHECK(metric(r.report.best_metrics, "reference_distance_max") <= 0.01);
}

// The iterative solver with line relaxation on the same mesh: the quad net's polylines
// are found (cut at its irregular vertices), and the run meets the same targets on the
// direct solver's path (measured: 12 iterations, 3.8e-5, 111 lines, 1917 cg iterations).
TEST_CASE("planar with solver pcg: lines along the polylines, the issue's targets on the tutorial mesh" *
          test::needs_shared(kTutorial)) {
  const PlanarRun r = run_planar(test::shared_data(kTutorial), {{"solver", {{"name", "pcg"}}}});
  MESSAGE("pcg: " << r.report.iterations.size() << " iterations, planarity_max "
                  << metric(r.report.best_metrics, "planarity_max") << ", " << r.report.solver.lines << " lines, "
                  << r.report.solver.total_iterations << " cg iterations");
  CHECK(r.report.converged);
  CHECK(metric(r.report.best_metrics, "planarity_max") <= 1e-4);
  CHECK(r.report.iterations.size() <= 30);
  CHECK(r.report.solver.lines > 50);
  CHECK(r.report.solver.eliminated > 0);  // the normals are eliminated onto the vertex system
  CHECK(r.max_surface_distance <= 0.01 * r.diagonal);
}

// A free boundary meets the class's planarity tolerance (1e-4) and stays within 1% of
// the diagonal of the input surface.
TEST_CASE("planar: a free boundary with closeness does not drift" * test::needs_shared(kTutorial)) {
  const PlanarRun r = run_planar(test::shared_data(kTutorial), {{"params", {{"boundary", "free"}}}});
  MESSAGE("free boundary: planarity_max " << metric(r.report.best_metrics, "planarity_max")
                                          << ", max distance to the input surface "
                                          << r.max_surface_distance / r.diagonal << " of the diagonal");
  CHECK(metric(r.report.best_metrics, "planarity_max") <= 1e-4);
  CHECK(r.report.converged);
  CHECK(r.max_surface_distance <= 0.01 * r.diagonal);
}

TEST_CASE("planar: an already planar mesh stays put" * test::needs_shared("quad/conical1.obj")) {
  const char* file = "quad/conical1.obj";
  const PlanarRun r = run_planar(test::shared_data(file));
  MESSAGE("conical1: planarity_max " << metric(r.report.initial_metrics, "planarity_max") << " -> "
                                     << metric(r.report.best_metrics, "planarity_max") << ", displacement "
                                     << r.max_displacement / r.diagonal << " of the diagonal");
  CHECK(r.max_displacement <= 1e-4 * r.diagonal);
  CHECK(r.report.converged);
}

// On beast.obj (measured; the run stops after 3 iterations as its faces start to
// degenerate, keeping the best iterate): quads 0.385 -> 0.226, pentagons 0.065 -> 1.3e-3,
// hexagons 0.081 -> 4.4e-5, triangles stay 0.
TEST_CASE("planar: a mixed-degree mesh improves for every degree, triangles are not penalised" *
          test::needs_shared("quad/beast.obj")) {
  const char* file = "quad/beast.obj";
  Job job = test::job({{"mesh", {{"file", test::shared_data(file)}}}, {"class", "planar"},
                       {"stop", {{"max_iterations", 10}}}});
  const Mesh& m = job.problem->mesh();
  const auto input = m.positions();
  auto per_degree = [&](const std::vector<Vec3>& p) {
    std::map<int, double> worst;
    for (int f = 0; f < m.num_faces(); ++f)
      worst[m.face_degree(f)] = std::max(worst[m.face_degree(f)], planar::face_planarity(m, p.data(), f));
    return worst;
  };
  const auto before = per_degree(input);
  optimize(*job.problem, job.options);
  const auto after = per_degree(job.problem->model_positions());
  REQUIRE(before.size() >= 3);
  for (const auto& [deg, value] : before) {
    MESSAGE("degree " << deg << ": max planarity " << value << " -> " << after.at(deg));
    if (deg == 3) {
      CHECK(after.at(deg) == 0.0);
    } else {
      CHECK(after.at(deg) < (deg == 4 ? 0.7 : 0.1) * value);
    }
  }
}

TEST_CASE("planar: faces with every vertex fixed are refused at set-up, naming them") {
  const auto path = (std::filesystem::temp_directory_path() / "kappa_test_twisted_quad.off").string();
  {
    std::ofstream o(path);
    o << "OFF\n4 1 0\n0 0 0\n1 0 0.1\n1 1 0\n0 1 0.1\n4 0 1 2 3\n";
  }
  // Glide mode: all four vertices are corners (valence 2).
  try {
    test::job({{"mesh", path}, {"class", "planar"}});
    FAIL("no error");
  } catch (const InputError& e) {
    const std::string what = e.what();
    MESSAGE(what);
    CHECK(what.find("cannot become planar") != std::string::npos);
    CHECK(what.find("faces 0") != std::string::npos);
  }
  CHECK_THROWS_AS(test::job({{"mesh", path}, {"class", "planar"}, {"params", {{"boundary", "fixed"}}}}), InputError);
  CHECK_NOTHROW(test::job({{"mesh", path}, {"class", "planar"}, {"params", {{"boundary", "free"}}}}));
  std::filesystem::remove(path);
}

TEST_CASE("planar: bad input gets one clear error") {
  for (const auto& [file, expect] : std::vector<std::pair<std::string, std::string>>{
           {"quad/cube_40k.obj", "non-manifold"}, {"quad/QuadMesh.off", "0-based"}}) {
    if (!test::have_shared_data(file)) {
      MESSAGE("skipped " << file << ": ../shared/data is absent");
      continue;
    }
    CAPTURE(file);
    try {
      test::job({{"mesh", test::shared_data(file)}, {"class", "planar"}});
      FAIL("no error for " << file);
    } catch (const InputError& e) {
      MESSAGE(std::string(e.what()));
      CHECK(std::string(e.what()).find(expect) != std::string::npos);
    }
  }
  // A generated quad net, so that these run without ../shared.
  const nlohmann::json quads = {{"generate", "saddle"}, {"n", 6}, {"quad", true}};
  try {
    test::job({{"mesh", quads}, {"class", "planar"}, {"params", {{"reference", "/nonexistent/ref.obj"}}}});
    FAIL("no error for a missing reference");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("/nonexistent/ref.obj: cannot open") != std::string::npos);
  }
  CHECK_THROWS_AS(test::job({{"mesh", quads}, {"class", "planar"}, {"params", {{"boundary", "sliding"}}}}),
                  RecipeError);
}
