#pragma once
// The plugins of one command and the --param parser (session.cpp), for the commands
// that load plugins or take KEY=VALUE parameters.
#include <kappa/plugin.h>
#include <kappa/registry.h>

#include <nlohmann/json.hpp>

#include <string>
#include <utility>
#include <vector>

namespace kappa::cli {

// Plugins loaded for one command. The loader outlives the registry (declared first),
// so factories and terms from plugin code are gone before the libraries are closed.
struct Session {
  PluginLoader loader;
  Registry registry;
  // Loads `first` (a plugin file, if not empty), then the plugins of the search path
  // (a file of the same name as `first` is skipped).
  void load(const std::vector<std::string>& plugin_dirs, const std::string& first = "");
};

// "KEY=VALUE" -> (KEY, VALUE parsed as JSON if it is valid JSON, else as a string).
std::pair<std::string, nlohmann::json> parse_param(const std::string& s);

}  // namespace kappa::cli
