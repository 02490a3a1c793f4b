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
#include <set>
#include <utility>

namespace kappa::cli {

namespace {

// What `kappa plugins --check` found for one term over the standard test meshes.
struct TermVerdict {
  TermCheckResult worst;           // the largest error of each measure over the meshes
  std::set<std::string> checks;    // the measures run: gradient, quadratic, linearization, ...
  std::vector<std::string> meshes; // the meshes it was checked on
  std::vector<std::pair<std::string, std::string>> skipped;   // mesh, why the term rejects it
  std::vector<std::pair<std::string, std::string>> failures;  // mesh, failed measures
  bool checked() const { return !meshes.empty(); }
  bool passed() const { return checked() && failures.empty(); }
};

// Checks every term of the plugin loaded from `library` on the standard test meshes
// (kappa/test_meshes.h), with the other plugins of the search path providing the blocks
// the terms need. Printed as one line per term (PASS with the largest errors, FAIL with
// the failed measures and meshes, UNCHECKED if no mesh suits it) or, with `json`, as one
// JSON document (docs/plugins.md). Returns true if all pass.
bool check_plugin(const Session& s, const std::string& library, bool json) {
  const std::string plugin = s.loader.plugins().front().name;
  std::vector<std::string> terms;
  for (const auto& [name, info] : s.registry.terms())
    if (info.plugin == plugin) terms.push_back(name);
  const auto meshes = test_meshes::small_meshes();
  if (!json)
    std::printf("checking the %zu terms of plugin %s (%s) on %zu test meshes\n", terms.size(), plugin.c_str(),
                library.c_str(), meshes.size());
  std::map<std::string, TermVerdict> verdicts;
  for (const auto& name : terms) verdicts[name].worst.term = name;
  for (const auto& m : meshes) {
    const Mesh mesh = Mesh::build(m.soup, m.name);
    const TermCheckSetup setup(s.registry, mesh);
    for (const auto& name : terms) {
      TermVerdict& v = verdicts[name];
      std::string why;
      auto p = setup.problem_for(name, why);
      if (!p) {
        v.skipped.emplace_back(m.name, why);
        continue;
      }
      bool linearized = false;
      for (const auto& t : p->terms())
        if (t.name == name) linearized = t.term->linearized();
      for (const auto& r : check_terms(*p)) {
        if (r.term != name) continue;
        v.meshes.push_back(m.name);
        auto& w = v.worst;
        w.rows += r.rows;
        w.elements += r.elements;
        w.gradient_error = std::max(w.gradient_error, r.gradient_error);
        w.quadratic_error = std::max(w.quadratic_error, r.quadratic_error);
        w.linearization_error = std::max(w.linearization_error, r.linearization_error);
        w.element_gradient_error = std::max(w.element_gradient_error, r.element_gradient_error);
        w.element_hessian_error = std::max(w.element_hessian_error, r.element_hessian_error);
        if (r.rows > 0) v.checks.insert({"gradient", "quadratic"});
        if (r.rows > 0 && linearized) v.checks.insert("linearization");
        if (r.elements > 0) v.checks.insert({"element_gradient", "element_hessian"});
        if (const auto f = term_check_failures(r); !f.empty()) v.failures.emplace_back(m.name, f);
      }
    }
  }
  bool all = true;
  for (const auto& name : terms) all = all && verdicts[name].passed();
  if (json) {
    const TermCheckTolerances tol;
    nlohmann::json j;
    j["plugin"] = plugin;
    j["library"] = library;
    j["passed"] = all;
    for (const auto& m : meshes) j["meshes"].push_back(m.name);
    j["tolerances"] = {{"gradient", tol.gradient}, {"quadratic", tol.quadratic},
                       {"linearization", tol.linearization}, {"element_gradient", tol.element_gradient},
                       {"element_hessian", tol.element_hessian}};
    j["terms"] = nlohmann::json::array();
    for (const auto& name : terms) {
      const TermVerdict& v = verdicts[name];
      const auto& w = v.worst;
      nlohmann::json t = {{"name", name},
                          {"verdict", !v.checked() ? "UNCHECKED" : v.passed() ? "PASS" : "FAIL"},
                          {"passed", v.passed()},
                          {"checks", v.checks},
                          {"meshes", v.meshes},
                          {"rows", w.rows},
                          {"elements", w.elements},
                          // Relative errors as term_check.h defines them; the worst over the meshes.
                          {"worst_gradient_error", std::max(w.gradient_error, w.element_gradient_error)},
                          {"errors", {{"gradient", w.gradient_error}, {"quadratic", w.quadratic_error},
                                      {"linearization", w.linearization_error},
                                      {"element_gradient", w.element_gradient_error},
                                      {"element_hessian", w.element_hessian_error}}}};
      t["skipped"] = nlohmann::json::array();
      for (const auto& [mesh, why] : v.skipped) t["skipped"].push_back({{"mesh", mesh}, {"why", why}});
      t["failures"] = nlohmann::json::array();
      for (const auto& [mesh, what] : v.failures) t["failures"].push_back({{"mesh", mesh}, {"failed", what}});
      j["terms"].push_back(t);
    }
    std::printf("%s\n", j.dump(2).c_str());
    return all;
  }
  for (const auto& name : terms) {
    const TermVerdict& v = verdicts[name];
    if (!v.checked()) {
      std::printf("  %-32s UNCHECKED  no test mesh suits it\n", name.c_str());
    } else if (!v.passed()) {
      std::string f;
      for (const auto& [mesh, what] : v.failures) f += fmt::format("{}{}: {}", f.empty() ? "" : "; ", mesh, what);
      std::printf("  %-32s FAIL  %s\n", name.c_str(), f.c_str());
    } else {
      const auto& w = v.worst;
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
  c->add_flag("--json", *json_out, "machine-readable output");
  c->add_option("--check", *check,
                "check the gradients (finite differences) and quadratic rows of the terms of plugin file LIB on the "
                "standard test meshes; one PASS/FAIL line per term (with --json: the verdicts as JSON), exit 1 "
                "unless all pass")
      ->type_name("LIB");
  c->final_callback([json_out, check, &g] {
    Session s;
    s.load(g.plugin_dirs, "--plugin-dir", *check);
    if (!check->empty()) {
      if (!check_plugin(s, *check, *json_out)) throw CLI::RuntimeError(1);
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
