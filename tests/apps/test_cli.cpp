// The kappa command line: contracts of commands, flags, outputs and errors.
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>

#include <nlohmann/json.hpp>

#include "cli.h"
#include "test_plugins.h"

#include <cmath>

using namespace kappa;
using test::TempDir;

namespace {
int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}
}  // namespace

TEST_CASE("kappa --version") {
  TempDir d;
  const auto r = test::kappa("--version", d);
  CHECK(r.status == 0);
  CHECK(r.out.find("kappa 0.") == 0);
}

TEST_CASE("gen and optimize: outputs, history contract, vertex order kept") {
  TempDir d;
  auto r = test::kappa("gen cylinder --radius 1 --height 1 --segments 16 --rings 9 --perturb 0.02 --seed 3 -o c.obj", d);
  REQUIRE(r.status == 0);
  r = test::kappa("optimize c.obj --class minimal -o out.obj --history h.json --fields f.ply", d);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("converged") != std::string::npos);
  CHECK(r.err.empty());  // quiet when not a terminal

  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  for (const char* k : {"converged", "reason", "analyze_count", "mesh", "iterations"}) CHECK(h.contains(k));
  // One symbolic analysis per motion the run used (full-then-normal: two patterns).
  CHECK(h["analyze_count"] == (h.contains("motion_switch") && !h["motion_switch"].is_null() ? 2 : 1));
  CHECK(h["mesh"]["vertices"] == 16 * 9);
  CHECK(h["mesh"]["faces"] == 16 * 8 * 2);
  CHECK(h["mesh"]["edges"] == 16 * 9 + 16 * 8 * 2);
  REQUIRE(h["iterations"].size() >= 1);
  for (const auto& it : h["iterations"]) {
    for (const char* k : {"total", "hard", "fairness", "target"}) CHECK(it["energy"].contains(k));
    for (const char* k : {"evaluate", "assemble", "factorize", "solve", "total"}) CHECK(it["time"].contains(k));
    CHECK(it.contains("max_target"));
    CHECK(it.contains("step"));
  }
  CHECK(h["converged"] == true);

  const auto in = read_mesh(d / "c.obj"), out = read_mesh(d / "out.obj");
  REQUIRE(out.mesh.num_vertices() == in.mesh.num_vertices());
  REQUIRE(out.mesh.num_faces() == in.mesh.num_faces());
  for (int f = 0; f < in.mesh.num_faces(); ++f) {
    const auto a = in.mesh.face_vertices(f), b = out.mesh.face_vertices(f);
    CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
  }
  // Boundary vertices stay; the perturbed interior moves.
  double moved = 0;
  for (int v = 0; v < in.mesh.num_vertices(); ++v) {
    const double dv = (in.mesh.position(v) - out.mesh.position(v)).norm();
    if (in.mesh.is_boundary_vertex(v)) CHECK(dv == 0.0);
    moved = std::max(moved, dv);
  }
  CHECK(moved > 0.01);
  const auto f = read_mesh(d / "f.ply");
  for (const char* name : {"target_energy", "quality", "fairness_energy", "hard_energy", "displacement"})
    CHECK(f.fields.find_vertex(name) != nullptr);
}

TEST_CASE("bad input: one line, exit status 2, nothing clobbered") {
  TempDir d;
  {
    std::ofstream keep(d / "keep.obj");
    keep << "precious\n";
  }
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  struct Case {
    std::string args, expect;
  };
  std::vector<Case> cases = {
      {"optimize missing.obj --class minimal -o keep.obj", "missing.obj"},
      {"optimize c.obj --class nosuchclass -o keep.obj", "minimal"},
      {"optimize c.obj --class minimal --param nosuchparam=1 -o keep.obj", "nosuchparam"},
      {"optimize c.obj --class minimal --solver lu -o keep.obj", "cholmod"},
      {"optimize c.obj --class minimal --plugin-dir /nonexistent -o keep.obj", "/nonexistent"},
      {"run nosuch.json", "nosuch.json"},
  };
  {
    std::ofstream bad(d / "bad.json");
    bad << R"({"mesh": "c.obj", "class": "minimal", "stopp": {}, "output": {"mesh": "keep.obj"}})";
    std::ofstream nan(d / "nan.obj");
    nan << "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n";
    std::ofstream idx(d / "idx.obj");
    idx << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -7\n";
  }
  cases.push_back({"run bad.json", "stopp"});
  cases.push_back({"optimize nan.obj --class minimal -o keep.obj", "nan.obj"});
  cases.push_back({"optimize idx.obj --class minimal -o keep.obj", "idx.obj"});
  if (test::have_shared_data("quad/QuadMesh.off"))
    cases.push_back({"optimize '" + test::shared_data("quad/QuadMesh.off") + "' --class minimal -o keep.obj", "1085"});
  if (test::have_shared_data("quad/cube_40k.obj"))
    cases.push_back({"optimize '" + test::shared_data("quad/cube_40k.obj") + "' --class minimal -o keep.obj",
                     "non-manifold"});
  for (const auto& c : cases) {
    CAPTURE(c.args);
    const auto r = test::kappa(c.args, d);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("kappa: error: ") == 0);
    CHECK(r.err.find(c.expect) != std::string::npos);
    CHECK(test::read_text(d / "keep.obj") == "precious\n");
  }
}

