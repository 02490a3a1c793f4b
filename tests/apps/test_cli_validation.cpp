// Issue 13, items 1, 3 and 4 at the command line: every output checked before any work,
// every option validated with its JSON path and range, recipes read exactly (syntax
// errors with line and column, a byte order mark, a nesting limit), --recipe-out that
// runs from any folder. Each bad case: exit 2, one line, existing files untouched.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "cli.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <unistd.h>

using namespace kappa;
using test::count_lines;
using test::TempDir;

namespace {

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary);
  f << text;
}

// `kappa ARGS --quiet` must fail with exit 2 and one line containing every `expect`.
void bad(const TempDir& d, const std::string& args, const std::vector<std::string>& expect) {
  CAPTURE(args);
  const auto r = test::kappa(args + " --quiet", d);
  CAPTURE(r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("kappa: error: ") == 0);
  for (const auto& e : expect) {
    CAPTURE(e);
    CHECK(r.err.find(e) != std::string::npos);
  }
}

// A recipe on c.obj (class minimal) with `extra` members added to its top level.
std::string recipe(const std::string& extra) {
  return R"({"mesh": "c.obj", "class": "minimal", "output": {"mesh": "keep.obj"})" +
         (extra.empty() ? "" : ", " + extra) + "}";
}

}  // namespace

TEST_CASE("recipe syntax errors give line and column; a byte order mark is read; nesting is limited") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  write(d / "keep.obj", "precious\n");
  write(d / "syntax.json", "{\"mesh\": \"c.obj\",\n \"class\": \"minimal\",\n \"stop\": {\"max_iterations\": 3,}}\n");
  bad(d, "run syntax.json", {"syntax.json", "line 3, column 31", "not valid JSON"});
  // 200,000 levels: refused while reading, with the place (the parser's result would be copied recursively).
  write(d / "deep.json", R"({"mesh": "c.obj", "class": "minimal", "description": )" + std::string(200000, '[') +
                             std::string(200000, ']') + "}");
  bad(d, "run deep.json", {"deep.json", "line 1, column", "nested more than 64 levels"});
  // The same through --set, which takes JSON values.
  bad(d, "optimize c.obj --class minimal -o keep.obj --set 'description=" + std::string(100, '[') +
             std::string(100, ']') + "'",
      {"nested more than 64 levels"});
  // A UTF-8 byte order mark, as Windows editors write it, is no error.
  write(d / "bom.json", "\xEF\xBB\xBF" + recipe(R"("stop": {"max_iterations": 2})"));
  const auto r = test::kappa("run bom.json --quiet", d);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(test::read_text(d / "keep.obj") != "precious\n");
}

