// A plugin built for another ABI version: the loader must refuse it before calling it.
#include <kappa/plugin.h>

#include <cstdlib>

namespace {
void register_never(kappa::Registry*) { std::abort(); }
}  // namespace

extern "C" __attribute__((visibility("default"))) const kappa_plugin_descriptor* kappa_plugin_entry() {
  static const kappa_plugin_descriptor d{KAPPA_PLUGIN_ABI_VERSION + 41, "bad_abi", "0", register_never};
  return &d;
}
