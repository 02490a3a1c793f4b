// Recipe resolution: class fragments merged, every key checked, defaults filled.
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/recipe.h>

#include "../base/json_checks.h"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <set>

namespace kappa {

using nlohmann::json;

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

void check_keys(const json& obj, const std::string& where, const std::vector<std::string>& valid) {
  if (!obj.is_object()) throw RecipeError(fmt::format("'{}' must be an object", where));
  for (auto it = obj.begin(); it != obj.end(); ++it)
    if (std::find(valid.begin(), valid.end(), it.key()) == valid.end())
      throw RecipeError(fmt::format("unknown key '{}{}{}'; valid keys: {}", where, where.empty() ? "" : ".",
                                    it.key(), join(valid)));
}

template <class Pred>
void check_type(const json& obj, const std::string& key, const std::string& where, Pred ok, const char* what) {
  if (obj.contains(key) && !ok(obj[key])) {
    std::string value = obj[key].dump();
    if (value.size() > 40) value = value.substr(0, 37) + "...";
    throw RecipeError(fmt::format("'{}{}{}' must be {}, not {}", where, where.empty() ? "" : ".", key, what, value));
  }
}

// Overlay `over` onto `base` key by key (one level).
json overlay(json base, const json& over) {
  if (base.is_null()) base = json::object();
  if (over.is_object())
    for (auto it = over.begin(); it != over.end(); ++it) base[it.key()] = it.value();
  return base;
}

const std::vector<std::string> kTopKeys = {"mesh", "class", "params", "terms", "weights", "solver",
                                           "stop", "output", "normalize", "description", "estimate",
                                           "remesh", "start", "polish"};
const std::vector<std::string> kPolishKeys = {"class", "params", "terms", "solver", "stop", "weights", "when"};

// "polish": false, or {"class", "params", "terms", "solver", "stop", "weights": as in a
// recipe; "when": {parameter: number}}: a second run from a converged result
// (docs/recipes.md, key `polish`). Only the form is checked here; make_job resolves it.
void check_polish(const json& p) {
  if (p.is_boolean() && !p.get<bool>()) return;
  if (!p.is_object())
    throw RecipeError(fmt::format("'polish' must be false or an object, not {}", p.dump()));
  check_keys(p, "polish", kPolishKeys);
  check_type(p, "class", "polish", [](const json& j) { return j.is_string(); }, "a string");
  check_type(p, "terms", "polish", [](const json& j) { return j.is_array(); }, "a list");
  for (const char* k : {"params", "solver", "stop", "weights"})
    check_type(p, k, "polish", [](const json& j) { return j.is_object(); }, "an object");
  check_type(p, "when", "polish",
             [](const json& j) {
               return j.is_object() && std::all_of(j.begin(), j.end(), [](const json& e) { return e.is_number(); });
             },
             "an object of parameter names and numbers, e.g. {\"volume\": 0}");
}
constexpr double kPcgTolerance = 1e-4;  // default cg_tolerance of solver "pcg"

// solver.max_memory: MiB as a number, or a size string "512M", "4G", "1.5GiB", "2T" (binary
// units); 0: the default budget (80% of the available memory).
double memory_mib(const json& v) {
  if (v.is_number()) {
    const double mib = v.get<double>();
    if (!(mib >= 0) || !std::isfinite(mib))
      throw RecipeError(fmt::format("solver.max_memory must be >= 0 MiB, not {}", v.dump()));
    return mib;
  }
  if (!v.is_string())
    throw RecipeError(fmt::format("solver.max_memory must be a number of MiB or a size such as \"4G\", not {}", v.dump()));
  const std::string text = v.get<std::string>();
  char* end = nullptr;
  const double number = std::strtod(text.c_str(), &end);
  std::string unit(end);
  for (auto& ch : unit) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  double scale = -1;
  if (unit == "K" || unit == "KB" || unit == "KIB") scale = 1.0 / 1024;
  else if (unit == "" || unit == "M" || unit == "MB" || unit == "MIB") scale = 1;
  else if (unit == "G" || unit == "GB" || unit == "GIB") scale = 1024;
  else if (unit == "T" || unit == "TB" || unit == "TIB") scale = 1024.0 * 1024;
  if (end == text.c_str() || scale < 0 || !(number >= 0) || !std::isfinite(number))
    throw RecipeError(fmt::format("solver.max_memory '{}' is not a size: a number with K, M, G or T (e.g. 4G)", text));
  return number * scale;
}
// "class" is informational (resolved recipes carry it); it must match the term's class.
const std::vector<std::string> kTermKeys = {"term", "weight", "params", "enabled", "class"};
const std::vector<std::string> kSolverKeys = {"name",         "ordering",          "eps",       "damping",
                                              "cg_tolerance", "cg_max_iterations", "eliminate", "motion",
                                              "relax",        "motion_switch",     "normal_start",     "max_memory",
                                              "reuse"};
const std::vector<std::string> kStopKeys = {"max_iterations", "energy_rtol", "step_tol", "plateau_iterations",
                                            "plateau_rtol", "reinitialize_at",
                                            "min_area_ratio", "reject_factor", "max_retries",
                                            "divergence_factor", "divergence_patience", "metrics", "fold_angle",
                                            "require_improvement"};
const std::vector<std::string> kOutputKeys = {"mesh", "fields", "history", "report"};
const std::vector<std::string> kWeightKeys = {"hard", "fairness", "target", "damping"};
const std::vector<std::string> kRemeshKeys = {"every", "edge_length", "sweeps", "settle"};

// "remesh": {"every": iterations per round (>= 1, default 20), "edge_length": L in model
// units (0, the default: the input's mean edge length times sqrt(area / input area)),
// "sweeps": split-collapse-flip-smooth sweeps per remeshing (1-100, default 5),
// "settle": the relative change of the best energy from one round to the next below which
// remeshing stops and the rest of the budget is one last round (>= 0, default 1e-3; 0:
// remesh to the end)}.
json resolve_remesh(const json& in) {
  json rm = in;
  check_keys(rm, "remesh", kRemeshKeys);
  check_type(rm, "every", "remesh", [](const json& j) { return detail::fits_int(j, 1); }, "an integer >= 1");
  check_type(rm, "sweeps", "remesh",
             [](const json& j) { return detail::fits_int(j, 1, 100); },
             "an integer in [1, 100]");
  auto finite_non_negative = [](const json& j) {
    return j.is_number() && j.get<double>() >= 0 && std::isfinite(j.get<double>());
  };
  check_type(rm, "edge_length", "remesh", finite_non_negative,
             "a finite number >= 0 (0: the input's mean edge length scaled with the area)");
  if (!rm.contains("every")) rm["every"] = 20;
  if (!rm.contains("edge_length")) rm["edge_length"] = 0.0;
  check_type(rm, "settle", "remesh", finite_non_negative, "a finite number >= 0 (0: remesh to the end of the budget)");
  if (!rm.contains("sweeps")) rm["sweeps"] = 5;
  if (!rm.contains("settle")) rm["settle"] = 1e-3;
  return rm;
}

}  // namespace

