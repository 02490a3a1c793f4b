#pragma once
// The plugins of this build, loaded once per test executable, and helpers to run jobs.
#include <kappa/error.h>
#include <kappa/plugin.h>
#include <kappa/recipe.h>

#include <filesystem>
#include <string>

namespace kappa::test {

struct Plugins {
  PluginLoader loader;  // outlives the registry
  Registry registry;
  Plugins() { loader.load_all({KAPPA_TEST_PLUGIN_DIR}, registry); }
};

inline Plugins& plugins() {
  static Plugins p;
  return p;
}

inline Job job(const nlohmann::json& recipe) { return make_job(recipe, plugins().registry, "."); }

inline std::string shared_data(const std::string& relative) {
  return std::string(KAPPA_SHARED_DATA_DIR) + "/" + relative;
}
inline bool have_shared_data(const std::string& relative) {
  return std::filesystem::exists(shared_data(relative));
}

}  // namespace kappa::test
