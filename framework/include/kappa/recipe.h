#pragma once
// Recipes: JSON documents that name the mesh, the terms with parameters and weights,
// the solver, the stopping rules and the outputs (docs/recipes.md has the format).
// A surface class is a recipe fragment registered by a plugin; a recipe naming a class
// starts from it and overrides or adds terms.
#include <kappa/export.h>
#include <kappa/curvature.h>
#include <kappa/fields.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/problem.h>
#include <kappa/registry.h>
#include <kappa/remesh.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API RecipeOutputs {
  std::string mesh, fields, history, report;
};

// A recipe resolved against the registry, ready to run.
struct KAPPA_API Job {
  nlohmann::json recipe;                 // the resolved recipe (class merged, defaults filled)
  std::string mesh_source;               // file path or "generated cylinder ..."
  std::unique_ptr<Problem> problem;
  OptimizerOptions options;
  RecipeOutputs outputs;
  std::vector<std::string> warnings;     // from loading the mesh
  VertexAttributes attributes;           // colours, UVs, normals of the input file, for the outputs
  // What the run reports as its target estimate: the recipe's "estimate" if it names one,
  // else the class's own quantity (SurfaceClassInfo::estimate), else the class recipe's
  // "estimate", else "H". `estimate_params`: the class's number parameters as the run uses
  // them (empty without a class).
  TargetQuantity estimate;
  std::string estimate_source;           // "recipe" or "class"
  std::map<std::string, double> estimate_params;
  // Which estimators the estimate may use: not the shape operator where the recipe has the
  // shape_operator term, whose operator the run drives to its target itself.
  TargetEstimateOptions estimate_options;
  // The same recipe's problem on another mesh (the terms created and set up again): what
  // a remeshing run ("remesh" in the recipe) continues on. Set by make_job; it refers to
  // the registry make_job was given, which must outlive the job.
  std::function<std::unique_ptr<Problem>(Mesh)> rebuild_problem;
  // The recipe's "start" as applied to the problem (apply_start): the run's first iterate.
  StartReport start;
  // The recipe's "polish" (docs/recipes.md, key `polish`): the second run that starts from a
  // converged result, as a job on that mesh (set by make_job where the recipe has one and
  // its "when" holds; it refers to the registry make_job was given). `polish_skipped` says
  // why a recipe's polish will not run ("" where it will or where there is none).
  std::function<Job(Mesh)> make_polish;
  std::string polish_skipped;
};

// Builds a mesh from a recipe's "mesh" value: a path string, {"file": path}, or
// {"generate": shape, ...shape parameters, "quad", "perturb", "seed"}.
// Relative paths are relative to base_dir.
// {"generate": SHAPE, params..., "quad", "perturb", "perturb_mode", "seed"} as a ShapeSpec.
struct ShapeSpec;
KAPPA_API ShapeSpec shape_spec_from_json(const nlohmann::json& mesh);
// The file a recipe's "mesh" value names, joined to base_dir when relative ("" for a
// generated shape); RecipeError for a malformed value.
KAPPA_API std::string recipe_mesh_path(const nlohmann::json& mesh, const std::string& base_dir);
// A path a recipe stores, as read from base_dir: joined to it when relative, normalised.
KAPPA_API std::string recipe_file_path(const std::string& file, const std::string& base_dir);
// Replaces every non-empty file parameter (ParamSpec::file) of a resolved recipe's terms
// by map(value): make_job reads them from the recipe's folder, `--recipe-out` writes them
// relative to the written recipe's folder. The mesh path is not touched.
KAPPA_API void map_recipe_files(nlohmann::json& resolved, const Registry& registry,
                                const std::function<std::string(const std::string&)>& map);
// `attributes` (may be null) receives the vertex attributes of a file (none for a generated shape).
KAPPA_API Mesh load_recipe_mesh(const nlohmann::json& mesh, const std::string& base_dir, std::string& description,
                      std::vector<std::string>& warnings, VertexAttributes* attributes = nullptr);

// Arrays and objects in a recipe nest at most this deep (RecipeError beyond).
constexpr int kMaxRecipeDepth = 64;

