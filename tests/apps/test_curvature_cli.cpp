// `kappa curvature`: a generated sphere written by `kappa gen`, its fields read back
// from the PLY; the summary on stdout; errors for a missing file and a bad output.
#include <kappa/mesh_io.h>

#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace {

namespace fs = std::filesystem;

struct Result {
  int code;
  std::string out;  // stdout and stderr
};

Result run_kappa(const std::string& args) {
  const std::string cmd = std::string("\"") + KAPPA_EXECUTABLE + "\" " + args + " 2>&1";
  Result r{-1, {}};
  FILE* p = popen(cmd.c_str(), "r");
  REQUIRE(p);
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

fs::path temp_folder(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST_CASE("kappa curvature: sphere fields k1, H and the summary") {
  const fs::path dir = temp_folder("kappa_curvature_cli");
  const std::string mesh = (dir / "s.obj").string(), fields = (dir / "f.ply").string();
  auto g = run_kappa("gen sphere --radius 2 --param subdivisions=4 -o \"" + mesh + "\"");
  REQUIRE_MESSAGE(g.code == 0, g.out);
  auto r = run_kappa("curvature \"" + mesh + "\" -o \"" + fields + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.out);
  CHECK(r.out.find("shape operator") != std::string::npos);
  CHECK(r.out.find("osculating paraboloid") != std::string::npos);
  CHECK(r.out.find("median") != std::string::npos);

  const kappa::LoadedMesh in = kappa::read_mesh(fields);
  CHECK(in.mesh.num_vertices() == 2562);
  for (const char* name : {"k1", "k2", "H", "K", "d1x", "d1y", "d1z", "d2x", "d2y", "d2z", "valid", "paraboloid_k1",
                           "paraboloid_H", "paraboloid_d2z"})
    CHECK_MESSAGE(in.fields.find_vertex(name) != nullptr, name);
  const auto* k1 = in.fields.find_vertex("k1");
  const auto* k2 = in.fields.find_vertex("k2");
  const auto* h = in.fields.find_vertex("H");
  const auto* ph = in.fields.find_vertex("paraboloid_H");
  REQUIRE(k1);
  REQUIRE(k2);
  REQUIRE(h);
  REQUIRE(ph);
  int close = 0;
  for (int v = 0; v < in.mesh.num_vertices(); ++v) {
    CHECK(k1->values[v] >= k2->values[v]);
    CHECK(h->values[v] == doctest::Approx(0.5 * (k1->values[v] + k2->values[v])));
    CHECK(h->values[v] > 0);  // outward normals: H > 0
    if (std::abs(k1->values[v] - 0.5) < 0.02 && std::abs(ph->values[v] - 0.5) < 0.02) ++close;
  }
  CHECK(close > 0.95 * in.mesh.num_vertices());

  // One method only: unprefixed names, no paraboloid_ fields.
  const std::string only = (dir / "p.ply").string();
  r = run_kappa("curvature \"" + mesh + "\" --method paraboloid -o \"" + only + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.out);
  const kappa::LoadedMesh p = kappa::read_mesh(only);
  CHECK(p.fields.find_vertex("k1") != nullptr);
  CHECK(p.fields.find_vertex("paraboloid_k1") == nullptr);
  fs::remove_all(dir);
}

TEST_CASE("kappa curvature: boundary vertices are NaN with valid = 0") {
  const fs::path dir = temp_folder("kappa_curvature_cli_b");
  const std::string mesh = (dir / "c.obj").string(), fields = (dir / "c.ply").string();
  REQUIRE(run_kappa("gen cylinder --radius 0.5 --segments 30 --rings 9 -o \"" + mesh + "\"").code == 0);
  auto r = run_kappa("curvature \"" + mesh + "\" --method shape-operator -o \"" + fields + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.out);
  const kappa::LoadedMesh in = kappa::read_mesh(fields);
  const auto* k1 = in.fields.find_vertex("k1");
  const auto* valid = in.fields.find_vertex("valid");
  REQUIRE(k1);
  REQUIRE(valid);
  for (int v = 0; v < in.mesh.num_vertices(); ++v) {
    if (in.mesh.is_boundary_vertex(v)) {
      CHECK(std::isnan(k1->values[v]));
      CHECK(valid->values[v] == 0);
    } else {
      CHECK(k1->values[v] == doctest::Approx(2.0).epsilon(0.02));
      CHECK(valid->values[v] == 1);
    }
  }
  fs::remove_all(dir);
}

TEST_CASE("kappa curvature: errors") {
  const fs::path dir = temp_folder("kappa_curvature_cli_e");
  auto r = run_kappa("curvature \"" + (dir / "missing.obj").string() + "\"");
  CHECK(r.code != 0);
  CHECK(r.out.find("missing.obj") != std::string::npos);
  CHECK(r.out.find("error") != std::string::npos);
  const std::string mesh = (dir / "s.obj").string();
  REQUIRE(run_kappa("gen sphere -o \"" + mesh + "\"").code == 0);
  r = run_kappa("curvature \"" + mesh + "\" -o \"" + (dir / "f.obj").string() + "\"");
  CHECK(r.code != 0);
  CHECK(r.out.find(".ply") != std::string::npos);
  r = run_kappa("curvature \"" + mesh + "\" --method nonsense");
  CHECK(r.code != 0);
  fs::remove_all(dir);
}

TEST_CASE("every run reports the target estimate and names its method") {
  const fs::path dir = temp_folder("kappa_curvature_cli_run");
  auto write = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    FILE* f = std::fopen(p.c_str(), "w");
    REQUIRE(f);
    std::fputs(text.c_str(), f);
    std::fclose(f);
    return p;
  };
  const std::string history = (dir / "h.json").string();
  const std::string recipe = write(
      "r.json", R"({"mesh": {"generate": "cylinder", "segments": 20, "rings": 11}, "class": "minimal",
                   "stop": {"max_iterations": 2}, "estimate": {"quantity": "H"},
                   "output": {"history": ")" + history + R"("}})");
  auto r = run_kappa("run \"" + recipe + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.out);
  // 220 vertices of triangles: below kTargetEstimateJetMinVertices, so the shape operator.
  const std::string line = "target estimated by the shape operator (cubic calibration): H initial ";
  const auto at = r.out.find(line);
  REQUIRE_MESSAGE(at != std::string::npos, r.out);
  // The input is the unit cylinder: mean |H| = 1/2 up to the estimator's error.
  const double initial = std::stod(r.out.substr(at + line.size()));
  CHECK(initial == doctest::Approx(0.5).epsilon(0.03));
  FILE* f = std::fopen(history.c_str(), "r");
  REQUIRE(f);
  std::string text;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), f)) > 0) text.append(buf.data(), n);
  std::fclose(f);
  CHECK(text.find("\"paraboloid\"") != std::string::npos);
  CHECK(text.find("\"quantity\": \"H\"") != std::string::npos);
  CHECK(text.find("\"method\": \"the shape operator (cubic calibration)\"") != std::string::npos);
  // The summary line ends with the medians; no warning where the estimate fell.
  CHECK(r.out.find(" (median ", at) != std::string::npos);
  CHECK(r.out.find("warning:") == std::string::npos);

  // Measured by |K|, the catenoid is further from K = 0 than the cylinder: the converged
  // run says so in one line.
  const std::string by_k = write(
      "k.json", R"({"mesh": {"generate": "cylinder", "segments": 20, "rings": 11}, "class": "minimal",
                   "estimate": {"quantity": "K"}})");
  r = run_kappa("run \"" + by_k + "\"");
  REQUIRE_MESSAGE(r.code == 0, r.out);
  CHECK_MESSAGE(r.out.find("warning: K by the shape operator (cubic calibration) rose in the median and the "
                           "area-weighted mean") != std::string::npos,
                r.out);

  // Unknown quantities and missing parameters are recipe errors before the run.
  const std::string bad = write("bad.json", R"({"mesh": {"generate": "cylinder"}, "class": "minimal",
                                               "estimate": {"quantity": "curliness"}})");
  r = run_kappa("run \"" + bad + "\"");
  CHECK(r.code != 0);
  CHECK(r.out.find("curliness") != std::string::npos);
  const std::string bad2 = write("bad2.json", R"({"mesh": {"generate": "cylinder"}, "class": "minimal",
                                                "estimate": {"quantity": "H-c", "parameter_from": "c_target"}})");
  r = run_kappa("run \"" + bad2 + "\"");
  CHECK(r.code != 0);
  CHECK(r.out.find("parameter_from") != std::string::npos);
  fs::remove_all(dir);
}
