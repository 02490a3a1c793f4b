// kappa bench: benchmarks (not tests); see docs/benchmarks.md.
#include "commands.h"

namespace kappa::cli {
void add_bench_minimal(CLI::App& bench, GlobalOptions& g);

void add_bench(CLI::App& app, GlobalOptions& g) {
  auto* bench = app.add_subcommand("bench", "benchmarks: per-phase times, factor sizes, solver comparison");
  bench->require_subcommand(1);
  add_bench_minimal(*bench, g);
}
}  // namespace kappa::cli
