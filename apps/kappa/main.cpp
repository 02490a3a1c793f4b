// kappa: discrete surfaces under curvature constraints. `kappa --help` lists commands.
#include "commands.h"
#include "run_job.h"

#include <kappa/error.h>
#include <kappa/version.h>

#include <CLI/CLI.hpp>

#include <tbb/global_control.h>

#include <cstdio>
#include <cstdlib>
#include <memory>

int main(int argc, char** argv) {
  using namespace kappa::cli;
  // KAPPA_THREADS=N bounds the worker threads of this process (TBB); `kappa batch` sets it
  // for its child processes so parallel jobs do not oversubscribe the cores.
  std::unique_ptr<tbb::global_control> thread_limit;
  if (const char* t = std::getenv("KAPPA_THREADS"); t && *t) {
    char* end = nullptr;
    const long n = std::strtol(t, &end, 10);
    if (*end != '\0' || n < 1 || n > 4096) {
      std::fprintf(stderr, "kappa: error: KAPPA_THREADS must be a whole number of threads in [1, 4096], not '%s'\n", t);
      return 2;
    }
    thread_limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                         static_cast<size_t>(n));
  }
  CLI::App app{"kappa: discrete surfaces under curvature constraints (guided projection)", "kappa"};
  app.set_version_flag("--version", std::string("kappa ") + kappa::version());
  app.require_subcommand(1);
  app.fallthrough();  // global options may follow the subcommand
  GlobalOptions g;
  app.add_option("--plugin-dir", g.plugin_dirs, "extra folder to load plugins from (repeatable)")->type_name("DIR");
  app.add_flag("--verbose", g.verbose, "one line per iteration on stderr");
  app.add_flag("--quiet", g.quiet, "no progress lines on stderr (warnings and errors still)");
  add_demo(app, g);
  add_gen(app, g);
  add_optimize(app, g);
  add_run(app, g);
  add_plugins(app, g);
  add_bench(app, g);
  add_curvature(app, g);
  add_render(app, g);
  add_batch(app, g);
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
  } catch (const RunFailure& e) {
    std::fprintf(stderr, "kappa: error: %s\n", e.what());
    return e.status;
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
