// Issue 11, item 2: remeshing only behind a flag (`kappa optimize --remesh`, the recipe
// key "remesh"). With it: rounds in the history, iterations numbered across rounds, a new
// connectivity in the result and the summary; without it: nothing of the kind; bad values
// refused with one line.
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>

#include <nlohmann/json.hpp>

#include "cli.h"

#include <fstream>
#include <string>
#include <vector>

using namespace kappa;
using test::count_lines;
using test::TempDir;

namespace {

// A torus whose edges are twice as long around than across the tube: remeshing changes it.
const char* kTorus = "gen torus --param segments=20 --param rings=10 -o t.obj";

}  // namespace

TEST_CASE("optimize --remesh: rounds in the history, iterations numbered across them, new connectivity") {
  TempDir d;
  REQUIRE(test::kappa(kTorus, d).status == 0);
  // Ten iterations are too few to improve the target here (its per-vertex mean H^2 rises
  // 1.65 -> 2.13 as the remeshing moves vertices): the check is off, the history is the point.
  const auto r = test::kappa("optimize t.obj --class willmore --remesh --set remesh.every=4 --iterations 10 "
                             "--set stop.require_improvement=false "
                             "-o out.obj --history h.json --fields f.ply --recipe-out r.json --quiet",
                             d);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("connectivity changed: remeshed 2 times (every 4 iterations)") != std::string::npos);
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  REQUIRE(h.contains("remesh"));
  REQUIRE(h["remesh"].size() == 2);
  CHECK(h["remesh"][0]["iteration"] == 4);
  CHECK(h["remesh"][1]["iteration"] == 8);
  CHECK(h["remesh"][0]["vertices_before"] == 200);
  CHECK(h["remesh"][0]["edge_length"].get<double>() > 0);
  REQUIRE(h["iterations"].size() == 10);
  for (int i = 0; i < 10; ++i) CHECK(h["iterations"][i]["iteration"] == i + 1);
  // The history's mesh is the result's, which is the last round's.
  const auto out = read_mesh(d / "out.obj");
  CHECK(h["mesh"]["vertices"] == out.mesh.num_vertices());
  CHECK(h["remesh"][1]["vertices"] == out.mesh.num_vertices());
  CHECK(out.mesh.num_vertices() != 200);
  CHECK(out.mesh.boundary_loops().empty());
  CHECK(out.mesh.num_vertices() - out.mesh.num_edges() + out.mesh.num_faces() == 0);  // still a torus
  CHECK(read_mesh(d / "f.ply").mesh.num_vertices() == out.mesh.num_vertices());
  // The resolved recipe carries the defaults, and runs again.
  const auto recipe = nlohmann::json::parse(test::read_text(d / "r.json"));
  CHECK(recipe["remesh"] == nlohmann::json({{"every", 4}, {"edge_length", 0.0}, {"sweeps", 5}, {"settle", 1e-3}}));
}

TEST_CASE("optimize --remesh: once the rounds' energies settle, the rest of the budget is one last round") {
  TempDir d;
  REQUIRE(test::kappa("gen sphere --param subdivisions=2 --perturb 0.05 --seed 1 -o s.obj", d).status == 0);
  const std::string run = "optimize s.obj --class willmore --remesh --set remesh.every=5 --iterations 60 -o out.obj "
                          "--history h.json --quiet";
  // A round's best energy within 1e-3 of the one before: no more remeshing.
  const auto r = test::kappa(run, d);
  CAPTURE(r.out);
  REQUIRE(r.status == 0);
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK(h["remesh"].size() < 11);
  CHECK(r.out.find("; settled at iteration ") != std::string::npos);
  CHECK(h["iterations"].size() == 60);
  // settle = 0: remeshing every 5 iterations to the end, 11 times.
  const auto all = test::kappa(run + " --set remesh.settle=0", d);
  REQUIRE(all.status == 0);
  CHECK(nlohmann::json::parse(test::read_text(d / "h.json"))["remesh"].size() == 11);
  CHECK(all.out.find("settled") == std::string::npos);
}

