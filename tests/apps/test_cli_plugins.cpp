// `kappa plugins` with bad plugins (tests/plugins/fixtures): one line naming the file and
// the problem, exit 2, no crash; `kappa plugins --check LIB` on a good and a bad plugin.
#include <doctest/doctest.h>

#include "cli.h"

#include <string>

using kappa::test::TempDir;
using kappa::test::count_lines;

namespace {
std::string fixture_dir(const std::string& name) { return std::string(KAPPA_FIXTURE_PLUGIN_DIR) + "/" + name; }
std::string fixture(const std::string& name) { return fixture_dir(name) + "/libkappa_fixture_" + name + ".so"; }
}  // namespace

TEST_CASE("a bad plugin gives one line naming its file and the problem, exit 2") {
  TempDir d;
  const std::pair<const char*, const char*> cases[] = {
      {"throws", "failed to register: the second term cannot be built"},
      {"duplicate", "failed to register: term 'fixture_duplicate' is registered twice"},
      {"bad_abi", "was built for plugin ABI 42, this kappa has ABI 1; rebuild it"},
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
