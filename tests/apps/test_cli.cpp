// The kappa command line: contracts of commands, flags, outputs and errors.
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>

#include <nlohmann/json.hpp>

#include "cli.h"
#include <kappa/testing/plugins.h>

#include <cmath>

using namespace kappa;
using test::TempDir;

using test::count_lines;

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
  r = test::kappa("optimize c.obj --class minimal -o out.obj --history h.json --fields f.ply --quiet", d);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("converged") != std::string::npos);
  CHECK(r.err.empty());  // --quiet: no progress lines (test_cli_run_status.cpp has them)

  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  for (const char* k : {"converged", "reason", "analyze_count", "mesh", "iterations"}) CHECK(h.contains(k));
  // One symbolic analysis per motion the run used (full-then-normal: two patterns). The
  // perturbed interior is not at rest along the surface: the run starts with full motion.
  REQUIRE(h.contains("iterations"));
  REQUIRE(!h["iterations"].empty());
  CHECK(h["iterations"][0]["motion"] == "full");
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

TEST_CASE("minimal on an input at rest along the surface starts in normal motion, to the same catenoid") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 40 --rings 21 -o c.obj", d).status == 0);
  auto r = test::kappa("optimize c.obj --class minimal -o a.obj --history a.json --quiet", d);
  INFO(r.err);
  REQUIRE(r.status == 0);
  const auto a = nlohmann::json::parse(test::read_text(d / "a.json"));
  CHECK(a["converged"] == true);
  REQUIRE(a.contains("motion_switch"));
  CHECK(a["motion_switch"]["iteration"] == 1);
  CHECK(a["motion_switch"]["reason"].get<std::string>().find("at rest along the surface") != std::string::npos);
  CHECK(a["analyze_count"] == 1);  // the full pattern is never analysed
  for (const auto& it : a["iterations"]) CHECK(it["motion"] == "normal");
  CHECK(a["iterations"].size() <= 10);
  // With the rule off, the same recipe starts with full motion and reaches the same
  // catenoid: radii within 1% of the normal-motion run's distance from the exact one.
  r = test::kappa("optimize c.obj --class minimal -o b.obj --history b.json --quiet --set solver.normal_start=0", d);
  REQUIRE(r.status == 0);
  const auto b = nlohmann::json::parse(test::read_text(d / "b.json"));
  CHECK(b["iterations"][0]["motion"] == "full");
  CHECK(b["analyze_count"] == 2);
  const auto ma = read_mesh(d / "a.obj"), mb = read_mesh(d / "b.obj");
  // The catenoid r(z) = c cosh(z / c) through the unit circles at z = -1/2 and 1/2.
  double c = 0.8;
  for (int k = 0; k < 60; ++k) c = 1.0 / std::cosh(0.5 / c);
  double err_a = 0, err_b = 0;
  for (int v = 0; v < ma.mesh.num_vertices(); ++v) {
    const auto pa = ma.mesh.position(v), pb = mb.mesh.position(v);
    const double ra = std::hypot(pa.x(), pa.y()), rb = std::hypot(pb.x(), pb.y());
    err_a = std::max(err_a, std::abs(ra - c * std::cosh(pa.z() / c)) / (c * std::cosh(pa.z() / c)));
    err_b = std::max(err_b, std::abs(rb - c * std::cosh(pb.z() / c)) / (c * std::cosh(pb.z() / c)));
  }
  CAPTURE(err_a);
  CAPTURE(err_b);
  CHECK(err_a > 1e-4);  // the discretisation's error, not zero
  CHECK(err_a < 5e-3);
  CHECK(std::abs(err_a - err_b) <= 0.02 * err_b);
}

TEST_CASE("a run whose steps the damping holds back has stalled, not converged") {
  // total-curvature on the kink-and-buckle sheet (thesis 5.17): from iteration 50 on the
  // damping mu climbs past 1e8 while the steps shrink to 1e-16 and the energy stops
  // changing; that is no evidence of a minimiser (docs/numerics.md, F3).
  TempDir d;
  REQUIRE(test::kappa("gen kink_buckle -o k.obj", d).status == 0);
  const auto r = test::kappa("optimize k.obj --class total-curvature -o out.obj --history h.json --quiet", d);
  CAPTURE(r.out);
  REQUIRE(r.status == 0);  // its target improved: the result is written
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK(h["converged"] == false);
  CHECK(h["termination"] == "stalled");
  CHECK(h["reason"].get<std::string>().find("the damping holds the step") != std::string::npos);
  REQUIRE(!h["iterations"].empty());
  CHECK(h["iterations"].back()["mu"].get<double>() > 100.0);
  CHECK(h["target_check"]["improved"] == true);
}

