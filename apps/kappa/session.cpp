#include "session.h"

#include <kappa/error.h>
#include <kappa/recipe.h>

#include <fmt/format.h>

#include <filesystem>
#include <system_error>

namespace kappa::cli {

void Session::load(const std::vector<std::string>& plugin_dirs) {
  for (const auto& d : plugin_dirs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(d, ec)) throw PluginError("--plugin-dir '" + d + "' is not a folder");
  }
  const auto path = PluginLoader::search_path(plugin_dirs);
  if (loader.load_all(path, registry) == 0) {
    std::string s;
    for (const auto& p : path) s += (s.empty() ? "" : ", ") + p;
    throw PluginError("no kappa plugins found (searched: " + s + "); set KAPPA_PLUGIN_PATH or --plugin-dir");
  }
}

std::pair<std::string, nlohmann::json> parse_param(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0)
    throw RecipeError("--param '" + s + "' must be KEY=VALUE");
  const std::string key = s.substr(0, eq), value = s.substr(eq + 1);
  // A value nested deeper than a recipe may be is refused while parsing (copies recurse).
  const auto depth_limit = [&s](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxRecipeDepth)
      throw RecipeError(fmt::format("'{}': the value is nested more than {} levels deep", s, kMaxRecipeDepth));
    return true;
  };
  nlohmann::json v = nlohmann::json::parse(value, depth_limit, false);
  if (v.is_discarded()) v = value;
  return {key, v};
}

}  // namespace kappa::cli
