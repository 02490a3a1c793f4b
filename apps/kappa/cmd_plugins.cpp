// kappa plugins: every loaded plugin, term and class with its parameters and defaults;
// `--check LIB`: the generic term checks (kappa/term_check.h) on LIB's terms.
#include "commands.h"
#include "session.h"

#include <kappa/term_check.h>
#include <kappa/test_meshes.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cstdio>
#include <map>

namespace kappa::cli {

namespace {
// Checks every term of the plugin loaded from `library` on the standard test meshes
// (kappa/test_meshes.h), with the other plugins of the search path providing the blocks
// the terms need. One line per term: PASS with the largest errors, FAIL with the failed
// measures and meshes, UNCHECKED if no mesh suits it. Returns true if all pass.
bool check_plugin(const Session& s, const std::string& library) {
  const std::string plugin = s.loader.plugins().front().name;
  std::vector<std::string> terms;
  for (const auto& [name, info] : s.registry.terms())
    if (info.plugin == plugin) terms.push_back(name);
  const auto meshes = test_meshes::small_meshes();
  std::printf("checking the %zu terms of plugin %s (%s) on %zu test meshes\n", terms.size(), plugin.c_str(),
              library.c_str(), meshes.size());
  std::map<std::string, TermCheckResult> worst;
  std::map<std::string, std::string> failures;
  for (const auto& m : meshes) {
    const Mesh mesh = Mesh::build(m.soup, m.name);
    const TermCheckSetup setup(s.registry, mesh);
    for (const auto& name : terms) {
      std::string why;
      auto p = setup.problem_for(name, why);
      if (!p) continue;
      for (const auto& r : check_terms(*p)) {
        if (r.term != name) continue;
        auto& w = worst.try_emplace(name, TermCheckResult{name}).first->second;
        w.rows += r.rows;
        w.elements += r.elements;
        w.gradient_error = std::max(w.gradient_error, r.gradient_error);
        w.quadratic_error = std::max(w.quadratic_error, r.quadratic_error);
        w.linearization_error = std::max(w.linearization_error, r.linearization_error);
        w.element_gradient_error = std::max(w.element_gradient_error, r.element_gradient_error);
        w.element_hessian_error = std::max(w.element_hessian_error, r.element_hessian_error);
        if (const auto f = term_check_failures(r); !f.empty())
          failures[name] += fmt::format("{}{}: {}", failures[name].empty() ? "" : "; ", m.name, f);
      }
    }
  }
  bool all = true;
  for (const auto& name : terms) {
    auto it = worst.find(name);
    if (it == worst.end()) {
      std::printf("  %-32s UNCHECKED  no test mesh suits it\n", name.c_str());
      all = false;
    } else if (failures.count(name)) {
      std::printf("  %-32s FAIL  %s\n", name.c_str(), failures[name].c_str());
      all = false;
    } else {
      const auto& w = it->second;
      std::printf("  %-32s PASS  gradient %.1e, quadratic %.1e, linearization %.1e, element gradient %.1e, "
                  "element Hessian %.1e\n",
                  name.c_str(), w.gradient_error, w.quadratic_error, w.linearization_error, w.element_gradient_error,
                  w.element_hessian_error);
    }
  }
  return all;
}
}  // namespace

void add_plugins(CLI::App& app, GlobalOptions& g) {
  auto json_out = std::make_shared<bool>(false);
  auto check = std::make_shared<std::string>();
  auto* c = app.add_subcommand("plugins", "list plugins, terms and surface classes with parameters");
  auto* json_flag = c->add_flag("--json", *json_out, "machine-readable output");
  c->add_option("--check", *check,
                "check the gradients (finite differences) and quadratic rows of the terms of plugin file LIB on the "
                "standard test meshes; one PASS/FAIL line per term, exit 1 unless all pass")
      ->type_name("LIB")
      ->excludes(json_flag);
  c->final_callback([json_out, check, &g] {
    Session s;
    s.load(g.plugin_dirs, "--plugin-dir", *check);
    if (!check->empty()) {
      if (!check_plugin(s, *check)) throw CLI::RuntimeError(1);
      return;
    }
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
        std::printf("      --param %s=%s  %s\n", ps.name.c_str(), ps.default_value->dump().c_str(), ps.help.c_str());
      std::string terms;
      for (const auto& t : s.registry.class_recipe(n).value("terms", nlohmann::json::array()))
        terms += (terms.empty() ? "" : ", ") + t.value("term", std::string("?"));
      if (c.recipe->contains("base")) terms += "  (built on " + (*c.recipe)["base"].get<std::string>() + ")";
      std::printf("      terms: %s\n", terms.c_str());
    }
    std::printf("\nterms:\n");
    for (const auto& [n, t] : s.registry.terms()) {
      std::printf("  %-26s [%s, plugin %s] %s\n", n.c_str(), to_string(t.row_class), t.plugin.c_str(), t.summary.c_str());
      for (const auto& ps : t.params)
        std::printf("      %s = %s  %s\n", ps.name.c_str(), ps.default_value->dump().c_str(), ps.help.c_str());
    }
  });
}

}  // namespace kappa::cli
