// kappa: discrete surfaces under curvature constraints. `kappa --help` lists commands.
#include "commands.h"

#include <kappa/error.h>
#include <kappa/version.h>

#include <CLI/CLI.hpp>

#include <cstdio>

int main(int argc, char** argv) {
  using namespace kappa::cli;
  CLI::App app{"kappa: discrete surfaces under curvature constraints (guided projection)", "kappa"};
  app.set_version_flag("--version", std::string("kappa ") + kappa::version());
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the subcommand
  GlobalOptions g;
  app.add_option("--plugin-dir", g.plugin_dirs, "extra folder to load plugins from (repeatable)")->type_name("DIR");
  app.add_flag("--verbose", g.verbose, "one line per iteration on stderr");
  add_demo(app, g);
  add_gen(app, g);
  add_optimize(app, g);
  add_run(app, g);
  add_plugins(app, g);
  add_bench(app, g);
  add_curvature(app, g);
  add_render(app, g);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::RuntimeError& e) {
    return e.get_exit_code();
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "kappa: error: %s (see kappa --help)\n", e.what());
    return 2;
  } catch (const kappa::Error& e) {
    std::fprintf(stderr, "kappa: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "kappa: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
