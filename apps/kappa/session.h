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

// Plugins loaded for one command (kappa/plugin.h).
using Session = PluginSet;

// "KEY=VALUE" -> (KEY, VALUE parsed as JSON if it is valid JSON, else as a string).
std::pair<std::string, nlohmann::json> parse_param(const std::string& s);

}  // namespace kappa::cli