TEST_CASE("every recipe option is validated: the key by its JSON path and the allowed range or type") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  write(d / "keep.obj", "precious\n");
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      // Wrong types for whole sections are errors, never ignored.
      {R"("stop": -1)", {"'stop' must be an object"}},
      {R"("stop": [1, 2])", {"'stop' must be an object"}},
      {R"("stop": "fast")", {"'stop' must be an object"}},
      {R"("solver": 3)", {"'solver' must be an object"}},
      {R"("weights": [])", {"'weights' must be an object"}},
      {R"("estimate": true)", {"'estimate' must be an object"}},
      // Ranges.
      {R"("stop": {"max_iterations": -3})", {"'stop.max_iterations'", "[0, 2147483647]", "-3"}},
      {R"("stop": {"max_iterations": 9223372036854775808})", {"'stop.max_iterations'", "integer", "not 9223372036854775808"}},
      {R"("stop": {"max_iterations": 2.5})", {"'stop.max_iterations'", "integer"}},
      {R"("stop": {"max_retries": -3})", {"'stop.max_retries'", "[0, 100]"}},
      {R"("stop": {"reject_factor": -1})", {"'stop.reject_factor'", "[0, inf)"}},
      {R"("stop": {"min_area_ratio": 5})", {"'stop.min_area_ratio'", "[0, 1)"}},
      {R"("stop": {"divergence_patience": 0})", {"'stop.divergence_patience'", "[1, 2147483647]"}},
      {R"("stop": {"divergence_factor": 0.5})", {"'stop.divergence_factor'", "[1, inf)"}},
      {R"("stop": {"energy_rtol": -1e-9})", {"'stop.energy_rtol'", "[0, inf)"}},
      {R"("stop": {"fold_angle": 200})", {"'stop.fold_angle'", "[0, 180]"}},
      {R"("stop": {"reinitialize_at": [-1]})", {"'stop.reinitialize_at'"}},
      {R"("stop": {"metrics": {"area": -1}})", {"'stop.metrics.area'", "[0, inf)"}},
      {R"("solver": {"eps": -1e-3})", {"'solver.eps'", ">= 0"}},
      {R"("solver": {"eps": {"piecewise": [[0, 1e-3], [5, -1]]}})", {"'solver.eps'", ">= 0"}},
      {R"("solver": {"eps": {"from": 1e-3, "to": 1e-5, "iterations": 9223372036854775808}})", {"'solver.eps'", "iterations"}},
      {R"("solver": {"cg_tolerance": 0})", {"'solver.cg_tolerance'", "(0, 1)"}},
      {R"("solver": {"cg_max_iterations": -2})", {"'solver.cg_max_iterations'"}},
      {R"("weights": {"target": -1})", {"'weights.target'", ">= 0"}},
      {R"("terms": [{"term": "area", "weight": -2}])", {"weight", ">= 0"}},
  };
  for (const auto& [extra, expect] : cases) {
    write(d / "r.json", recipe(extra));
    bad(d, "run r.json", expect);
    CHECK(test::read_text(d / "keep.obj") == "precious\n");
  }
  // --set goes through the same validation.
  bad(d, "optimize c.obj --class minimal -o keep.obj --set stop.max_retries=-3", {"'stop.max_retries'", "[0, 100]"});
  bad(d, "optimize c.obj --class minimal -o keep.obj --set stop=-1", {"'stop' must be an object"});
  // Command-line flags.
  bad(d, "optimize c.obj --class minimal -o keep.obj --iterations -1", {"'stop.max_iterations'", "-1"});
  bad(d, "gen cylinder --segments -5 -o keep.obj", {"segments", "-5"});
  bad(d, "gen cylinder --radius nan -o keep.obj", {"radius", "not finite"});
  bad(d, "gen cylinder --rings 1 -o keep.obj", {"rings"});
  CHECK(test::read_text(d / "keep.obj") == "precious\n");
}

TEST_CASE("every output is checked before any work: formats, folders, distinct, not an input") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  const std::string input = test::read_text(d / "c.obj");
  write(d / "x.obj", "precious\n");
  std::filesystem::create_directories(d.path / "folder");
  const std::string run = "optimize c.obj --class minimal ";
  bad(d, run + "-o x.ply --fields x.ply", {"-o", "--fields", "x.ply", "same file"});
  bad(d, run + "-o x.obj --history h.json --recipe-out ./h.json", {"--history", "--recipe-out", "same file"});
  bad(d, run + "-o c.obj", {"-o 'c.obj'", "is the input"});
  bad(d, run + "-o folder/../c.obj", {"is the input"});
  bad(d, run + "-o x.obj --recipe-out c.obj", {"--recipe-out"});
  bad(d, run + "-o x.obj --fields f.stl", {"--fields 'f.stl'", ".ply"});
  bad(d, run + "-o x.txt", {"-o 'x.txt'", ".obj, .off, .ply or .stl"});
  bad(d, run + "-o x.obj --history h.txt", {"--history 'h.txt'", ".json"});
  bad(d, run + "-o x.obj --recipe-out r.txt", {"--recipe-out 'r.txt'", ".json"});
  bad(d, run + "-o folder", {"-o 'folder'"});
  bad(d, run + "-o x.obj --history folder/no/h.json", {"--history", "does not exist"});
  bad(d, run + "-o x.obj --report x.obj", {"--report 'x.obj'", "not a folder"});
  write(d / "r.json", R"({"mesh": "c.obj", "class": "minimal", "output": {"mesh": "x.ply", "fields": "x.ply"}})");
  bad(d, "run r.json", {"output.mesh", "output.fields", "same file"});
  write(d / "r.json", R"({"mesh": "c.obj", "class": "minimal", "output": {"mesh": "c.obj"}})");
  bad(d, "run r.json", {"output.mesh", "is the input"});
  write(d / "r.json", R"({"mesh": "c.obj", "class": "minimal", "terms": [{"term": "area", "weight": -1}]})");
  bad(d, "run r.json", {"term 'area': weight must be finite and >= 0 at every iteration, not -1"});
  write(d / "r.json", R"({"mesh": "c.obj", "class": "cmc", "params": {"volume": -1}})");
  bad(d, "run r.json", {"area: param volume must be >= 0"});
  bad(d, "render c.obj -o c.png.obj", {".png"});
  bad(d, "curvature c.obj -o c.obj", {".ply"});
  if (::geteuid() != 0) {  // root may write into any folder
    std::filesystem::create_directories(d.path / "locked");
    std::filesystem::permissions(d.path / "locked", std::filesystem::perms::owner_read | std::filesystem::perms::owner_exec);
    bad(d, run + "-o locked/x.obj", {"-o 'locked/x.obj'", "not writable"});
    std::filesystem::permissions(d.path / "locked", std::filesystem::perms::owner_all);
  }
  CHECK(test::read_text(d / "x.obj") == "precious\n");
  CHECK(test::read_text(d / "c.obj") == input);
}

