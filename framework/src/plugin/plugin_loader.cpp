#include <kappa/error.h>
#include <kappa/plugin.h>

#include <dlfcn.h>
#include <fmt/format.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <unistd.h>

namespace fs = std::filesystem;

namespace kappa {

PluginLoader::PluginLoader() = default;

PluginLoader::~PluginLoader() {
  for (auto it = handles_.rbegin(); it != handles_.rend(); ++it) dlclose(*it);
}

const LoadedPlugin& PluginLoader::load(const std::string& path, Registry& registry) {
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* e = dlerror();
    throw PluginError(fmt::format("cannot load plugin '{}': {}", path, e ? e : "unknown error"));
  }
  struct Closer {
    void* h;
    ~Closer() { if (h) dlclose(h); }
  } guard{handle};
  using Entry = const kappa_plugin_descriptor* (*)();
  dlerror();
  auto entry = reinterpret_cast<Entry>(dlsym(handle, "kappa_plugin_entry"));
  if (!entry) {
    const char* e = dlerror();
    throw PluginError(fmt::format("'{}' is not a kappa plugin: no kappa_plugin_entry ({})", path,
                                  e ? e : "symbol is null"));
  }
  const kappa_plugin_descriptor* d = entry();
  if (!d) throw PluginError(fmt::format("plugin '{}' returned no descriptor", path));
  if (d->abi_version != KAPPA_PLUGIN_ABI_VERSION)
    throw PluginError(fmt::format("plugin '{}' was built for plugin ABI {}, this kappa has ABI {}; rebuild it",
                                  path, d->abi_version, KAPPA_PLUGIN_ABI_VERSION));
  if (!d->name || !d->register_plugin)
    throw PluginError(fmt::format("plugin '{}' has an incomplete descriptor", path));
  for (const auto& p : plugins_)
    if (p.name == d->name)
      throw PluginError(fmt::format("plugin '{}' from '{}' is already loaded from '{}'", d->name, path, p.path));
  // All or nothing: the staged entries (whose factories are code of this library) are
  // committed only if the register function returns and every name is free, and are
  // destroyed before `guard` closes the library. The plugin's own exception is destroyed
  // at the end of its handler, also before the library is closed.
  registry.begin_plugin(d->name);
  try {
    d->register_plugin(&registry);
  } catch (const std::exception& e) {
    registry.discard_plugin();
    throw PluginError(fmt::format("plugin '{}' failed to register: {}", path, e.what()));
  } catch (...) {
    registry.discard_plugin();
    throw PluginError(fmt::format("plugin '{}' failed to register: it threw a non-standard exception", path));
  }
  try {
    registry.commit_plugin();
  } catch (const PluginError& e) {
    throw PluginError(fmt::format("plugin '{}' failed to register: {}", path, e.what()));
  }
  guard.h = nullptr;
  handles_.push_back(handle);
  plugins_.push_back({d->name, d->version ? d->version : "", path});
  return plugins_.back();
}

bool PluginLoader::loaded_file_name(const std::string& file_name) const {
  return std::any_of(plugins_.begin(), plugins_.end(),
                     [&](const LoadedPlugin& p) { return fs::path(p.path).filename() == file_name; });
}

int PluginLoader::load_all(const std::vector<std::string>& search_path, Registry& registry) {
  std::set<std::string> seen;
  int count = 0;
  for (const auto& dir : search_path) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) continue;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir, ec)) {
      const auto name = e.path().filename().string();
      if (e.is_regular_file() && name.rfind("libkappa_", 0) == 0 && e.path().extension() == ".so")
        files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      if (!seen.insert(f.filename().string()).second || loaded_file_name(f.filename().string())) continue;
      load(f.string(), registry);
      ++count;
    }
  }
  return count;
}

std::vector<std::string> PluginLoader::search_path(const std::vector<std::string>& plugin_dirs) {
  std::vector<std::string> path = plugin_dirs;
  if (const char* env = std::getenv("KAPPA_PLUGIN_PATH")) {
    std::string s = env;
    size_t start = 0;
    while (start <= s.size()) {
      size_t end = s.find(':', start);
      if (end == std::string::npos) end = s.size();
      if (end > start) path.push_back(s.substr(start, end - start));
      start = end + 1;
    }
  }
  // The library's own file, found through the address of this function.
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&PluginLoader::search_path), &info) && info.dli_fname) {
    std::error_code ec;
    const fs::path lib = fs::weakly_canonical(info.dli_fname, ec);
    if (!ec) path.push_back((lib.parent_path() / KAPPA_PLUGIN_RELATIVE_TO_LIB).lexically_normal().string());
  }
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::string beside_exe = (exe.parent_path() / KAPPA_PLUGIN_RELATIVE_TO_BIN).lexically_normal().string();
    if (std::find(path.begin(), path.end(), beside_exe) == path.end()) path.push_back(beside_exe);
  }
  return path;
}

void PluginSet::load(const std::vector<std::string>& plugin_dirs, const std::string& option, const std::string& first) {
  for (const auto& d : plugin_dirs) {
    std::error_code ec;
    if (!fs::is_directory(d, ec)) throw PluginError(option + " '" + d + "' is not a folder");
  }
  const auto path = PluginLoader::search_path(plugin_dirs);
  if (!first.empty()) loader.load(first, registry);
  if (loader.load_all(path, registry) == 0 && first.empty()) {
    std::string s;
    for (const auto& p : path) s += (s.empty() ? "" : ", ") + p;
    throw PluginError("no kappa plugins found (searched: " + s + "); set KAPPA_PLUGIN_PATH or " + option);
  }
}

}  // namespace kappa