json parse_recipe_text(const std::string& text, const std::string& source) {
  // Nesting first: the parser's result would be copied recursively later on.
  int depth = 0, line = 1;
  size_t line_start = 0;
  bool in_string = false, escaped = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == '\n') {
      ++line;
      line_start = i + 1;
    }
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > kMaxRecipeDepth)
        throw RecipeError(fmt::format("{}: line {}, column {}: nested more than {} levels deep (a recipe may nest at "
                                      "most {})", source, line, i - line_start + 1, kMaxRecipeDepth, kMaxRecipeDepth));
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  try {
    return json::parse(text);  // skips a UTF-8 byte order mark
  } catch (const json::parse_error& e) {
    // "[json.exception.parse_error.101] parse error at line 2, column 12: syntax error ..."
    std::string what = e.what();
    const std::string at = "parse error at ";
    if (const size_t k = what.find(at); k != std::string::npos) what = what.substr(k + at.size());
    throw RecipeError(fmt::format("{}: not valid JSON: {}", source, what));
  } catch (const json::exception& e) {
    std::string what = e.what();
    if (const size_t k = what.find("] "); k != std::string::npos) what = what.substr(k + 2);
    throw RecipeError(fmt::format("{}: not valid JSON: {}", source, what));
  }
}

OptimizerOptions options_from_recipe(const json& r) {
  OptimizerOptions o;
  const json& s = r["solver"];
  o.solver.name = s["name"].get<std::string>();
  o.solver.ordering = s["ordering"].get<std::string>();
  o.solver.cg_tolerance = s["cg_tolerance"].get<double>();
  o.solver.cg_max_iterations = s["cg_max_iterations"].get<int>();
  o.solver.eliminate = s["eliminate"].get<std::string>();
  o.max_memory_mib = s["max_memory"].get<double>();
  o.solver.reuse = s["reuse"].get<bool>();
  o.eps = Schedule::from_json(s["eps"], "solver.eps");
  o.adaptive_damping = s["damping"] == "adaptive";
  o.relax = s["relax"].get<double>();
  o.motion_switch_rtol = s["motion_switch"].get<double>();
  o.normal_start_rtol = s["normal_start"].get<double>();
  const json& st = r["stop"];
  o.max_iterations = st["max_iterations"].get<int>();
  o.energy_rtol = st["energy_rtol"].get<double>();
  o.step_tol = st["step_tol"].get<double>();
  o.plateau_iterations = st["plateau_iterations"].get<int>();
  o.plateau_rtol = st["plateau_rtol"].get<double>();
  o.reinitialize_at = st["reinitialize_at"].get<std::vector<int>>();
  o.min_area_ratio = st["min_area_ratio"].get<double>();
  o.reject_factor = st["reject_factor"].get<double>();
  o.max_retries = st["max_retries"].get<int>();
  o.divergence_factor = st["divergence_factor"].get<double>();
  o.divergence_patience = st["divergence_patience"].get<int>();
  o.fold_angle = st["fold_angle"].get<double>();
  for (const auto& [name, tol] : st["metrics"].items()) o.metric_tolerance.push_back({name, tol.get<double>()});
  const json& w = r["weights"];
  o.class_weight[0] = Schedule::from_json(w["hard"], "weights.hard");
  o.class_weight[1] = Schedule::from_json(w["fairness"], "weights.fairness");
  o.class_weight[2] = Schedule::from_json(w["target"], "weights.target");
  o.class_weight[3] = Schedule::from_json(w["damping"], "weights.damping");
  return o;
}

