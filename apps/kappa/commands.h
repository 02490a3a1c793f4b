#pragma once
// Subcommands of the kappa CLI. Each returns the process exit code; errors are thrown
// as kappa::Error and turned into one line by main().
#include <kappa/optimizer.h>
#include <kappa/plugin.h>
#include <kappa/recipe.h>
#include <kappa/registry.h>

#include <CLI/CLI.hpp>

#include <string>
#include <vector>

namespace kappa::cli {

// Plugins loaded for one command. The loader outlives the registry (declared first),
// so factories and terms from plugin code are gone before the libraries are closed.
struct Session {
  PluginLoader loader;
  Registry registry;
  void load(const std::vector<std::string>& plugin_dirs);
};

struct GlobalOptions {
  std::vector<std::string> plugin_dirs;
  bool verbose = false;
};

struct RunSettings {
  bool verbose = false;
  bool strict = false;  // exit 3 when the run did not converge
};

// Runs a job: progress, outputs (atomically), final statement. Returns the exit code.
int run_job(Job& job, const RunSettings& settings);

void add_optimize(CLI::App& app, GlobalOptions& g);
void add_run(CLI::App& app, GlobalOptions& g);
void add_plugins(CLI::App& app, GlobalOptions& g);
void add_demo(CLI::App& app, GlobalOptions& g);
void add_gen(CLI::App& app, GlobalOptions& g);
void add_bench(CLI::App& app, GlobalOptions& g);
void add_curvature(CLI::App& app, GlobalOptions& g);
void add_render(CLI::App& app, GlobalOptions& g);

// "KEY=VALUE" -> (KEY, VALUE parsed as JSON if it is valid JSON, else as a string).
std::pair<std::string, nlohmann::json> parse_param(const std::string& s);

}  // namespace kappa::cli
