#pragma once
// Subcommands of the kappa CLI. Each returns the process exit code; errors are thrown
// as kappa::Error and turned into one line by main().
//
// Kept lean on purpose: CLI11 is only declared here (the files that add options include
// <CLI/CLI.hpp> themselves), plugins, recipes and nlohmann/json come from session.h and
// run_job.h in the files that use them.
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace kappa::cli {

struct GlobalOptions {
  std::vector<std::string> plugin_dirs;
  bool verbose = false;
};

void add_optimize(CLI::App& app, GlobalOptions& g);
void add_run(CLI::App& app, GlobalOptions& g);
void add_plugins(CLI::App& app, GlobalOptions& g);
void add_demo(CLI::App& app, GlobalOptions& g);
void add_gen(CLI::App& app, GlobalOptions& g);
void add_bench(CLI::App& app, GlobalOptions& g);
void add_curvature(CLI::App& app, GlobalOptions& g);
void add_render(CLI::App& app, GlobalOptions& g);

}  // namespace kappa::cli
