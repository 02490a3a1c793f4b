#pragma once
// Recipes: JSON documents that name the mesh, the terms with parameters and weights,
// the solver, the stopping rules and the outputs (docs/recipes.md has the format).
// A surface class is a recipe fragment registered by a plugin; a recipe naming a class
// starts from it and overrides or adds terms.
#include <kappa/fields.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/problem.h>
#include <kappa/registry.h>

#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kappa {

struct RecipeOutputs {
  std::string mesh, fields, history, report;
};

// A recipe resolved against the registry, ready to run.
struct Job {
  nlohmann::json recipe;                 // the resolved recipe (class merged, defaults filled)
  std::string mesh_source;               // file path or "generated cylinder ..."
  std::unique_ptr<Problem> problem;
  OptimizerOptions options;
  RecipeOutputs outputs;
  std::vector<std::string> warnings;     // from loading the mesh
  VertexAttributes attributes;           // colours, UVs, normals of the input file, for the outputs
};

// Builds a mesh from a recipe's "mesh" value: a path string, {"file": path}, or
// {"generate": shape, ...shape parameters, "quad", "perturb", "seed"}.
// Relative paths are relative to base_dir.
// {"generate": SHAPE, params..., "quad", "perturb", "perturb_mode", "seed"} as a ShapeSpec.
struct ShapeSpec;
ShapeSpec shape_spec_from_json(const nlohmann::json& mesh);
// The file a recipe's "mesh" value names, joined to base_dir when relative ("" for a
// generated shape); RecipeError for a malformed value.
std::string recipe_mesh_path(const nlohmann::json& mesh, const std::string& base_dir);
// `attributes` (may be null) receives the vertex attributes of a file (none for a generated shape).
Mesh load_recipe_mesh(const nlohmann::json& mesh, const std::string& base_dir, std::string& description,
                      std::vector<std::string>& warnings, VertexAttributes* attributes = nullptr);

// Arrays and objects in a recipe nest at most this deep (RecipeError beyond).
constexpr int kMaxRecipeDepth = 64;

// A recipe's text as JSON: a UTF-8 byte order mark is skipped, a syntax error is a
// RecipeError "SOURCE: line L, column C: ...", nesting beyond kMaxRecipeDepth is an error
// naming its line and column (before the parser sees it).
nlohmann::json parse_recipe_text(const std::string& text, const std::string& source);

// The optimizer options of a resolved recipe ("solver", "stop", "weights").
OptimizerOptions options_from_recipe(const nlohmann::json& resolved);

// Merges the class fragment (if "class" is given), checks every key, fills defaults.
// Throws RecipeError naming the key by its JSON path and listing the valid choices or
// the allowed range (OptimizerOptions::is_valid).
nlohmann::json resolve_recipe(const nlohmann::json& recipe, const Registry& registry);

// Resolves, loads the mesh, instantiates the terms, sets the problem up.
Job make_job(const nlohmann::json& recipe, const Registry& registry, const std::string& base_dir = ".");

// Per-vertex fields of the current state of a job's problem: energies per class,
// displacement from the input (model units).
Fields result_fields(const Problem& problem, const OptimizerOptions& options, const RunReport& report,
                     const std::vector<Vec3>& input_positions);

// The history document (contract: converged, reason, analyze_count, mesh {vertices, edges,
// faces}, iterations [{energy {total, hard, fairness, target}, max_target, step,
// time {evaluate, assemble, factorize, solve, total}}], plus more).
nlohmann::json history_json(const RunReport& report, const Mesh& mesh);
std::string history_csv(const RunReport& report);

}  // namespace kappa
