// Issue 13, items 3 and 4 in the library: OBJ faces of any degree, a UTF-8 byte order
// mark before OBJ, OFF and PLY text, recipe text parsed with line and column and a
// nesting limit, and OptimizerOptions::is_valid naming each field by its recipe key.
#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/recipe.h>

#include <doctest/doctest.h>

#include "mesh_files.h"

#include <cmath>
#include <string>

using kappa::test::contains;
using kappa::test::write_bytes;

TEST_CASE("OBJ: a face of 300 corners reads, and kappa reads its own output back") {
  kappa::test::ScratchFolder dir;
  std::string obj, face = "f";
  constexpr int n = 300;
  for (int i = 0; i < n; ++i) {
    obj += "v " + std::to_string(std::cos(2 * M_PI * i / n)) + " " + std::to_string(std::sin(2 * M_PI * i / n)) + " 0\n";
    face += " " + std::to_string(i + 1);
  }
  write_bytes(dir.file("poly.obj"), obj + face + "\n");
  const kappa::LoadedMesh in = kappa::read_mesh(dir.file("poly.obj"));
  REQUIRE(in.mesh.num_faces() == 1);
  CHECK(in.mesh.face_vertices(0).size() == n);
  CHECK(in.warnings.empty());
  kappa::write_mesh(dir.file("again.obj"), in.mesh);
  const kappa::LoadedMesh again = kappa::read_mesh(dir.file("again.obj"));
  REQUIRE(again.mesh.num_faces() == 1);
  CHECK(again.mesh.face_vertices(0).size() == n);
  CHECK(again.mesh.positions() == in.mesh.positions());
  // Relative indices and empty fields on a polygon too.
  write_bytes(dir.file("rel.obj"), "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0.5 1.5 0\nv 0 1 0\nf -5// -4// -3// -2// -1//\n");
  const kappa::LoadedMesh rel = kappa::read_mesh(dir.file("rel.obj"));
  REQUIRE(rel.mesh.num_faces() == 1);
  CHECK(rel.mesh.face_vertices(0).size() == 5);
}

TEST_CASE("a UTF-8 byte order mark before OBJ, OFF and ASCII PLY text is skipped") {
  kappa::test::ScratchFolder dir;
  const std::string bom = "\xEF\xBB\xBF";
  write_bytes(dir.file("t.obj"), bom + "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  write_bytes(dir.file("t.off"), bom + "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  write_bytes(dir.file("t.ply"), bom + "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                       "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                       "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  for (const char* f : {"t.obj", "t.off", "t.ply"}) {
    CAPTURE(f);
    const kappa::LoadedMesh m = kappa::read_mesh(dir.file(f));
    CHECK(m.mesh.num_vertices() == 3);
    CHECK(m.mesh.num_faces() == 1);
  }
}

TEST_CASE("parse_recipe_text: line and column of a syntax error, a byte order mark, the nesting limit") {
  auto error = [](const std::string& text) -> std::string {
    try {
      kappa::parse_recipe_text(text, "r.json");
    } catch (const kappa::RecipeError& e) {
      return e.what();
    }
    return "(no error)";
  };
  CHECK(contains(error("{\"a\": 1,\n  \"b\": [1, 2,]}"), "r.json: not valid JSON: line 2, column 14"));
  CHECK(contains(error(""), "line 1, column 1"));
  CHECK(contains(error("{\"a\": 1e999}"), "r.json: not valid JSON"));
  CHECK(kappa::parse_recipe_text("\xEF\xBB\xBF{\"a\": 1}", "r.json")["a"] == 1);
  // 64 levels are allowed, 65 are not; brackets inside strings do not count.
  const std::string ok = std::string(kappa::kMaxRecipeDepth, '[') + std::string(kappa::kMaxRecipeDepth, ']');
  CHECK(kappa::parse_recipe_text(ok, "r.json").is_array());
  CHECK(kappa::parse_recipe_text("[\"" + std::string(1000, '[') + "\"]", "r.json").is_array());
  CHECK(contains(error("\n [" + ok + "]"), "r.json: line 2, column 66: nested more than 64 levels"));
  CHECK(contains(error(std::string(200000, '{')), "nested more than 64"));
}

TEST_CASE("OptimizerOptions::is_valid names the first bad field by its recipe key and its range") {
  kappa::OptimizerOptions o;
  std::string e;
  CHECK(o.is_valid(&e));
  CHECK(e.empty());
  CHECK(o.is_valid(nullptr));
  auto bad = [&](auto change, const std::string& expect) {
    kappa::OptimizerOptions x;
    change(x);
    std::string error;
    CHECK_FALSE(x.is_valid(&error));
    CHECK(contains(error, expect));
  };
  bad([](auto& x) { x.max_iterations = -3; }, "'stop.max_iterations' must be an integer in [0, 2147483647], not -3");
  bad([](auto& x) { x.reject_factor = -1; }, "'stop.reject_factor' must be a number in [0, inf), not -1");
  bad([](auto& x) { x.max_retries = -3; }, "'stop.max_retries' must be an integer in [0, 100], not -3");
  bad([](auto& x) { x.min_area_ratio = 5; }, "'stop.min_area_ratio' must be a number in [0, 1), not 5");
  bad([](auto& x) { x.divergence_patience = 0; }, "'stop.divergence_patience' must be an integer in [1, 2147483647]");
  bad([](auto& x) { x.step_tol = NAN; }, "'stop.step_tol' must be a number in [0, inf), not nan");
  bad([](auto& x) { x.eps = kappa::Schedule(-1e-3); }, "'solver.eps' must be finite and >= 0");
  bad([](auto& x) { x.eps = kappa::Schedule::piecewise({{0, 1e-3}, {4, -1}}); }, "'solver.eps'");
  bad([](auto& x) { x.class_weight[2] = kappa::Schedule(INFINITY); }, "'weights.target'");
  bad([](auto& x) { x.solver.cg_tolerance = 0; }, "'solver.cg_tolerance' must be a number in (0, 1), not 0");
  bad([](auto& x) { x.metric_tolerance.push_back({"planarity_max", -1}); }, "'stop.metrics.planarity_max'");
  bad([](auto& x) { x.fold_angle = 181; }, "'stop.fold_angle' must be a number in [0, 180]");
  bad([](auto& x) { x.relax = 2; }, "'solver.relax'");
  bad([](auto& x) { x.damping_start = -1; }, "'damping_start'");
}