TEST_CASE("formats users bring: STL in and out, gzip in, colours and normals carried or noted") {
  TempDir d;
  auto r = test::kappa("gen cylinder --radius 1 --height 1 --segments 16 --rings 9 --perturb 0.02 --seed 3 -o c.stl", d);
  REQUIRE(r.status == 0);
  r = test::kappa("optimize c.stl --class minimal -o out.stl --quiet", d);
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  const auto in = read_mesh(d / "c.stl"), out = read_mesh(d / "out.stl");
  CHECK(in.mesh.num_vertices() == 16 * 9);
  CHECK(out.mesh.num_vertices() == in.mesh.num_vertices());
  CHECK(out.mesh.num_faces() == in.mesh.num_faces());

  // An OBJ with colours and normals, gzip-compressed.
  VertexAttributes a;
  for (int v = 0; v < in.mesh.num_vertices(); ++v) a.colour.emplace_back(v % 2, 0.5, 1.0);
  a.normals = true;
  write_mesh(d / "col.obj", in.mesh, in.mesh.positions(), {}, a);
  REQUIRE(std::system(("gzip -k '" + (d / "col.obj") + "'").c_str()) == 0);
  r = test::kappa("optimize col.obj.gz --class minimal --quiet", d);  // default output: col.minimal.obj
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.empty());
  const auto res = read_mesh(d / "col.minimal.obj");
  CHECK(res.attributes.colour == a.colour);
  CHECK(res.attributes.normals);
  // An output that cannot hold them: one notice line, the run succeeds.
  r = test::kappa("optimize col.obj --class minimal -o out2.stl --quiet", d);
  REQUIRE(r.status == 0);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err == "kappa: note: out2.stl cannot hold the input's colours, normals; they were dropped\n");
  // What the input had beyond them is named too.
  {
    std::ofstream g(d / "g.obj");
    g << "o part\n" << test::read_text(d / "col.obj");
  }
  r = test::kappa("optimize g.obj --class minimal -o out3.obj --quiet", d);
  REQUIRE(r.status == 0);
  CHECK(r.err == "kappa: note: not carried from g.obj to the result: groups and objects (g/o)\n");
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
    // --quiet: the error is the only line (without it, progress lines may precede it).
    const auto r = test::kappa(c.args + " --quiet", d);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("kappa: error: ") == 0);
    CHECK(r.err.find(c.expect) != std::string::npos);
    CHECK(test::read_text(d / "keep.obj") == "precious\n");
  }
}

TEST_CASE("a boundary no minimal surface spans ends with a statement and a sane result" *
          test::needs_shared("open/Cylinder.off")) {
  TempDir d;
  // The neck pinches, faces collapse, the run stalls with |H| higher than the input's: no
  // result (exit 8), one line saying so.
  const auto no = test::kappa("optimize '" + test::shared_data("open/Cylinder.off") +
                                  "' --class minimal -o out.obj --history h.json --quiet",
                              d);
  CAPTURE(no.err);
  CHECK(no.status == 8);
  CHECK(count_lines(no.err) == 1);
  CHECK(no.err.find("the target did not improve: H estimated by") != std::string::npos);
  CHECK(!std::filesystem::exists(d / "out.obj"));
  // Asked for whatever the run reached: a sane mesh and the statement.
  const auto r = test::kappa("optimize '" + test::shared_data("open/Cylinder.off") +
                                 "' --class minimal -o out.obj --history h.json --strict "
                                 "--set stop.require_improvement=false",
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

TEST_CASE("memory budget: auto switches to pcg, an explicit cholmod stops with one line before factorising") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 20 --rings 11 -o c.obj", d).status == 0);
  // Within the budget: cholmod, and the history says why.
  auto r = test::kappa("optimize c.obj --class minimal -o a.obj --history a.json", d);
  REQUIRE(r.status == 0);
  auto h = nlohmann::json::parse(test::read_text(d / "a.json"));
  CHECK(h["solver"]["name"] == "cholmod");
  CHECK(h["solver"]["reason"].get<std::string>().find("fits") != std::string::npos);
  CHECK(h["solver"]["factor_estimate_mib"].get<double>() > 0);
  // A budget of 1 KiB: the automatic choice takes the iterative path and still converges.
  r = test::kappa("optimize c.obj --class minimal -o b.obj --history b.json --max-memory 1K", d);
  CAPTURE(r.out);
  REQUIRE(r.status == 0);
  h = nlohmann::json::parse(test::read_text(d / "b.json"));
  CHECK(h["solver"]["name"] == "pcg");
  CHECK(h["solver"]["memory_budget_mib"].get<double>() == doctest::Approx(1.0 / 1024));
  CHECK(r.out.find("solver pcg: cholmod's factor would need") != std::string::npos);
  CHECK(h["converged"] == true);
  // cholmod requested explicitly: one line naming estimate and budget, exit 2, nothing written.
  std::ofstream(d / "keep.obj") << "precious\n";
  r = test::kappa("optimize c.obj --class minimal -o keep.obj --max-memory 1K --solver cholmod --quiet", d);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("over the memory budget") != std::string::npos);
  CHECK(r.err.find("--max-memory") != std::string::npos);
  CHECK(test::read_text(d / "keep.obj") == "precious\n");
  // Sizes that are not sizes are recipe errors.
  r = test::kappa("optimize c.obj --class minimal -o x.obj --max-memory lots --quiet", d);
  CHECK(r.status == 2);
  CHECK(r.err.find("max_memory") != std::string::npos);
}
