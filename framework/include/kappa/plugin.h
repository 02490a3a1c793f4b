#pragma once
// The plugin ABI. A plugin is a shared library exporting exactly one C function
//
//   extern "C" const kappa_plugin_descriptor* kappa_plugin_entry();
//
// returning a descriptor whose abi_version must equal KAPPA_PLUGIN_ABI_VERSION; the
// loader checks it before calling anything else. Use KAPPA_PLUGIN(name, version, fn).
#include <kappa/export.h>
#include <kappa/registry.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#define KAPPA_PLUGIN_ABI_VERSION 1u

extern "C" {
struct kappa_plugin_descriptor {
  std::uint32_t abi_version;
  const char* name;
  const char* version;
  void (*register_plugin)(kappa::Registry* registry);
};
}

#define KAPPA_PLUGIN(plugin_name, plugin_version, register_function)                      \
  extern "C" __attribute__((visibility("default"))) const kappa_plugin_descriptor*        \
  kappa_plugin_entry() {                                                                  \
    static const kappa_plugin_descriptor descriptor{KAPPA_PLUGIN_ABI_VERSION, plugin_name, \
                                                    plugin_version, register_function};  \
    return &descriptor;                                                                   \
  }

namespace kappa {

struct KAPPA_API LoadedPlugin {
  std::string name, version, path;
};

// Owns the dlopen handles (closed on destruction, after the registry's terms are gone).
class KAPPA_API PluginLoader {
 public:
  PluginLoader();
  ~PluginLoader();
  PluginLoader(const PluginLoader&) = delete;
  PluginLoader& operator=(const PluginLoader&) = delete;

  // Loads one library and registers it; throws PluginError naming the file and quoting
  // dlerror(), or naming the ABI mismatch.
  const LoadedPlugin& load(const std::string& path, Registry& registry);
  // Loads every lib*.so in the folders of the search path (first occurrence of a
  // plugin file name wins). Returns the number loaded.
  int load_all(const std::vector<std::string>& search_path, Registry& registry);
  const std::vector<LoadedPlugin>& plugins() const { return plugins_; }

  // --plugin-dir entries, then KAPPA_PLUGIN_PATH (colon separated), then the plugin
  // folder relative to the running executable (build tree and install tree alike).
  static std::vector<std::string> search_path(const std::vector<std::string>& plugin_dirs);

 private:
  std::vector<void*> handles_;
  std::vector<LoadedPlugin> plugins_;
};

}  // namespace kappa
