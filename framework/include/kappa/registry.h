#pragma once
// Explicit registry of terms and surface classes, filled by plugins' register
// functions (no static initialisers). Duplicate names are rejected.
#include <kappa/export.h>
#include <kappa/term.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace kappa {

// One parameter of a term or class: its default fixes the JSON type that is accepted.
struct KAPPA_API ParamSpec {
  std::string name;
  nlohmann::json default_value;
  std::string help;
};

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
struct KAPPA_API SurfaceClassInfo {
  std::string name;
  std::string summary;
  nlohmann::json recipe;         // {"terms": [...], "stop": {...}, "solver": {...}}
  std::vector<ParamSpec> params; // documented; forwarded to the terms that declare them
  std::string plugin;
  ClassEstimate estimate;        // optional (value empty: the recipe's "estimate", default "H")
};

class KAPPA_API Registry {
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

  // Set by the loader while a plugin registers.
  void set_current_plugin(std::string name) { current_plugin_ = std::move(name); }

 private:
  std::map<std::string, TermInfo> terms_;
  std::map<std::string, SurfaceClassInfo> classes_;
  std::string current_plugin_;
};

}  // namespace kappa