json resolve_recipe(const json& in, const Registry& registry) {
  if (!in.is_object()) throw RecipeError("a recipe must be a JSON object");
  // Before anything copies a value (copies recurse): a limit on the nesting.
  for (auto it = in.begin(); it != in.end(); ++it)
    if (detail::json_depth(it.value(), kMaxRecipeDepth - 1) > kMaxRecipeDepth - 1)
      throw RecipeError(fmt::format("'{}' is nested more than {} levels deep (a recipe may nest at most {})",
                                    it.key(), kMaxRecipeDepth - 1, kMaxRecipeDepth));
  check_keys(in, "", kTopKeys);
  for (const char* section : {"stop", "solver", "weights", "output", "estimate"})
    check_type(in, section, "", [](const json& j) { return j.is_object(); }, "an object");
  if (!in.contains("mesh")) throw RecipeError("the recipe has no 'mesh'");
  check_type(in, "class", "", [](const json& j) { return j.is_string(); }, "a string");
  check_type(in, "terms", "", [](const json& j) { return j.is_array(); }, "a list");
  check_type(in, "params", "", [](const json& j) { return j.is_object(); }, "an object");
  check_type(in, "normalize", "", [](const json& j) { return j.is_boolean(); }, "true or false");

  json base = json::object();
  if (in.contains("class")) {
    base = registry.class_recipe(in["class"].get<std::string>());
  }
  json out = json::object();
  out["mesh"] = in["mesh"];
  if (in.contains("class")) out["class"] = in["class"];
  if (in.contains("description")) out["description"] = in["description"];
  out["normalize"] = in.value("normalize", base.value("normalize", true));
  // The first iterate: the input, the harmonic start or a dome (apply_start; docs/recipes.md).
  check_type(
      in, "start", "",
      [](const json& j) { return j.is_string() && (j == "input" || j == "harmonic" || j == "dome"); },
      "'input', 'harmonic' or 'dome'");
  out["start"] = in.value("start", base.value("start", std::string("input")));
  if (in.contains("polish") || base.contains("polish")) {
    // The recipe's object overrides the class's key by key (as "solver" and "stop" do).
    const json& mine = in.contains("polish") ? in["polish"] : base["polish"];
    out["polish"] = mine.is_object() && base.contains("polish") && base["polish"].is_object()
                        ? overlay(base["polish"], mine)
                        : mine;
    check_polish(out["polish"]);
  }
  // What the run reports as "target estimated by the osculating paraboloid":
  // {"quantity": "H" | "H-c" | ..., "parameter": number | "parameter_from": term parameter}.
  const json estimate = overlay(base.value("estimate", json::object()), in.value("estimate", json::object()));
  check_keys(estimate, "estimate", {"quantity", "parameter", "parameter_from"});
  check_type(estimate, "quantity", "estimate", [](const json& j) { return j.is_string(); }, "a string");
  check_type(estimate, "parameter", "estimate", [](const json& j) { return j.is_number(); }, "a number");
  check_type(estimate, "parameter_from", "estimate", [](const json& j) { return j.is_string(); }, "a string");
  if (estimate.contains("quantity")) {
    const auto& q = paraboloid_estimate_quantities();
    if (std::find(q.begin(), q.end(), estimate["quantity"].get<std::string>()) == q.end())
      throw RecipeError(fmt::format("unknown 'estimate.quantity' '{}'; valid: {}",
                                    estimate["quantity"].get<std::string>(), join(q)));
  }
  if (!estimate.empty()) out["estimate"] = estimate;
  if (in.contains("remesh")) out["remesh"] = resolve_remesh(in["remesh"]);

  // Terms: the class's, then the recipe's entries override by name or are appended.
  json terms = base.value("terms", json::array());
  for (size_t i = 0; i < terms.size(); ++i) terms[i]["params"] = terms[i].value("params", json::object());
  std::vector<std::set<std::string>> user_set(terms.size());
  if (in.contains("terms")) {
    for (size_t i = 0; i < in["terms"].size(); ++i) {
      const json& e = in["terms"][i];
      const std::string where = fmt::format("terms[{}]", i);
      check_keys(e, where, kTermKeys);
      if (!e.contains("term") || !e["term"].is_string()) throw RecipeError(where + " needs 'term': a term name");
      check_type(e, "enabled", where, [](const json& j) { return j.is_boolean(); }, "true or false");
      check_type(e, "params", where, [](const json& j) { return j.is_object(); }, "an object");
      const auto name = e["term"].get<std::string>();
      if (e.contains("class")) {
        const TermInfo* info = registry.find_term(name);
        if (!info) throw RecipeError(fmt::format("unknown term '{}'; valid: {}", name, join(registry.term_names())));
        if (!e["class"].is_string() || e["class"].get<std::string>() != to_string(info->row_class))
          throw RecipeError(fmt::format("{}.class is {} but term '{}' is a '{}' term; a term's class is fixed (the "
                                        "key only records it, as --recipe-out writes it)",
                                        where, e["class"].dump(), name, to_string(info->row_class)));
      }
      auto it = std::find_if(terms.begin(), terms.end(), [&](const json& t) { return t["term"] == name; });
      size_t idx;
      if (it == terms.end()) {
        terms.push_back({{"term", name}, {"params", json::object()}});
        user_set.emplace_back();
        idx = terms.size() - 1;
      } else {
        idx = static_cast<size_t>(it - terms.begin());
      }
      if (e.contains("weight")) terms[idx]["weight"] = e["weight"];
      if (e.contains("enabled")) terms[idx]["enabled"] = e["enabled"];
      if (e.contains("params"))
        for (auto p = e["params"].begin(); p != e["params"].end(); ++p) {
          terms[idx]["params"][p.key()] = p.value();
          user_set[idx].insert(p.key());
        }
    }
  }
  json resolved_terms = json::array();
  std::vector<std::set<std::string>> resolved_user_set;
  for (size_t i = 0; i < terms.size(); ++i) {
    if (!terms[i].value("enabled", true)) continue;
    resolved_terms.push_back(terms[i]);
    resolved_user_set.push_back(user_set[i]);
  }
  // Global params go to every term that declares them, unless set for that term.
  std::set<std::string> declared;
  for (auto& t : resolved_terms) {
    const auto name = t["term"].get<std::string>();
    const TermInfo* info = registry.find_term(name);
    if (!info) throw RecipeError(fmt::format("unknown term '{}'; valid: {}", name, join(registry.term_names())));
    for (const auto& s : info->params) declared.insert(s.name);
  }
  const json params = in.value("params", json::object());
  for (auto p = params.begin(); p != params.end(); ++p) {
    if (!declared.count(p.key()))
      throw RecipeError(fmt::format("unknown parameter '{}': no term of this recipe declares it; valid: {}",
                                    p.key(), join(std::vector<std::string>(declared.begin(), declared.end()))));
    for (size_t i = 0; i < resolved_terms.size(); ++i) {
      const TermInfo* info = registry.find_term(resolved_terms[i]["term"].get<std::string>());
      const bool has = std::any_of(info->params.begin(), info->params.end(),
                                   [&](const ParamSpec& s) { return s.name == p.key(); });
      if (has && !resolved_user_set[i].count(p.key())) resolved_terms[i]["params"][p.key()] = p.value();
    }
  }
  for (size_t i = 0; i < resolved_terms.size(); ++i) {
    auto& t = resolved_terms[i];
    const auto name = t["term"].get<std::string>();
    const TermInfo* info = registry.find_term(name);
    t["params"] = Registry::resolve_params(info->params, t["params"], fmt::format("term '{}'", name));
    const json w = t.value("weight", json(1.0));
    if (!Schedule::from_json(w, fmt::format("term '{}'.weight", name)).within(0, std::numeric_limits<double>::max()))
      throw RecipeError(fmt::format("term '{}': weight must be finite and >= 0 at every iteration, not {}", name,
                                    w.dump()));
    t["weight"] = w;
    t["class"] = to_string(info->row_class);
    t.erase("enabled");
  }
  out["terms"] = resolved_terms;

  json weights = overlay(base.value("weights", json::object()), in.value("weights", json::object()));
  check_keys(weights, "weights", kWeightKeys);
  for (const auto& k : kWeightKeys) {
    if (!weights.contains(k)) weights[k] = 1.0;
    Schedule::from_json(weights[k], "weights." + k);
  }
  out["weights"] = weights;

  json solver = overlay(base.value("solver", json::object()), in.value("solver", json::object()));
  check_keys(solver, "solver", kSolverKeys);
  SolverOptions so;
  // Defaults fill only what is absent, so that a present value of the wrong type reaches
  // the type checks below (json::value would throw its own exception instead).
  const auto fill = [&solver](const char* key, const json& value) {
    if (!solver.contains(key)) solver[key] = value;
  };
  fill("name", so.name);
  const auto names = linear_solver_names();
  if (!solver["name"].is_string() ||
      std::find(names.begin(), names.end(), solver["name"].get<std::string>()) == names.end())
    throw RecipeError(fmt::format("unknown solver '{}'; valid: {}",
                                  solver["name"].is_string() ? solver["name"].get<std::string>() : solver["name"].dump(),
                                  join(names)));
  fill("max_memory", 0);
  solver["max_memory"] = memory_mib(solver["max_memory"]);
  fill("ordering", so.ordering);
  fill("eps", 1e-3);
  Schedule::from_json(solver["eps"], "solver.eps");
  fill("damping", "schedule");
  if (!solver["damping"].is_string() ||
      (solver["damping"] != "schedule" && solver["damping"] != "adaptive"))
    throw RecipeError(fmt::format("solver.damping must be 'schedule' or 'adaptive', not {}", solver["damping"].dump()));
  // pcg serves Levenberg-Marquardt steps, which need little accuracy: a relative residual
  // of 1e-4 kept the planar class on the direct solver's path on every shared quad mesh
  // (1e-3 did not on flower_cmc1; docs/benchmarks.md).
  fill("cg_tolerance", solver["name"] == "pcg" ? kPcgTolerance : so.cg_tolerance);
  fill("cg_max_iterations", so.cg_max_iterations);
  fill("eliminate", so.eliminate);
  if (!solver["eliminate"].is_string() ||
      (solver["eliminate"] != "auto" && solver["eliminate"] != "always" && solver["eliminate"] != "never"))
    throw RecipeError(fmt::format("solver.eliminate must be 'auto', 'always' or 'never', not {}",
                                  solver["eliminate"].dump()));
  fill("reuse", so.reuse);
  if (!solver["reuse"].is_boolean())
    throw RecipeError(fmt::format("solver.reuse must be true or false, not {}", solver["reuse"].dump()));
  fill("motion", "full");
  if (!solver["motion"].is_string() ||
      (solver["motion"] != "full" && solver["motion"] != "normal" && solver["motion"] != "full-then-normal"))
    throw RecipeError(fmt::format("solver.motion must be 'full', 'normal' or 'full-then-normal', not {}",
                                  solver["motion"].dump()));
  fill("relax", 0.0);
  fill("motion_switch", 0.1);
  fill("normal_start", 1e-4);
  for (const char* k : {"relax", "motion_switch", "normal_start"})
    if (!solver[k].is_number() || solver[k].get<double>() < 0 || solver[k].get<double>() > 1)
      throw RecipeError(fmt::format("solver.{} must be a number in [0, 1], not {}", k, solver[k].dump()));
  check_type(solver, "ordering", "solver", [](const json& j) { return j.is_string(); }, "a string");
  check_type(solver, "cg_tolerance", "solver", [](const json& j) { return j.is_number(); }, "a number");
  check_type(solver, "cg_max_iterations", "solver", [](const json& j) { return detail::fits_int(j, INT_MIN); },
             "an integer in [-2147483648, 2147483647]");
  out["solver"] = solver;

  json stop = overlay(base.value("stop", json::object()), in.value("stop", json::object()));
  check_keys(stop, "stop", kStopKeys);
  OptimizerOptions oo;
  auto number = [](const json& j) { return j.is_number(); };
  // Integers must fit (2^63 is no iteration count); the ranges are OptimizerOptions::is_valid's.
  const std::string an_int = fmt::format("an integer in [{}, {}]", INT_MIN, INT_MAX);
  auto integer = [](const json& j) { return detail::fits_int(j, INT_MIN); };
  check_type(stop, "max_iterations", "stop", integer, an_int.c_str());
  check_type(stop, "max_retries", "stop", integer, an_int.c_str());
  check_type(stop, "divergence_patience", "stop", integer, an_int.c_str());
  check_type(stop, "plateau_iterations", "stop", integer, an_int.c_str());
  for (const char* k :
       {"energy_rtol", "step_tol", "plateau_rtol", "min_area_ratio", "reject_factor", "divergence_factor", "fold_angle"})
    check_type(stop, k, "stop", number, "a number");
  check_type(stop, "reinitialize_at", "stop",
             [](const json& j) {
               return j.is_array() && std::all_of(j.begin(), j.end(), [](const json& e) { return detail::fits_int(e, 0); });
             },
             "a list of iteration numbers");
  stop["max_iterations"] = stop.value("max_iterations", oo.max_iterations);
  stop["energy_rtol"] = stop.value("energy_rtol", oo.energy_rtol);
  stop["step_tol"] = stop.value("step_tol", oo.step_tol);
  stop["plateau_iterations"] = stop.value("plateau_iterations", oo.plateau_iterations);
  stop["plateau_rtol"] = stop.value("plateau_rtol", oo.plateau_rtol);
  stop["reinitialize_at"] = stop.value("reinitialize_at", json::array());
  stop["min_area_ratio"] = stop.value("min_area_ratio", oo.min_area_ratio);
  stop["reject_factor"] = stop.value("reject_factor", oo.reject_factor);
  stop["max_retries"] = stop.value("max_retries", oo.max_retries);
  stop["divergence_factor"] = stop.value("divergence_factor", oo.divergence_factor);
  stop["divergence_patience"] = stop.value("divergence_patience", oo.divergence_patience);
  stop["fold_angle"] = stop.value("fold_angle", oo.fold_angle);
  stop["require_improvement"] = stop.value("require_improvement", true);
  check_type(stop, "require_improvement", "stop", [](const json& j) { return j.is_boolean(); }, "true or false");
  stop["metrics"] = stop.value("metrics", json::object());
  check_type(stop, "metrics", "stop",
             [](const json& j) {
               return j.is_object() && std::all_of(j.begin(), j.end(), [](const json& e) { return e.is_number(); });
             },
             "an object of metric names and tolerances, e.g. {\"planarity_max\": 1e-4}");
  out["stop"] = stop;

  json output = in.value("output", json::object());
  check_keys(output, "output", kOutputKeys);
  for (const auto& k : kOutputKeys)
    check_type(output, k, "output", [](const json& j) { return j.is_string(); }, "a path string");
  out["output"] = output;
  // The ranges of every option (a resolved recipe is one that runs).
  if (std::string invalid; !options_from_recipe(out).is_valid(&invalid)) throw RecipeError(invalid);
  return out;
}

