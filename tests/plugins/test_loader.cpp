// Plugin loading: ABI check before anything is called, errors naming the file, and
// registration all or nothing (the fixtures are in tests/plugins/fixtures).
#include <doctest/doctest.h>

#include <kappa/error.h>
#include <kappa/plugin.h>

#include <filesystem>
#include <string>

using namespace kappa;

namespace {
std::string load_error(const std::string& path) {
  PluginLoader loader;
  Registry registry;
  try {
    loader.load(path, registry);
  } catch (const PluginError& e) {
    return e.what();
  }
  return "";
}

std::string fixture(const std::string& name) {
  return std::string(KAPPA_FIXTURE_PLUGIN_DIR) + "/" + name + "/libkappa_fixture_" + name + ".so";
}

class Nothing final : public Term {
 public:
  void declare_rows(RowSetup&) override {}
};
TermInfo nothing_term(const std::string& name) {
  return {name, RowClass::hard, "", {}, [](const nlohmann::json&) { return std::make_unique<Nothing>(); }};
}
}  // namespace

TEST_CASE("a missing plugin file is named, with dlerror's text") {
  const auto e = load_error("/nonexistent/libkappa_nothing.so");
  CHECK(e.find("/nonexistent/libkappa_nothing.so") != std::string::npos);
  CHECK(e.find("No such file") != std::string::npos);
}

TEST_CASE("a library without the entry point is not a plugin") {
  const auto e = load_error(KAPPA_FRAMEWORK_LIBRARY);
  CHECK(e.find("not a kappa plugin") != std::string::npos);
  CHECK(e.find(KAPPA_FRAMEWORK_LIBRARY) != std::string::npos);
}

TEST_CASE("a plugin of another ABI version is refused before it is called") {
  const auto e = load_error(fixture("bad_abi"));  // its register function aborts
  CHECK(e.find("ABI " + std::to_string(KAPPA_PLUGIN_ABI_VERSION + 41)) != std::string::npos);  // bad_abi.cpp
  CHECK(e.find("rebuild") != std::string::npos);
}

TEST_CASE("the same plugin loaded twice, and duplicate names, are rejected") {
  PluginLoader loader;
  Registry registry;
  const std::string path = std::string(KAPPA_TEST_PLUGIN_DIR) + "/libkappa_normals.so";
  loader.load(path, registry);
  CHECK(registry.find_term("face_normals") != nullptr);
  CHECK_THROWS_WITH_AS(loader.load(path, registry), doctest::Contains("already loaded"), PluginError);
  Registry other;
  other.add_term({"x", RowClass::hard, "", {}, [](const nlohmann::json&) { return std::unique_ptr<Term>(); }});
  CHECK_THROWS_WITH_AS(
      other.add_term({"x", RowClass::hard, "", {}, [](const nlohmann::json&) { return std::unique_ptr<Term>(); }}),
      doctest::Contains("registered twice"), PluginError);
}

TEST_CASE("the search path: --plugin-dir, then KAPPA_PLUGIN_PATH, then beside the library (and the executable)") {
  setenv("KAPPA_PLUGIN_PATH", "/a:/b", 1);
  const auto p = PluginLoader::search_path({"/first"});
  unsetenv("KAPPA_PLUGIN_PATH");
  REQUIRE(p.size() == 4);
  CHECK(p[0] == "/first");
  CHECK(p[1] == "/a");
  CHECK(p[2] == "/b");
  CHECK(p[3].find("lib/kappa/plugins") != std::string::npos);
  // Beside libkappa.so (here the executable's folder gives the same one, listed once).
  const auto beside_library = std::filesystem::weakly_canonical(KAPPA_FRAMEWORK_LIBRARY).parent_path() / "kappa/plugins";
  CHECK(p[3] == beside_library.lexically_normal().string());
}

TEST_CASE("a plugin that throws after registering a term leaves nothing behind") {
  // Before registration was staged, the registry kept the first term's factory after the
  // library was closed, and destroying it crashed (exit 139 of `kappa plugins`).
  PluginLoader loader;
  Registry registry;
  registry.add_term(nothing_term("before"));
  CHECK_THROWS_WITH_AS(loader.load(fixture("throws"), registry),
                       doctest::Contains("libkappa_fixture_throws.so' failed to register: the second term cannot be built"),
                       PluginError);
  CHECK(registry.find_term("fixture_throws_first") == nullptr);
  CHECK(registry.term_names() == std::vector<std::string>{"before"});
  CHECK(loader.plugins().empty());
}

TEST_CASE("a plugin that registers a taken name is refused even if it catches the error") {
  PluginLoader loader;
  Registry registry;
  CHECK_THROWS_WITH_AS(loader.load(fixture("duplicate"), registry),
                       doctest::Contains("term 'fixture_duplicate' is registered twice"), PluginError);
  CHECK(registry.terms().empty());
  CHECK(loader.plugins().empty());
}

TEST_CASE("a plugin without the entry point is named") {
  const auto e = load_error(fixture("no_entry"));
  CHECK(e.find("libkappa_fixture_no_entry.so' is not a kappa plugin") != std::string::npos);
}

TEST_CASE("staged registration: commit moves entries in, a taken name discards them all") {
  Registry registry;
  registry.begin_plugin("first");
  registry.add_term(nothing_term("a"));
  CHECK(registry.find_term("a") == nullptr);  // staged, not yet visible
  registry.commit_plugin();
  REQUIRE(registry.find_term("a") != nullptr);
  CHECK(registry.find_term("a")->plugin == "first");

  registry.begin_plugin("second");
  registry.add_term(nothing_term("b"));
  registry.add_class({"c", "", {}, {}});
  CHECK_THROWS_WITH_AS(registry.add_term(nothing_term("a")),
                       doctest::Contains("term 'a' is registered twice (by plugin 'first' and by plugin 'second')"),
                       PluginError);
  CHECK_THROWS_WITH_AS(registry.commit_plugin(), doctest::Contains("term 'a' is registered twice"), PluginError);
  CHECK(registry.term_names() == std::vector<std::string>{"a"});
  CHECK(registry.classes().empty());

  registry.begin_plugin("third");
  registry.add_term(nothing_term("b"));
  registry.discard_plugin();
  CHECK(registry.find_term("b") == nullptr);
}
