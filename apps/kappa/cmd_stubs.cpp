// Commands whose back ends are being merged.
#include "commands.h"

namespace kappa::cli {
void add_bench(CLI::App&, GlobalOptions&) {}
}  // namespace kappa::cli