namespace {

// The first number value of parameter `key` among the resolved recipe's terms.
const json* term_parameter(const json& resolved, const std::string& key) {
  const auto terms = resolved.find("terms");
  if (terms == resolved.end()) return nullptr;
  for (const auto& t : *terms)
    if (t.contains("params") && t["params"].contains(key) && t["params"][key].is_number()) return &t["params"][key];
  return nullptr;
}

// Job::estimate from the resolved recipe's "estimate" (quantity, default "H"; parameter,
// or "parameter_from" a term parameter) or, if the class declares one and the input
// recipe names no "estimate", the class's own quantity with its number parameters as the
// run uses them (a term's value, else the class default).
void set_estimate(Job& job, const json& input, const Registry& registry) {
  const json& r = job.recipe;
  if (r.contains("terms"))
    for (const auto& t : r["terms"])
      if (t.value("term", std::string()) == "shape_operator") job.estimate_options.shape_operator = false;
  const SurfaceClassInfo* c = r.contains("class") ? registry.find_class(r["class"].get<std::string>()) : nullptr;
  if (c)
    for (const auto& p : c->params) {
      const json* v = term_parameter(r, p.name);
      if (!v && p.default_value->is_number()) v = &*p.default_value;
      if (v) job.estimate_params[p.name] = v->get<double>();
    }
  if (c && c->estimate.value && !input.contains("estimate")) {
    job.estimate_source = "class";
    job.estimate.name = c->estimate.quantity;
    job.estimate.value = [f = c->estimate.value, params = job.estimate_params](const VertexCurvature& k) {
      return f(k.k1, k.k2, params);
    };
    return;
  }
  const json e = r.value("estimate", json::object());
  double parameter = e.value("parameter", 0.0);
  if (e.contains("parameter_from") && !e.contains("parameter")) {
    const auto key = e["parameter_from"].get<std::string>();
    const json* v = term_parameter(r, key);
    if (!v) throw RecipeError("'estimate.parameter_from': no term of this recipe has a number parameter '" + key + "'");
    parameter = v->get<double>();
  }
  job.estimate_source = "recipe";
  job.estimate = target_quantity(e.value("quantity", std::string("H")), parameter);
}

// The problem and options of `job` (its recipe resolved) on `mesh`.
Job build_job(Job job, Mesh mesh, const Registry& registry, const std::string& base_dir) {
  // The terms read file parameters as given by the recipe's folder; job.recipe keeps them.
  json r_read = job.recipe;
  map_recipe_files(r_read, registry, [&](const std::string& f) { return recipe_file_path(f, base_dir); });
  const json& r = r_read;
  auto setup = [r_read, &registry](Mesh m) {
    const json& r = r_read;
    auto problem = std::make_unique<Problem>(std::move(m), r["normalize"].get<bool>());
    problem->set_vertex_motion(r["solver"]["motion"] == "normal"             ? VertexMotion::normal
                               : r["solver"]["motion"] == "full-then-normal" ? VertexMotion::full_then_normal
                                                                             : VertexMotion::full);
    for (const auto& t : r["terms"]) {
      const auto name = t["term"].get<std::string>();
      const TermInfo* info = registry.find_term(name);
      std::unique_ptr<Term> term;
      try {
        term = info->create(t["params"]);
      } catch (const RecipeError&) {
        throw;
      } catch (const std::exception& e) {
        throw RecipeError(fmt::format("term '{}': {}", name, e.what()));
      }
      problem->add_term(name, info->row_class, std::move(term),
                        Schedule::from_json(t["weight"], "term '" + name + "'.weight"));
    }
    problem->setup();
    return problem;
  };
  job.problem = setup(std::move(mesh));
  if (r.contains("remesh")) job.rebuild_problem = setup;

  job.options = options_from_recipe(r);
  // A dome's target: the Gaussian curvature the recipe's terms prescribe (param K, cgc's).
  const json* k = term_parameter(r, "K");
  job.start = apply_start(*job.problem, job.options, r.value("start", std::string("input")),
                          k ? k->get<double>() : 0.0);
  const json& out = r["output"];
  job.outputs.mesh = out.value("mesh", "");
  job.outputs.fields = out.value("fields", "");
  job.outputs.history = out.value("history", "");
  job.outputs.report = out.value("report", "");
  return job;
}

}  // namespace