// A recipe's text as JSON: a UTF-8 byte order mark is skipped, a syntax error is a
// RecipeError "SOURCE: line L, column C: ...", nesting beyond kMaxRecipeDepth is an error
// naming its line and column (before the parser sees it).
KAPPA_API nlohmann::json parse_recipe_text(const std::string& text, const std::string& source);

// The optimizer options of a resolved recipe ("solver", "stop", "weights").
KAPPA_API OptimizerOptions options_from_recipe(const nlohmann::json& resolved);

// Merges the class fragment (if "class" is given), checks every key, fills defaults.
// Throws RecipeError naming the key by its JSON path and listing the valid choices or
// the allowed range (OptimizerOptions::is_valid).
KAPPA_API nlohmann::json resolve_recipe(const nlohmann::json& recipe, const Registry& registry);

// Resolves, loads the mesh, instantiates the terms, sets the problem up. Relative paths
// of the mesh and of file parameters are read from base_dir (job.recipe keeps them as
// given).
KAPPA_API Job make_job(const nlohmann::json& recipe, const Registry& registry, const std::string& base_dir = ".");
// The same on a mesh given by the caller (the Python module's arrays, the test kit's
// run_class): the recipe's "mesh" is not read (it may be absent; it is set to
// `mesh_source` then), no attributes; `mesh_source` names the mesh in messages.
KAPPA_API Job make_job(const nlohmann::json& recipe, const Registry& registry, Mesh mesh,
                       const std::string& mesh_source = "mesh built in code");

// Per-vertex fields of the current state of a job's problem: energies per class,
// displacement from the input (model units).
KAPPA_API Fields result_fields(const Problem& problem, const OptimizerOptions& options, const RunReport& report,
                     const std::vector<Vec3>& input_positions);

// The history document (contract: converged, reason, analyze_count, mesh {vertices, edges,
// faces}, iterations [{energy {total, hard, fairness, target}, max_target, step,
// time {evaluate, assemble, factorize, solve, total}}], plus more).
KAPPA_API nlohmann::json history_json(const RunReport& report, const Mesh& mesh);
// One entry of the history's "iterations" (term_energy keyed by `term_names`, the
// problem's terms in order): what kappa.optimize(progress=...) passes per iteration.
KAPPA_API nlohmann::json iteration_json(const IterationRecord& record, const std::vector<std::string>& term_names);
// The progress line of `kappa optimize` for one iteration of at most `max_iterations`
// ("iter    3/100  total ...  step ...  0.012 s", then the metrics), no newline.
KAPPA_API std::string iteration_progress_line(const IterationRecord& record, int max_iterations);
KAPPA_API std::string history_csv(const RunReport& report);

// The target estimate every run reports (run summary "target estimated by <method>", the
// history's "paraboloid"): curvature_target_estimate of the recipe's "estimate" quantity
// (default "H") with its parameter (or the number term parameter "parameter_from" names).
struct KAPPA_API RunEstimate {
  std::string quantity = "H";
  double parameter = 0.0;
  double initial = NAN, result = NAN;  // of the input and of the result (model units)
  double initial_area_weighted = NAN, result_area_weighted = NAN;  // TargetEstimate::area_weighted
  double initial_median = NAN, result_median = NAN;                // TargetEstimate::median
  // The result reads more than 1% above the input in both the median and the area-weighted
  // mean: a run that meets its energy's own discrete condition (a converged one too) while
  // the independent estimator sees the surface get further from the class (cgc's fitted
  // K = c on a surface that wrinkles at the scale of one ring; docs/surface-classes.md,
  // "When the estimates disagree"); against a target c (H - c, K - c) not where the result's
  // median is within 1% of c. The summary warns; the history's `paraboloid.worse`.
  bool worse() const;
  std::string method;                  // the estimator used (target_estimate_method)
};

// Why a finished run has no result to give (the CLI's exit statuses 6, 5, 7 and 8), in the
// order they are checked: a non-finite coordinate, energy, metric or field; the linear
// solver failed; no step was accepted (every one rejected) although iterations were asked
// for and the run was neither interrupted nor converged at the start; the run ended
// without converging (iteration limit, stalled, degenerate, diverged) and its target
// (TargetCheck) is no better than the input's.
enum class RunDefect { none, non_finite, solver_failure, no_progress, no_improvement, runaway };

