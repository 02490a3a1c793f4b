// Plugin loading: ABI check before anything is called, errors naming the file.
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
  const auto e = load_error(KAPPA_TEST_BAD_PLUGIN);  // its register function aborts
  CHECK(e.find("ABI 42") != std::string::npos);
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