void map_recipe_files(json& resolved, const Registry& registry,
                      const std::function<std::string(const std::string&)>& map) {
  if (!resolved.contains("terms")) return;
  for (auto& t : resolved["terms"]) {
    const TermInfo* info = registry.find_term(t.value("term", std::string()));
    if (!info || !t.contains("params")) continue;
    for (const auto& spec : info->params) {
      if (!spec.file || !t["params"].contains(spec.name)) continue;
      json& value = t["params"][spec.name];
      if (value.is_string() && !value.get<std::string>().empty()) value = map(value.get<std::string>());
    }
  }
}

namespace {

// Job::make_polish from the resolved recipe's "polish" object. The class's parameters
// (its --param values as the run's terms hold them) carry over to the polish terms that
// declare them, unless the polish sets them; "when" names term parameters of the run that
// must have the given values for the polish to run. A polish the recipe's class brings
// whose class or terms are not registered (a plugin not loaded) is skipped with the
// reason; one the recipe itself wrote is an error then.
void set_polish(Job& job, const json& input, const Registry& registry) {
  const auto it = job.recipe.find("polish");
  if (it == job.recipe.end() || !it->is_object()) return;
  const json& p = *it;
  const SurfaceClassInfo* c = job.recipe.contains("class") ? registry.find_class(job.recipe["class"].get<std::string>())
                                                           : nullptr;
  auto value_of = [&](const std::string& name) -> std::optional<double> {
    if (const json* v = term_parameter(job.recipe, name)) return v->get<double>();
    if (c)
      for (const auto& cp : c->params)
        if (cp.name == name && cp.default_value->is_number()) return cp.default_value->get<double>();
    return std::nullopt;
  };
  const json when = p.value("when", json::object());
  for (const auto& [name, want] : when.items()) {
    const auto have = value_of(name);
    if (!have || *have != want.get<double>()) {
      job.polish_skipped = have ? fmt::format("its condition {} = {:g} does not hold ({} = {:g})", name,
                                              want.get<double>(), name, *have)
                                : fmt::format("its condition {} = {:g} names no parameter of this recipe", name,
                                              want.get<double>());
      return;
    }
  }
  json r = {{"mesh", "the converged result"}, {"normalize", job.recipe["normalize"]}};
  for (const char* k : {"class", "params", "terms", "solver", "stop", "weights"})
    if (p.contains(k)) r[k] = p[k];
  try {
    const json probe = resolve_recipe(r, registry);
    std::set<std::string> declared;
    for (const auto& t : probe["terms"])
      if (const TermInfo* info = registry.find_term(t["term"].get<std::string>()))
        for (const auto& spec : info->params) declared.insert(spec.name);
    json params = r.value("params", json::object());
    bool inherited = false;
    if (c)
      for (const auto& cp : c->params)
        if (declared.count(cp.name) && !params.contains(cp.name))
          if (const auto v = value_of(cp.name)) {
            params[cp.name] = *v;
            inherited = true;
          }
    if (inherited) {
      r["params"] = params;
      resolve_recipe(r, registry);  // the inherited values pass the same checks
    }
  } catch (const RecipeError& e) {
    if (input.contains("polish")) throw RecipeError(fmt::format("polish: {}", e.what()));
    job.polish_skipped = fmt::format("its recipe does not resolve here ({})", e.what());
    return;
  }
  job.make_polish = [r, &registry](Mesh mesh) { return make_job(r, registry, std::move(mesh), "the converged result"); };
}

}  // namespace

