#pragma once
// Explicit registry of terms and surface classes, filled by plugins' register
// functions (no static initialisers). Duplicate names are rejected. A plugin's
// registration is all or nothing: between begin_plugin() and commit_plugin() entries
// are staged, and a plugin that throws, or adds a name that is taken, leaves nothing
// behind (its factories must be gone before its library is closed).
#include <kappa/json_value.h>
#include <kappa/export.h>
#include <kappa/term.h>

#include <nlohmann/json_fwd.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kappa {

// One parameter of a term or class: its default fixes the JSON type that is accepted.
// `file`: the value (a string) is a file path. make_job reads a relative one from the
// recipe's folder, as the mesh path, and `kappa optimize --recipe-out` writes it relative
// to the written recipe's folder (map_recipe_files, kappa/recipe.h).
struct KAPPA_API ParamSpec {
  std::string name;
  JsonValue default_value;
  std::string help;
  bool file = false;
};

// The factory reads its parameters from JSON: a plugin source that does includes
// <nlohmann/json.hpp> itself (this header only declares nlohmann::json).
using TermFactory = std::function<std::unique_ptr<Term>(const nlohmann::json& params)>;

struct KAPPA_API TermInfo {
  std::string name;
  RowClass row_class = RowClass::hard;
  std::string summary;           // one line, with the thesis equation it implements
  std::vector<ParamSpec> params;
  TermFactory create;            // receives params with defaults filled and types checked
  std::string plugin;            // set by the loader
};

// A class's own target estimate: the quantity the run summary ("target estimated by ...")
// and the history ("paraboloid") report, as a function of the principal curvatures
// k1 >= k2 of one interior vertex (model units, the sign of kappa/curvature.h: a sphere
// with outward normals has k1 = k2 = 1/R) and of the class's number parameters (name ->
// the value the run uses: the recipe's, else the class's default). The run reports the
// mean over the interior vertices. Set, it replaces the closed list of the recipe key
// "estimate" (kappa/curvature.h, paraboloid_estimate_quantities) for this class, unless
// a recipe names its own "estimate".
struct KAPPA_API ClassEstimate {
  std::string quantity;  // what the summary prints, e.g. "|a H + b K - c|"
  std::function<double(double k1, double k2, const std::map<std::string, double>& params)> value;
};

// A surface class is a named recipe fragment with good default terms, weights and
// schedules (see docs/recipes.md for the format), plus the parameters users may set.
// A class may build on another (possibly of another plugin): its recipe names
// "base": CLASS and changes it by "drop": [TERM...], "replace": {TERM: entry},
// "reweight": {TERM: weight}, "terms": [entry...] (override by name or append) and
// other keys (stop, solver, estimate, ...) merged one level deep, null removing a key
// (docs/recipes.md, "Classes built on classes"). Registry::class_recipe() flattens it.
struct KAPPA_API SurfaceClassInfo {
  std::string name;
  std::string summary;
  JsonValue recipe;              // {"terms": [...], "stop": {...}, "solver": {...}} or {"base": ..., ...}
  std::vector<ParamSpec> params; // documented; forwarded to the terms that declare them
  std::string plugin;
  ClassEstimate estimate;        // optional (value empty: the recipe's "estimate", default "H")
};

class KAPPA_API Registry {
 public:
  // Outside begin_plugin() / commit_plugin() an entry is added at once. Both throw
  // PluginError on a duplicate name (while staging, commit_plugin() throws it again, so
  // a plugin that catches the error is still refused).
  void add_term(TermInfo info);
  void add_class(SurfaceClassInfo info);
  const TermInfo* find_term(const std::string& name) const;
  const SurfaceClassInfo* find_class(const std::string& name) const;
  std::vector<std::string> term_names() const;
  std::vector<std::string> class_names() const;
  // The recipe of class `name` with its bases applied (resolved when asked, so a base
  // may come from a plugin loaded later). Throws RecipeError for an unknown class, a
  // missing base (naming both classes), a cycle, or a change naming a term the base
  // does not have.
  nlohmann::json class_recipe(const std::string& name) const;
  const std::map<std::string, TermInfo>& terms() const { return terms_; }
  const std::map<std::string, SurfaceClassInfo>& classes() const { return classes_; }

  // Fills defaults into `given` and checks names and types; throws RecipeError naming
  // `where` and listing the valid parameters.
  static nlohmann::json resolve_params(const std::vector<ParamSpec>& specs,
                                       const nlohmann::json& given, const std::string& where);

  // The registry as `kappa plugins --json` lists it:
  //   terms   {name: {class, summary, plugin, params {name: {default, help}}}}
  //   classes {name: {summary, plugin, recipe (resolved), base (if built on one), params {name: {default, help}}}}
  nlohmann::json terms_json() const;
  nlohmann::json classes_json() const;

  // Used by the loader around a plugin's register function: entries added in between are
  // staged (tagged with `plugin`); commit_plugin() moves them in, or throws PluginError
  // with the first rejected name and discards them; discard_plugin() drops them.
  void begin_plugin(std::string plugin);
  void commit_plugin();
  void discard_plugin();

 private:
  std::map<std::string, TermInfo> terms_;
  std::map<std::string, SurfaceClassInfo> classes_;
  bool staging_ = false;
  std::string current_plugin_;
  std::map<std::string, TermInfo> staged_terms_;
  std::map<std::string, SurfaceClassInfo> staged_classes_;
  std::string staging_error_;  // the first rejected entry of the plugin being staged
};

}  // namespace kappa