TEST_CASE("a boundary no minimal surface spans ends with a statement and a sane result") {
  if (!test::have_shared_data("open/Cylinder.off")) {
    MESSAGE("skipped: ../shared/data/open/Cylinder.off is absent");
    return;
  }
  TempDir d;
  const auto r = test::kappa("optimize '" + test::shared_data("open/Cylinder.off") +
                                 "' --class minimal -o out.obj --history h.json --strict",
                             d);
  CAPTURE(r.out);
  CAPTURE(r.err);
  CHECK(r.status == 3);  // completed, not converged
  CHECK(r.out.find("not converged: ") != std::string::npos);
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK(h["converged"] == false);
  const auto out = read_mesh(d / "out.obj");  // validates: finite, same faces
  CHECK(out.mesh.num_vertices() == 930);
  for (const auto& p : out.mesh.positions()) CHECK(p.allFinite());
}

TEST_CASE("the resolved recipe of --recipe-out runs as it is, with the same result") {
  TempDir d;
  auto r = test::kappa("gen cylinder --segments 12 --rings 7 -o c.obj", d);
  REQUIRE(r.status == 0);
  r = test::kappa("optimize c.obj --class minimal --iterations 4 -o a.obj --history a.json --recipe-out r.json", d);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  auto recipe = nlohmann::json::parse(test::read_text(d / "r.json"));
  CHECK(recipe["terms"][0].contains("class"));
  recipe["output"] = {{"mesh", "b.obj"}, {"history", "b.json"}};
  {
    std::ofstream(d / "r2.json") << recipe.dump(2);
  }
  r = test::kappa("run r2.json", d);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  const auto a = nlohmann::json::parse(test::read_text(d / "a.json"));
  const auto b = nlohmann::json::parse(test::read_text(d / "b.json"));
  CHECK(a["best"]["total"] == b["best"]["total"]);
  CHECK(test::read_text(d / "a.obj") == test::read_text(d / "b.obj"));
  // The key records the class; it cannot change it.
  recipe["terms"][0]["class"] = recipe["terms"][0]["class"] == "hard" ? "fairness" : "hard";
  {
    std::ofstream(d / "r3.json") << recipe.dump(2);
  }
  r = test::kappa("run r3.json", d);
  CHECK(r.status != 0);
  CHECK(r.err.find("a term's class is fixed") != std::string::npos);
}

TEST_CASE("kappa run and kappa plugins") {
  TempDir d;
  {
    std::ofstream r(d / "r.json");
    r << R"({"mesh": {"generate": "cylinder", "segments": 12, "rings": 7}, "class": "minimal",
            "stop": {"max_iterations": 5}, "output": {"mesh": "o.obj", "history": "h.json"}})";
  }
  const auto r = test::kappa("run r.json", d);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(std::filesystem::exists(d / "o.obj"));
  CHECK(nlohmann::json::parse(test::read_text(d / "h.json"))["iterations"].size() == 5);
  const auto p = test::kappa("plugins --json", d);
  REQUIRE(p.status == 0);
  const auto j = nlohmann::json::parse(p.out);
  for (const char* t : {"face_normals", "fixed_boundary", "fairness_laplacian", "normal_cross_edge",
                        "mean_curvature_vector"})
    CHECK(j["terms"].contains(t));
  CHECK(j["classes"].contains("minimal"));
}