Job make_job(const json& recipe, const Registry& registry, const std::string& base_dir) {
  Job job;
  job.recipe = resolve_recipe(recipe, registry);
  set_estimate(job, recipe, registry);
  Mesh mesh = load_recipe_mesh(job.recipe["mesh"], base_dir, job.mesh_source, job.warnings, &job.attributes);
  job = build_job(std::move(job), std::move(mesh), registry, base_dir);
  set_polish(job, recipe, registry);
  return job;
}

Job make_job(const json& recipe, const Registry& registry, Mesh mesh, const std::string& mesh_source) {
  json r = recipe.is_object() ? recipe : json::object();
  if (!r.contains("mesh")) r["mesh"] = mesh_source;
  Job job;
  job.recipe = resolve_recipe(r, registry);
  set_estimate(job, r, registry);
  job.mesh_source = mesh_source;
  job = build_job(std::move(job), std::move(mesh), registry, ".");
  set_polish(job, r, registry);
  return job;
}

Fields result_fields(const Problem& problem, const OptimizerOptions& options, const RunReport& report,
                     const std::vector<Vec3>& input_positions) {
  Fields f;
  const int it = report.iterations.empty() ? 0 : report.iterations.back().iteration - 1;
  std::vector<double> w(problem.terms().size());
  for (size_t t = 0; t < w.size(); ++t)
    w[t] = problem.terms()[t].weight.at(it) *
           options.class_weight[static_cast<int>(problem.terms()[t].row_class)].at(it);
  std::vector<double> e;
  problem.vertex_energy(RowClass::target, w, e);
  f.add_vertex("target_energy", e);
  f.add_vertex("quality", e);
  problem.vertex_energy(RowClass::fairness, w, e);
  f.add_vertex("fairness_energy", e);
  problem.vertex_energy(RowClass::hard, w, e);
  f.add_vertex("hard_energy", e);
  const auto p = problem.model_positions();
  std::vector<double> d(p.size());
  for (size_t v = 0; v < p.size(); ++v) d[v] = (p[v] - input_positions[v]).norm();
  f.add_vertex("displacement", d);
  problem.term_fields(f);
  return f;
}

