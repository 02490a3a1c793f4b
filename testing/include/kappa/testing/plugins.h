#pragma once
// Test kit (kappa::testing): the plugins a test executable sees, loaded once, and helpers
// to run jobs. kappa_add_plugin(... TESTS ...) and kappa_add_test (cmake/KappaPlugin.cmake)
// define KAPPA_TEST_PLUGIN_DIRS, the folders to load, separated by ':': in kappa's build
// its plugin folder; out of tree the plugin's own build folder, then the installed
// plugins (whose terms, such as fixed_boundary, a class usually needs).
#include <kappa/error.h>
#include <kappa/plugin.h>
#include <kappa/recipe.h>
#include <kappa/testing/shared_data.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#ifndef KAPPA_TEST_PLUGIN_DIRS
#error "KAPPA_TEST_PLUGIN_DIRS is not defined: build the test with kappa_add_test or kappa_add_plugin(... TESTS ...)"
#endif

namespace kappa::test {

// KAPPA_TEST_PLUGIN_DIRS split at ':'.
inline std::vector<std::string> plugin_dirs() {
  std::vector<std::string> dirs;
  std::stringstream in(KAPPA_TEST_PLUGIN_DIRS);
  for (std::string d; std::getline(in, d, ':');)
    if (!d.empty()) dirs.push_back(d);
  return dirs;
}

struct Plugins {
  PluginLoader loader;  // outlives the registry
  Registry registry;
  Plugins() { loader.load_all(plugin_dirs(), registry); }
};

inline Plugins& plugins() {
  static Plugins p;
  return p;
}

inline Job job(const nlohmann::json& recipe) { return make_job(recipe, plugins().registry, "."); }

}  // namespace kappa::test