TEST_CASE("optimize --remesh: a remeshing that fails leaves the run going on the current mesh" *
          test::needs_shared("open/mannequin-devil.off")) {
  // The soap film of the mannequin's boundary from the input (not from the class's harmonic
  // start, which reaches it without specks): the first round's iterate has faces of 1e-11
  // of the mean area in crumpled specks, which the remesher cannot clear.
  TempDir d;
  const auto r = test::kappa("optimize '" + test::shared_data("open/mannequin-devil.off") +
                                 "' --class minimal --set start=input --remesh --iterations 30 -o out.obj "
                                 "--history h.json --quiet",
                             d);
  CAPTURE(r.out);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);  // the area fell: the target check passes
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  const auto reason = h["reason"].get<std::string>();
  CAPTURE(reason);
  const auto at = reason.find("; remeshing at iteration ");
  REQUIRE(at != std::string::npos);
  CHECK(reason.find("the run went on without remeshing") != std::string::npos);
  const int failed_at = std::stoi(reason.substr(at + std::string("; remeshing at iteration ").size()));
  CHECK(static_cast<int>(h["iterations"].size()) > failed_at);  // iterations after the failure
  CHECK(h["remesh"].empty());
  CHECK(read_mesh(d / "out.obj").mesh.num_vertices() == 12977);  // the input's connectivity
}

TEST_CASE("without --remesh nothing changes: no rounds, the input's connectivity, no remesh key") {
  TempDir d;
  REQUIRE(test::kappa(kTorus, d).status == 0);
  const auto r = test::kappa("optimize t.obj --class willmore --iterations 6 -o out.obj --history h.json "
                             "--recipe-out r.json --quiet",
                             d);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("connectivity") == std::string::npos);
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK_FALSE(h.contains("remesh"));
  CHECK_FALSE(h["recipe"].contains("remesh"));
  CHECK_FALSE(nlohmann::json::parse(test::read_text(d / "r.json")).contains("remesh"));
  const auto in = read_mesh(d / "t.obj"), out = read_mesh(d / "out.obj");
  REQUIRE(out.mesh.num_faces() == in.mesh.num_faces());
  for (int f = 0; f < in.mesh.num_faces(); ++f) {
    const auto a = in.mesh.face_vertices(f), b = out.mesh.face_vertices(f);
    CHECK(std::equal(a.begin(), a.end(), b.begin(), b.end()));
  }
}

TEST_CASE("bad remesh values: one line naming the key, exit 2, nothing written") {
  TempDir d;
  REQUIRE(test::kappa(kTorus, d).status == 0);
  {
    std::ofstream keep(d / "keep.obj");
    keep << "precious\n";
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--set remesh.every=0", "'remesh.every' must be an integer >= 1"},
      {"--set remesh.every=2.5", "'remesh.every' must be an integer >= 1"},
      {"--set remesh.edge_length=-1", "'remesh.edge_length' must be a finite number >= 0"},
      {"--set remesh.edge_length=fast", "'remesh.edge_length'"},
      {"--set remesh.sweeps=101", "'remesh.sweeps' must be an integer in [1, 100]"},
      {"--set remesh.settle=-1", "'remesh.settle' must be a finite number >= 0"},
      {"--set remesh.often=3", "unknown key 'remesh.often'"},
      {"--set remesh=3", "'remesh' must be an object"},
      {"--remesh --report rep", "a report cannot follow a remeshing run"},
  };
  REQUIRE(test::kappa("gen cylinder --quad -o q.obj", d).status == 0);
  for (const auto& [args, expect] : cases) {
    CAPTURE(args);
    const auto r = test::kappa("optimize t.obj --class willmore -o keep.obj --quiet " + args, d);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find(expect) != std::string::npos);
    CHECK(test::read_text(d / "keep.obj") == "precious\n");
    CHECK_FALSE(std::filesystem::exists(d / "rep"));
  }
  const auto q = test::kappa("optimize q.obj --class willmore --remesh -o keep.obj --history h.json --quiet", d);
  CAPTURE(q.err);
  CHECK(q.status == 2);
  CHECK(count_lines(q.err) == 1);
  CHECK(q.err.find("'remesh' needs a triangle mesh; face 0 of q.obj has 4 vertices") != std::string::npos);
  CHECK(test::read_text(d / "keep.obj") == "precious\n");
  CHECK_FALSE(std::filesystem::exists(d / "h.json"));
}