TEST_CASE("a failed run leaves every existing output as it was: mesh, fields, history, report, recipe-out, render") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 12 --rings 7 --perturb 0.05 --seed 1 -o c.obj", d).status == 0);
  const std::map<std::string, std::string> sentinels = {
      {"m.obj", "mesh sentinel\n"},     {"f.ply", "fields sentinel\n"}, {"h.json", "history sentinel\n"},
      {"rep/index.html", "report\n"}, {"r.json", "recipe sentinel\n"}, {"p.png", "render sentinel\n"}};
  std::filesystem::create_directories(d.path / "rep");
  for (const auto& [name, text] : sentinels) write(d / name, text);
  auto untouched = [&] {
    for (const auto& [name, text] : sentinels) {
      CAPTURE(name);
      CHECK(test::read_text(d / name) == text);
    }
  };
  const std::string all = "optimize c.obj --class minimal -o m.obj --fields f.ply --history h.json --report rep "
                          "--recipe-out r.json --quiet";
  // Refused before the run (an option out of range).
  auto r = test::kappa(all + " --set stop.max_retries=-3", d);
  CHECK(r.status == 2);
  untouched();
  // Failed after the run: every step rejected (exit 7).
  r = test::kappa(all + " --set solver.damping=schedule --set stop.reject_factor=0 --set stop.max_retries=1", d);
  CAPTURE(r.err);
  CHECK(r.status == 7);
  untouched();
  // A render whose field does not exist.
  r = test::kappa("render c.obj --field nosuch -o p.png", d);
  CHECK(r.status == 2);
  untouched();
  // And a run that succeeds replaces them all.
  r = test::kappa(all, d);
  CHECK(r.status == 0);
  for (const auto& [name, text] : sentinels)
    if (name != "p.png") CHECK(test::read_text(d / name) != text);
}

TEST_CASE("--recipe-out sub/r.json stores the mesh path from the recipe's folder: kappa run works from anywhere") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  std::filesystem::create_directories(d.path / "sub");
  auto r = test::kappa("optimize c.obj --class minimal --iterations 3 -o out.obj --recipe-out sub/r.json --quiet", d);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(test::read_text(d / "sub/r.json"));
  CHECK(j["mesh"]["file"] == "../c.obj");
  // From the project folder and from another one.
  r = test::kappa("run sub/r.json --quiet", d);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  TempDir elsewhere;
  r = test::kappa("run '" + (d / "sub/r.json") + "' --quiet", elsewhere);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(std::filesystem::exists(elsewhere / "out.obj"));  // outputs: relative to the working folder
}