// A result with a boundary whose bounding-box diagonal exceeds this multiple of the
// input's ran away (an energy unbounded below, e.g. cmc with a mean curvature no cap on
// the boundary can have): no result, whatever the target estimate says
// (RunDefect::runaway). Closed surfaces are not checked: they may grow to their class's
// size legitimately (cgc with K = c becomes a sphere of radius 1 / sqrt(c)).
inline constexpr double kRunawayGrowth = 100.0;

// What a run's target is and whether the result improved it (the history's
// "target_check"; docs/recipes.md, "When a run does not converge"), in this order:
// - "metric": the recipe's convergence metrics (stop.metrics, e.g. planar's
//   planarity_max), as the terms report them; improved when every one is lower than the
//   input's or at its tolerance;
// - "estimate": the run's target estimate (RunEstimate, e.g. |H| for minimal) weighted by
//   the vertex areas (TargetEstimate::area_weighted); improved when the result's is lower
//   than the input's (or zero);
// - "energy": the total energy, where neither exists (no valid vertex to estimate at).
struct TargetCheck {
  std::string source;                   // "metric", "estimate" or "energy"
  std::string name;                     // the metric's name, the estimate's quantity, "energy"
  std::string statistic;                // "value", "area-weighted mean" or "total"
  double initial = NAN, result = NAN;   // of the input and of the result
  bool improved = false;
};

// One remeshing between rounds of a run with "remesh" (the history's "remesh" entries).
struct RemeshRound {
  int iteration = 0;                    // iterations done before it
  int vertices_before = 0, faces_before = 0;
  int vertices = 0, edges = 0, faces = 0;  // of the new mesh
  double edge_length = 0;               // the target L (model units)
  RemeshStats stats;
  double seconds = 0;                   // remeshing and setting the problem up again
};

// One optimisation of a job (execute_job).
struct JobRun {
  RunReport report;
  std::vector<Vec3> input;      // the mesh's positions before the run
  std::vector<Vec3> positions;  // model positions of the best iterate
  std::optional<Fields> fields; // result_fields, when asked for
  RunEstimate estimate;
  TargetCheck target;
  RunDefect defect = RunDefect::none;
  std::string defect_message;   // one line naming the defect, "" for none
  // With "remesh": the remeshings, in order (empty: the connectivity is the input's). The
  // positions and fields are then of the last mesh (job.problem->mesh()), `input` stays
  // the input's, and the fields' displacement is measured from the last remeshed mesh.
  std::vector<RemeshRound> remesh;
  // The polish stage (Job::make_polish): whether it ran, whether its result was taken
  // (only a converged polish is), why, and its own run (iterations, energies of its terms).
  struct Polish {
    bool ran = false, used = false;
    std::string reason;  // what happened to it; empty where the recipe has no polish
    RunReport report;
    std::vector<std::string> term_names;  // the polish problem's terms, for its iterations
  } polish;
};

// Optimises the job's problem (optimize() with job.options and `on_iteration`), then
// computes the fields (if with_fields or always when they exist), the estimate of the
// result and the defect check above. The problem is left at the best iterate. Throws
// RecipeError for a bad "estimate.parameter_from".
// With the recipe's "remesh" {every, edge_length, sweeps}: rounds of at most `every`
// iterations (schedules continued across rounds, OptimizerOptions::schedule_offset), each
// followed by remesh_isotropic and job.rebuild_problem, until a round ends other than by
// its iteration limit (or stalled after some progress) or stop.max_iterations are spent;
// job.problem is then the last round's, and the report's iterations are concatenated
// (numbered across rounds), its best iterate the last round's.
// With a "polish" (Job::make_polish) and a converged run: the polish job on the result;
// its best iterate becomes the result if it converged (JobRun::polish), and the fields,
// estimate and checks are of that result. Its iterations reach `on_iteration` with
// IterationRecord::polish set, numbered from 1, with the polish's problem.
KAPPA_API JobRun execute_job(Job& job, bool with_fields, const IterationCallback& on_iteration = {});

// The history of a run (`kappa optimize --history`): history_json plus the resolved
// "recipe", "mesh_source" and the estimate as "paraboloid" {quantity, parameter, initial,
// result, method}.
KAPPA_API nlohmann::json job_history_json(const Job& job, const JobRun& run);

}  // namespace kappa
