// libFuzzer: the recipe parser and resolver (framework/src/recipe/recipe.cpp) with a
// registry filled in-process: two terms with parameters of each type and a class whose
// fragment sets terms, weights, a schedule, solver and stop. Bytes are a recipe's text;
// parse_recipe_text and resolve_recipe either succeed or throw kappa::Error (one line
// naming the key); any other exception, a crash or a sanitizer report is a finding.
#include <kappa/error.h>
#include <kappa/recipe.h>
#include <kappa/generate.h>
#include <kappa/registry.h>
#include <kappa/term.h>

#include <cstdint>

namespace {

kappa::Registry make_registry() {
  using nlohmann::json;
  kappa::Registry r;
  auto none = [](const json&) -> std::unique_ptr<kappa::Term> { return nullptr; };
  r.add_term({"area", kappa::RowClass::target, "area (fuzz)",
              {{"H", 0.0, "a number"}, {"rings", 1, "an integer"}, {"fixed", true, "a bool"},
               {"boundary", "fixed", "a string"}, {"list", json::array(), "a list"}},
              none});
  r.add_term({"fair", kappa::RowClass::fairness, "fairness (fuzz)", {{"H", 0.0, "shared with area"}}, none});
  r.add_class({"minimal", "a class (fuzz)",
               json::parse(R"({"terms": [{"term": "area", "weight": {"from": 1, "to": 1e-3, "iterations": 10}},
                                         {"term": "fair", "params": {"H": 1}}],
                               "weights": {"fairness": {"piecewise": [[0, 1], [5, 0.1]]}},
                               "solver": {"eps": 1e-3, "motion": "full"},
                               "stop": {"max_iterations": 50, "metrics": {"area": 1e-6}}})"),
               {{"H", 0.0, "mean curvature"}}});
  return r;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const kappa::Registry registry = make_registry();
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const nlohmann::json recipe = kappa::parse_recipe_text(text, "fuzz.json");
    const nlohmann::json resolved = kappa::resolve_recipe(recipe, registry);
    (void)kappa::options_from_recipe(resolved);
    (void)kappa::recipe_mesh_path(resolved["mesh"], "base");
    if (resolved["mesh"].is_object() && resolved["mesh"].contains("generate"))
      (void)kappa::shape_spec_from_json(resolved["mesh"]);
    (void)resolved.dump();
  } catch (const kappa::Error&) {
  }
  return 0;
}
