// kappa plugins: every loaded plugin, term and class with its parameters and defaults.
#include "commands.h"
#include "session.h"

#include <CLI/CLI.hpp>

#include <cstdio>

namespace kappa::cli {

void add_plugins(CLI::App& app, GlobalOptions& g) {
  auto json_out = std::make_shared<bool>(false);
  auto* c = app.add_subcommand("plugins", "list plugins, terms and surface classes with parameters");
  c->add_flag("--json", *json_out, "machine-readable output");
  c->final_callback([json_out, &g] {
    Session s;
    s.load(g.plugin_dirs);
    if (*json_out) {
      nlohmann::json j;
      for (const auto& p : s.loader.plugins()) j["plugins"].push_back({{"name", p.name}, {"version", p.version}, {"path", p.path}});
      j["terms"] = s.registry.terms_json();
      j["classes"] = s.registry.classes_json();
      std::printf("%s\n", j.dump(2).c_str());
      return;
    }
    std::printf("plugins:\n");
    for (const auto& p : s.loader.plugins()) std::printf("  %-12s %-8s %s\n", p.name.c_str(), p.version.c_str(), p.path.c_str());
    std::printf("\nsurface classes (kappa optimize MESH --class NAME [--param KEY=VALUE]):\n");
    for (const auto& [n, c] : s.registry.classes()) {
      std::printf("  %-26s %s\n", n.c_str(), c.summary.c_str());
      for (const auto& ps : c.params)
        std::printf("      --param %s=%s  %s\n", ps.name.c_str(), ps.default_value.dump().c_str(), ps.help.c_str());
      std::string terms;
      for (const auto& t : c.recipe.value("terms", nlohmann::json::array()))
        terms += (terms.empty() ? "" : ", ") + t.value("term", std::string("?"));
      std::printf("      terms: %s\n", terms.c_str());
    }
    std::printf("\nterms:\n");
    for (const auto& [n, t] : s.registry.terms()) {
      std::printf("  %-26s [%s, plugin %s] %s\n", n.c_str(), to_string(t.row_class), t.plugin.c_str(), t.summary.c_str());
      for (const auto& ps : t.params)
        std::printf("      %s = %s  %s\n", ps.name.c_str(), ps.default_value.dump().c_str(), ps.help.c_str());
    }
  });
}

}  // namespace kappa::cli
