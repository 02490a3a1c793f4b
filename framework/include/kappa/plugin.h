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

#define KAPPA_PLUGIN_ABI_VERSION 3u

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

  // Loads one library and registers it, all or nothing (Registry::begin_plugin); throws
  // PluginError naming the file and quoting dlerror(), or naming the ABI mismatch, the
  // register function's exception or the duplicate name. After a throw the library is
  // closed and the registry is as it was.
  const LoadedPlugin& load(const std::string& path, Registry& registry);
  // Loads every libkappa_*.so in the folders of the search path (first occurrence of a
  // plugin file name wins, also over a file loaded before by load()). Returns the number
  // loaded.
  int load_all(const std::vector<std::string>& search_path, Registry& registry);
  const std::vector<LoadedPlugin>& plugins() const { return plugins_; }

  // --plugin-dir entries, then KAPPA_PLUGIN_PATH (colon separated), then the plugin
  // folder relative to the kappa library itself (lib/kappa/plugins beside lib/libkappa.so,
  // build tree and install tree alike, whatever program loaded it: bin/kappa or the
  // Python module), then the one relative to the running executable if that differs.
  static std::vector<std::string> search_path(const std::vector<std::string>& plugin_dirs);

 private:
  bool loaded_file_name(const std::string& file_name) const;
  std::vector<void*> handles_;
  std::vector<LoadedPlugin> plugins_;
};

// The plugins of one program run (a CLI command, a Python call). The loader outlives the
// registry (declared first), so factories and terms from plugin code are gone before the
// libraries are closed.
struct KAPPA_API PluginSet {
  PluginLoader loader;
  Registry registry;
  // Loads `first` (a plugin file, if not empty; e.g. `kappa plugins --check LIB`), then
  // every plugin of search_path(plugin_dirs) (a file of the same name as `first` is
  // skipped). Throws PluginError for an entry of plugin_dirs that is not a folder and
  // when no plugin is found; `option` names where plugin_dirs came from in those messages
  // ("--plugin-dir", "plugin_dirs").
  void load(const std::vector<std::string>& plugin_dirs, const std::string& option = "--plugin-dir",
            const std::string& first = "");
};

}  // namespace kappa
