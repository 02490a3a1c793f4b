// One optimisation of a job and its history, shared by the CLI (apps/kappa/run_job.cpp)
// and the Python module (python/kappa_module.cpp).
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/recipe.h>

#include <fmt/format.h>

#include <cmath>

namespace kappa {

namespace {

// The first non-finite value of the result, described; "" when everything is finite.
std::string first_non_finite(const std::vector<Vec3>& positions, const RunReport& report, const Fields* fields) {
  for (size_t v = 0; v < positions.size(); ++v)
    if (!positions[v].allFinite()) return fmt::format("coordinates of vertex {}", v);
  const Energies& e = report.best;
  for (const auto& [name, value] : {std::pair{"total", e.total}, std::pair{"hard", e.hard},
                                    std::pair{"fairness", e.fairness}, std::pair{"target", e.target}})
    if (!std::isfinite(value)) return fmt::format("the {} energy ({})", name, value);
  for (const auto& m : report.best_metrics)
    if (!std::isfinite(m.value)) return fmt::format("the metric {} ({})", m.name, m.value);
  if (fields)
    for (const auto* list : {&fields->vertex, &fields->face})
      for (const auto& f : *list)
        for (size_t i = 0; i < f.values.size(); ++i)
          if (!std::isfinite(f.values[i]))
            return fmt::format("the field {} at {} {} ({})", f.name, list == &fields->vertex ? "vertex" : "face", i,
                               f.values[i]);
  return "";
}

}  // namespace

JobRun execute_job(Job& job, bool with_fields, const IterationCallback& on_iteration) {
  Problem& problem = *job.problem;
  const Mesh& mesh = problem.mesh();
  JobRun run;
  // The quantity is chosen once, by make_job (Job::estimate).
  run.estimate.quantity = job.estimate.name;
  run.estimate.parameter = job.estimate.parameter;
  run.input = mesh.positions();
  const TargetEstimate initial = curvature_target_estimate(mesh, problem.model_positions(), job.estimate);
  run.estimate.initial = initial.value;
  run.estimate.method = initial.method;
  run.report = optimize(problem, job.options, on_iteration);
  const RunReport& report = run.report;
  run.positions = problem.model_positions();
  if (with_fields) run.fields = result_fields(problem, job.options, report, run.input);

  const bool interrupted = report.termination == Termination::interrupted;
  if (const std::string bad = first_non_finite(run.positions, report, run.fields ? &*run.fields : nullptr);
      !bad.empty()) {
    run.defect = RunDefect::non_finite;
    run.defect_message = fmt::format("the result is not finite ({}; {})", bad, report.reason);
  } else if (report.termination == Termination::solver_failure) {
    run.defect = RunDefect::solver_failure;
    run.defect_message = fmt::format("{} (iteration {})", report.reason, report.iterations.size() + 1);
  } else if (report.iterations.empty() && job.options.max_iterations > 0 && !interrupted &&
             report.termination != Termination::converged) {
    // Every step rejected: the "result" would be the input, which is no result. A run
    // asked for zero iterations, one that starts converged, or an interrupted one is not this.
    run.defect = RunDefect::no_progress;
    run.defect_message = fmt::format("no step improved the input ({})", report.reason);
  }
  if (run.defect == RunDefect::none)
    run.estimate.result = curvature_target_estimate(mesh, run.positions, job.estimate).value;
  return run;
}

nlohmann::json job_history_json(const Job& job, const JobRun& run) {
  auto h = history_json(run.report, job.problem->mesh());
  h["recipe"] = job.recipe;
  h["mesh_source"] = job.mesh_source;
  const RunEstimate& e = run.estimate;
  h["paraboloid"] = {{"quantity", e.quantity}, {"parameter", e.parameter}, {"initial", e.initial},
                     {"result", e.result}, {"method", e.method}, {"source", job.estimate_source}};
  if (!job.estimate_params.empty()) h["paraboloid"]["class_parameters"] = job.estimate_params;
  return h;
}

}  // namespace kappa