TEST_CASE("--recipe-out sub/r.json stores the reference surface from the recipe's folder: kappa run gives the same result") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 10 --rings 5 --quad --perturb 0.05 -o q.obj", d).status == 0);
  REQUIRE(test::kappa("gen cylinder --segments 10 --rings 5 --quad --radius 1.2 -o ref.obj", d).status == 0);
  std::filesystem::create_directories(d.path / "sub");
  const std::string planar = "optimize q.obj --class planar --iterations 3 --quiet ";
  auto r = test::kappa(planar + "--reference ref.obj -o out.obj --recipe-out sub/r.json", d);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  const auto j = nlohmann::json::parse(test::read_text(d / "sub/r.json"));
  CHECK(j["mesh"]["file"] == "../q.obj");
  bool stored = false;
  for (const auto& t : j["terms"])
    if (t["term"] == "closeness_reference") {
      CHECK(t["params"]["reference"] == "../ref.obj");
      stored = true;
    }
  CHECK(stored);
  // The reference is used: without it the result differs.
  REQUIRE(test::kappa(planar + "-o no_ref.obj", d).status == 0);
  CHECK(test::read_text(d / "no_ref.obj") != test::read_text(d / "out.obj"));
  // From another folder: the mesh and the reference are read from the recipe's folder,
  // the output is written to the working folder; the same result.
  TempDir elsewhere;
  r = test::kappa("run '" + (d / "sub/r.json") + "' --quiet", elsewhere);
  CAPTURE(r.err);
  REQUIRE(r.status == 0);
  CHECK(test::read_text(elsewhere / "out.obj") == test::read_text(d / "out.obj"));
  // kappa run: an output that is the reference surface is refused before any work.
  auto clobber = j;
  clobber["output"] = {{"mesh", "ref.obj"}};
  std::ofstream(d / "sub/clobber.json") << clobber.dump();
  const std::string ref = test::read_text(d / "ref.obj");
  r = test::kappa("run sub/clobber.json --quiet", d);
  CHECK(r.status == 2);
  CHECK(test::count_lines(r.err) == 1);
  CHECK(r.err.find("it is the input") != std::string::npos);
  CHECK(test::read_text(d / "ref.obj") == ref);
}

TEST_CASE("--repair: a mesh with a zero-area face is refused without it and optimised with it, the repair named") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  // A sliver: a copy of the first vertex and a face from it to the first vertex and the
  // second (zero area; the copy's position written exactly as the first's).
  std::ifstream in(d / "c.obj");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto v1 = text.find("v ");
  const std::string mid = text.substr(v1, text.find('\n', v1) - v1 + 1);
  int vertices = 0;
  for (size_t p = text.find("\nv "); p != std::string::npos; p = text.find("\nv ", p + 1)) ++vertices;
  if (text.rfind("v ", 0) == 0) ++vertices;
  text.insert(text.find("\nf ") + 1, mid);
  text += "f 1 " + std::to_string(vertices + 1) + " 2\n";
  write(d / "sliver.obj", text);
  bad(d, "optimize sliver.obj --class minimal -o out.obj", {"sliver.obj", "has zero area"});
  CHECK_FALSE(std::filesystem::exists(d / "out.obj"));
  const auto r = test::kappa("optimize sliver.obj --class minimal --repair -o out.obj --recipe-out r.json --quiet", d);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(r.err.find("repaired: dropped 1 zero-area face") != std::string::npos);
  CHECK(std::filesystem::exists(d / "out.obj"));
  // The recipe it wrote repairs too, and a bad value of the key is one clear line.
  std::ifstream rj(d / "r.json");
  const auto recipe_json = nlohmann::json::parse(rj);
  CHECK(recipe_json["mesh"]["repair"] == true);
  write(d / "bad.json", R"({"mesh": {"file": "sliver.obj", "repair": "yes"}, "class": "minimal"})");
  bad(d, "run bad.json", {"'mesh.repair' must be true or false"});
  write(d / "bad2.json", R"({"mesh": {"file": "sliver.obj", "fix": true}, "class": "minimal"})");
  bad(d, "run bad2.json", {"'mesh' with 'file' takes only 'repair' besides it, not 'fix'"});
}