namespace {
json energies_json(const Energies& e) {
  json j = {{"total", e.total}, {"hard", e.hard}, {"fairness", e.fairness}, {"target", e.target}};
  if (e.damping != 0) j["damping"] = e.damping;
  return j;
}
}  // namespace

json iteration_json(const IterationRecord& it, const std::vector<std::string>& term_names) {
  json j;
  j["iteration"] = it.iteration;
  if (it.polish) j["polish"] = true;
  j["energy"] = energies_json(it.energy);
  j["max_target"] = it.max_target;
  j["step"] = it.step;
  j["eps"] = it.eps;
  if (it.mu > 0) j["mu"] = it.mu;
  j["motion"] = it.normal_motion ? "normal" : "full";
  if (it.relaxed) j["relaxed"] = true;
  if (it.convex) j["convex"] = true;
  if (std::isfinite(it.gain)) j["gain"] = it.gain;
  j["shift"] = it.shift;
  j["retries"] = it.retries;
  if (it.retries > 0 || it.rejected_indefinite > 0)
    j["rejected"] = {{"energy", it.rejected_energy},
                     {"fold", it.rejected_fold},
                     {"nonfinite", it.rejected_nonfinite},
                     {"indefinite", it.rejected_indefinite},
                     {"collapse", it.rejected_collapse}};
  j["min_area_ratio"] = it.min_area_ratio;
  j["time"] = {{"evaluate", it.time.evaluate}, {"assemble", it.time.assemble}, {"factorize", it.time.factorize},
               {"solve", it.time.solve}, {"total", it.time.total}};
  json te = json::object();
  for (size_t t = 0; t < it.term_energy.size() && t < term_names.size(); ++t) te[term_names[t]] = it.term_energy[t];
  j["term_energy"] = te;
  json mj = json::object();
  for (const auto& m : it.metrics) mj[m.name] = m.value;
  j["metrics"] = mj;
  return j;
}

