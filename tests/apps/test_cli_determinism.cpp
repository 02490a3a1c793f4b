// Issue 13 item 8: the same input, recipe and thread count give byte-identical outputs.
// The mesh and fields files are compared byte for byte; the history JSON is compared with
// what measures the machine rather than the run removed: every "time" object, "seconds",
// "setup_seconds", the solver's "memory_budget_mib" (80% of the memory available at the
// start) and its "reason" (which quotes that budget); and the recipe's output names. Across thread counts (1 and 2) the
// positions are compared too (docs/numerics.md, "Determinism").
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli.h"

#include <algorithm>
#include <string>

using namespace kappa;
using test::TempDir;

namespace {

// The history without the fields that measure the machine (see the file comment).
nlohmann::json without_timings(nlohmann::json h) {
  h["recipe"].erase("output");  // the output file names differ by design
  std::vector<nlohmann::json*> stack{&h};
  while (!stack.empty()) {
    nlohmann::json* j = stack.back();
    stack.pop_back();
    if (j->is_object()) {
      for (const char* k : {"time", "seconds", "setup_seconds", "memory_budget_mib"}) j->erase(k);
      if (j->contains("factor_estimate_mib")) j->erase("reason");  // the solver object
    }
    if (j->is_structured())
      for (auto& c : *j) stack.push_back(&c);
  }
  return h;
}

// Largest |p - q| over the vertices, relative to the largest |p|.
double relative_difference(const std::string& a, const std::string& b) {
  const auto p = read_mesh(a).mesh.positions(), q = read_mesh(b).mesh.positions();
  REQUIRE(p.size() == q.size());
  double diff = 0, scale = 0;
  for (size_t v = 0; v < p.size(); ++v) {
    diff = std::max(diff, (p[v] - q[v]).norm());
    scale = std::max(scale, p[v].norm());
  }
  return diff / scale;
}

}  // namespace

TEST_CASE("determinism: the same input, recipe and thread count give byte-identical mesh, fields and history") {
  TempDir d;
  // Large enough that the parallel sums (4096 rows a part) have several parts.
  REQUIRE(test::kappa("gen cylinder --segments 48 --rings 25 --perturb 0.03 --seed 5 -o c.obj", d).status == 0);
  // willmore with the direct solver, planar-style pcg (its parallel dot products) on minimal.
  for (const std::string cls : {"minimal --solver pcg", "willmore --iterations 30"}) {
    std::string first_of[3];
    for (int threads : {1, 2}) {
      CAPTURE(cls);
      CAPTURE(threads);
      std::string name[2];
      for (int k = 0; k < 2; ++k) {
        name[k] = fmt::format("{}_{}_{}", cls.substr(0, cls.find(' ')), threads, k);
        const auto r = test::kappa(fmt::format("optimize c.obj --class {0} -o {1}.obj --fields {1}.ply "
                                               "--history {1}.json --quiet",
                                               cls, name[k]),
                                   d, fmt::format("KAPPA_THREADS={}", threads));
        CAPTURE(r.err);
        REQUIRE(r.status == 0);
      }
      first_of[threads] = name[0];
      CHECK(test::read_text(d / (name[0] + ".obj")) == test::read_text(d / (name[1] + ".obj")));
      CHECK(test::read_text(d / (name[0] + ".ply")) == test::read_text(d / (name[1] + ".ply")));
      const auto h0 = without_timings(nlohmann::json::parse(test::read_text(d / (name[0] + ".json"))));
      const auto h1 = without_timings(nlohmann::json::parse(test::read_text(d / (name[1] + ".json"))));
      const bool same = h0 == h1;  // on a difference, the JSON patch between them (not both whole)
      CHECK_MESSAGE(same, nlohmann::json::diff(h0, h1).dump().substr(0, 400));
      CHECK(h0["iterations"].size() > 1);
    }
    // 1 thread against 2 (measured 2026-12-15: docs/numerics.md).
    const double rel = relative_difference(d / (first_of[1] + ".obj"), d / (first_of[2] + ".obj"));
    MESSAGE(cls << ": relative position difference, 1 vs 2 threads: " << rel);
    CHECK(rel <= 1e-10);
  }
}

TEST_CASE("KAPPA_THREADS that is not a thread count is an error, not ignored") {
  test::TempDir d;
  for (const std::string bad : {"abc", "0", "-2", "3x", "100000"}) {
    CAPTURE(bad);
    const auto r = test::kappa("gen disc -o disc.obj", d, "KAPPA_THREADS=" + bad);
    CHECK(r.status == 2);
    CHECK(r.err.find("KAPPA_THREADS") != std::string::npos);
    CHECK(!std::filesystem::exists(d / "disc.obj"));
  }
  CHECK(test::kappa("gen disc -o disc.obj", d, "KAPPA_THREADS=1").status == 0);
}
