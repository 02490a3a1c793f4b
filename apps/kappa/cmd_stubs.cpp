// Commands whose back ends are being merged.
#include "commands.h"

namespace kappa::cli {}  // namespace kappa::cli