std::string iteration_progress_line(const IterationRecord& r, int max_iterations) {
  const auto sci = [](double v) { return fmt::format("{:.3e}", v); };
  const std::string counter = r.polish ? fmt::format("polish {:>4}", r.iteration)
                                       : fmt::format("iter {:>4}/{}", r.iteration, max_iterations);
  std::string line = fmt::format("{}  total {}  hard {}  fairness {}  target {}  step {:.2e}  {:.3f} s", counter,
                                 sci(r.energy.total), sci(r.energy.hard), sci(r.energy.fairness),
                                 sci(r.energy.target), r.step, r.time.total);
  for (const auto& m : r.metrics) line += fmt::format("  {} {:.3e}", m.name, m.value);
  return line;
}

json history_json(const RunReport& r, const Mesh& mesh) {
  json h;
  h["converged"] = r.converged;
  h["termination"] = to_string(r.termination);
  h["reason"] = r.reason;
  h["rejected"] = {{"energy", r.rejected_energy},
                   {"fold", r.rejected_fold},
                   {"nonfinite", r.rejected_nonfinite},
                   {"indefinite", r.rejected_indefinite},
                   {"collapse", r.rejected_collapse}};
  if (!r.blocking_faces.empty()) h["blocking_faces"] = r.blocking_faces;
  if (r.motion_switch_iteration > 0)
    h["motion_switch"] = {{"iteration", r.motion_switch_iteration}, {"reason", r.motion_switch_reason}};
  h["analyze_count"] = r.analyze_count;
  h["mesh"] = {{"vertices", mesh.num_vertices()}, {"edges", mesh.num_edges()}, {"faces", mesh.num_faces()},
               {"interior_vertices", mesh.num_interior_vertices()}};
  h["initial"] = energies_json(r.initial);
  h["initial"]["max_target"] = r.initial_max_target;
  for (const auto& m : r.initial_metrics) h["initial"]["metrics"][m.name] = m.value;
  h["best"] = energies_json(r.best);
  h["best"]["max_target"] = r.best_max_target;
  for (const auto& m : r.best_metrics) h["best"]["metrics"][m.name] = m.value;
  h["best_iteration"] = r.best_iteration;
  h["seconds"] = r.seconds;
  h["setup_seconds"] = r.setup_seconds;
  h["problem"] = {{"unknowns", r.unknowns}, {"free_unknowns", r.free_unknowns}, {"rows", r.rows},
                  {"jacobian_nnz", r.jacobian_nnz}, {"hessian_nnz", r.hessian_nnz}};
  h["solver"] = {{"factor_nnz", r.solver.factor_nnz}, {"ordering", r.solver.ordering},
                 {"analyze_count", r.solver.analyze_count}, {"factorize_count", r.solver.factorize_count},
                 {"eliminated", r.solver.eliminated}, {"factor_flops", r.solver.factor_flops}};
  h["solver"]["reused"] = r.solver.reused;
  h["solver"]["reuse_applications"] = r.solver.reuse_applications;
  h["solver"]["reuse_renewed"] = r.solver.reuse_renewed;
  h["solver"]["name"] = r.solver_name;
  h["solver"]["reason"] = r.solver_reason;
  h["solver"]["factor_estimate_mib"] = r.factor_estimate_mib;
  h["solver"]["memory_budget_mib"] = r.memory_budget_mib;
  if (r.solver.total_iterations > 0) h["solver"]["cg_iterations"] = r.solver.total_iterations;
  if (r.solver.lines > 0) h["solver"]["lines"] = r.solver.lines;
  json terms = json::array();
  for (size_t t = 0; t < r.term_names.size(); ++t) terms.push_back({{"name", r.term_names[t]}, {"class", r.term_classes[t]}});
  h["terms"] = terms;
  json its = json::array();
  for (const auto& it : r.iterations) its.push_back(iteration_json(it, r.term_names));
  h["iterations"] = its;
  return h;
}

std::string history_csv(const RunReport& r) {
  std::string s = "iteration,total,hard,fairness,target,max_target,step,eps,shift,retries,min_area_ratio,"
                  "time_evaluate,time_assemble,time_factorize,time_solve,time_total\n";
  s += fmt::format("0,{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},,,,,,,,,,\n", r.initial.total, r.initial.hard,
                   r.initial.fairness, r.initial.target, r.initial_max_target);
  for (const auto& it : r.iterations)
    s += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{},{:.17g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n",
                     it.iteration, it.energy.total, it.energy.hard, it.energy.fairness, it.energy.target,
                     it.max_target, it.step, it.eps, it.shift, it.retries, it.min_area_ratio, it.time.evaluate,
                     it.time.assemble, it.time.factorize, it.time.solve, it.time.total);
  return s;
}

}  // namespace kappa
