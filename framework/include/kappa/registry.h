#pragma once
// Explicit registry of terms and surface classes, filled by plugins' register
// functions (no static initialisers). Duplicate names are rejected.
#include <kappa/term.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kappa {

// One parameter of a term or class: its default fixes the JSON type that is accepted.
struct ParamSpec {
  std::string name;
  nlohmann::json default_value;
  std::string help;
};

using TermFactory = std::function<std::unique_ptr<Term>(const nlohmann::json& params)>;

struct TermInfo {
  std::string name;
  RowClass row_class = RowClass::hard;
  std::string summary;           // one line, with the thesis equation it implements
  std::vector<ParamSpec> params;
  TermFactory create;            // receives params with defaults filled and types checked
  std::string plugin;            // set by the loader
};

// A surface class is a named recipe fragment with good default terms, weights and
// schedules (see docs/recipes.md for the format), plus the parameters users may set.
struct SurfaceClassInfo {
  std::string name;
  std::string summary;
  nlohmann::json recipe;         // {"terms": [...], "stop": {...}, "solver": {...}}
  std::vector<ParamSpec> params; // documented; forwarded to the terms that declare them
  std::string plugin;
};

class Registry {
 public:
  void add_term(TermInfo info);
  void add_class(SurfaceClassInfo info);
  const TermInfo* find_term(const std::string& name) const;
  const SurfaceClassInfo* find_class(const std::string& name) const;
  std::vector<std::string> term_names() const;
  std::vector<std::string> class_names() const;
  const std::map<std::string, TermInfo>& terms() const { return terms_; }
  const std::map<std::string, SurfaceClassInfo>& classes() const { return classes_; }

  // Fills defaults into `given` and checks names and types; throws RecipeError naming
  // `where` and listing the valid parameters.
  static nlohmann::json resolve_params(const std::vector<ParamSpec>& specs,
                                       const nlohmann::json& given, const std::string& where);

  // The registry as `kappa plugins --json` lists it:
  //   terms   {name: {class, summary, plugin, params {name: {default, help}}}}
  //   classes {name: {summary, plugin, recipe, params {name: {default, help}}}}
  nlohmann::json terms_json() const;
  nlohmann::json classes_json() const;

  // Set by the loader while a plugin registers.
  void set_current_plugin(std::string name) { current_plugin_ = std::move(name); }

 private:
  std::map<std::string, TermInfo> terms_;
  std::map<std::string, SurfaceClassInfo> classes_;
  std::string current_plugin_;
};

}  // namespace kappa
