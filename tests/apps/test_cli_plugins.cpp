// `kappa plugins` with bad plugins (tests/plugins/fixtures): one line naming the file and
// the problem, exit 2, no crash; `kappa plugins --check LIB` on a good and a bad plugin.
#include <doctest/doctest.h>

#include "cli.h"

#include <kappa/plugin.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <string>

using kappa::test::TempDir;
using kappa::test::count_lines;

namespace {
std::string fixture_dir(const std::string& name) { return std::string(KAPPA_FIXTURE_PLUGIN_DIR) + "/" + name; }
std::string fixture(const std::string& name) { return fixture_dir(name) + "/libkappa_fixture_" + name + ".so"; }
}  // namespace

TEST_CASE("a bad plugin gives one line naming its file and the problem, exit 2") {
  TempDir d;
  // The fixture bad_abi declares KAPPA_PLUGIN_ABI_VERSION + 41.
  const std::string bad_abi = fmt::format("was built for plugin ABI {}, this kappa has ABI {}; rebuild it",
                                          KAPPA_PLUGIN_ABI_VERSION + 41, KAPPA_PLUGIN_ABI_VERSION);
  const std::pair<const char*, std::string> cases[] = {
      {"throws", "failed to register: the second term cannot be built"},
      {"duplicate", "failed to register: term 'fixture_duplicate' is registered twice"},
      {"bad_abi", bad_abi},
      {"no_entry", "is not a kappa plugin: no kappa_plugin_entry"}};
  for (const auto& [name, problem] : cases) {
    CAPTURE(name);
    const auto r = kappa::test::kappa("--plugin-dir '" + fixture_dir(name) + "' plugins", d);
    CAPTURE(r.err);
    CHECK(r.status == 2);  // was 139 (a segmentation fault) for "throws" before staged registration
    CHECK(r.out.empty());
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.find("libkappa_fixture_" + std::string(name) + ".so") != std::string::npos);
    CHECK(r.err.find(problem) != std::string::npos);
  }
}

TEST_CASE("kappa plugins --check: PASS for every term of a shipped plugin") {
  TempDir d;
  const auto r = kappa::test::kappa(std::string("plugins --check '") + KAPPA_TEST_PLUGIN_DIR + "/libkappa_normals.so'", d);
  CAPTURE(r.out);
  CAPTURE(r.err);
  CHECK(r.status == 0);
  CHECK(r.out.find("of plugin normals") != std::string::npos);
  CHECK(r.out.find("face_normals") != std::string::npos);
  CHECK(r.out.find("FAIL") == std::string::npos);
  CHECK(r.out.find("PASS") != std::string::npos);
}

TEST_CASE("kappa plugins --check: FAIL with the measured error for a wrong gradient, exit 1") {
  TempDir d;
  const auto r = kappa::test::kappa("plugins --check '" + fixture("wrong_gradient") + "'", d);
  CAPTURE(r.out);
  CAPTURE(r.err);
  CHECK(r.status == 1);
  CHECK(r.out.find("checking the 2 terms of plugin fixture_wrong_gradient") != std::string::npos);
  const auto line = [&r](const std::string& term) {
    const auto at = r.out.find("  " + term + " ");
    return at == std::string::npos ? std::string() : r.out.substr(at, r.out.find('\n', at) - at);
  };
  CHECK(line("fixture_square_height").find("PASS") != std::string::npos);
  CHECK(line("fixture_wrong_gradient").find("FAIL  bump_triangles: gradient error") != std::string::npos);
  CHECK(line("fixture_wrong_gradient").find(">= 1e-06") != std::string::npos);
}

TEST_CASE("kappa plugins --check: a missing file is one line, exit 2") {
  TempDir d;
  const auto r = kappa::test::kappa("plugins --check nowhere/libkappa_none.so", d);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find("nowhere/libkappa_none.so") != std::string::npos);
}

TEST_CASE("kappa plugins --check LIB --json: the verdicts as JSON, the exit status as without --json") {
  TempDir d;
  const auto good = kappa::test::kappa(std::string("plugins --check '") + KAPPA_TEST_PLUGIN_DIR +
                                           "/libkappa_normals.so' --json", d);
  CAPTURE(good.out);
  CAPTURE(good.err);
  CHECK(good.status == 0);
  const auto g = nlohmann::json::parse(good.out);  // stdout is the document alone
  CHECK(g["plugin"] == "normals");
  CHECK(g["passed"] == true);
  CHECK(g["meshes"].size() == 4);
  REQUIRE(!g["terms"].empty());
  bool face_normals = false;
  for (const auto& t : g["terms"]) {
    CAPTURE(t.dump());
    CHECK(t["verdict"] == "PASS");
    CHECK(t["passed"] == true);
    CHECK(!t["meshes"].empty());
    CHECK(t["checks"].size() >= 2);
    CHECK(t["worst_gradient_error"].get<double>() < 1e-6);
    CHECK(t["failures"].empty());
    if (t["name"] == "face_normals") face_normals = true;
  }
  CHECK(face_normals);

  const auto bad = kappa::test::kappa("plugins --check '" + fixture("wrong_gradient") + "' --json", d);
  CAPTURE(bad.out);
  CHECK(bad.status == 1);
  const auto b = nlohmann::json::parse(bad.out);
  CHECK(b["plugin"] == "fixture_wrong_gradient");
  CHECK(b["passed"] == false);
  REQUIRE(b["terms"].size() == 2);
  std::map<std::string, nlohmann::json> by_name;
  for (const auto& t : b["terms"]) by_name[t["name"].get<std::string>()] = t;
  const auto& ok = by_name["fixture_square_height"];
  CHECK(ok["verdict"] == "PASS");
  const auto& wrong = by_name["fixture_wrong_gradient"];
  CHECK(wrong["verdict"] == "FAIL");
  CHECK(wrong["passed"] == false);
  CHECK(wrong["worst_gradient_error"].get<double>() >= 1e-6);
  CHECK(wrong["errors"]["gradient"] == wrong["worst_gradient_error"]);
  REQUIRE(!wrong["failures"].empty());
  CHECK(wrong["failures"][0]["mesh"] == "bump_triangles");
  CHECK(wrong["failures"][0]["failed"].get<std::string>().find("gradient error") != std::string::npos);
  CHECK(std::find(wrong["checks"].begin(), wrong["checks"].end(), "gradient") != wrong["checks"].end());
  CHECK(std::find(wrong["meshes"].begin(), wrong["meshes"].end(), "bump_triangles") != wrong["meshes"].end());
}
