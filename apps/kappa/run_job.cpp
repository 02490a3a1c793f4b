// Running a job: progress line, outputs written atomically, the final statement.
#include "run_job.h"

#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>
#include <kappa/report.h>

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <unistd.h>

namespace kappa::cli {

namespace {

std::string sci(double v) { return fmt::format("{:.3e}", v); }

// The recipe's "estimate" (default quantity "H"): quantity and parameter for
// curvature_target_estimate; "parameter_from" names a term parameter of the recipe.
std::pair<std::string, double> estimate_setting(const nlohmann::json& recipe) {
  const auto e = recipe.value("estimate", nlohmann::json::object());
  const std::string quantity = e.value("quantity", std::string("H"));
  double parameter = e.value("parameter", 0.0);
  if (e.contains("parameter_from") && !e.contains("parameter")) {
    const auto key = e["parameter_from"].get<std::string>();
    bool found = false;
    for (const auto& t : recipe.value("terms", nlohmann::json::array()))
      if (t.contains("params") && t["params"].contains(key) && t["params"][key].is_number()) {
        parameter = t["params"][key].get<double>();
        found = true;
        break;
      }
    if (!found) throw RecipeError("'estimate.parameter_from': no term of this recipe has a number parameter '" + key + "'");
  }
  return {quantity, parameter};
}

}  // namespace

int run_job(Job& job, const RunSettings& settings) {
  Problem& problem = *job.problem;
  const Mesh& mesh = problem.mesh();
  const std::vector<Vec3> input = mesh.positions();
  for (const auto& w : job.warnings) std::fprintf(stderr, "kappa: warning: %s\n", w.c_str());

  // Refuse early if an output folder does not exist, before spending the time.
  for (const std::string* p : {&job.outputs.mesh, &job.outputs.fields, &job.outputs.history, &job.outputs.report}) {
    if (p->empty()) continue;
    const auto dir = std::filesystem::path(*p).parent_path();
    std::error_code ec;
    if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
      throw InputError(fmt::format("cannot write '{}': folder '{}' does not exist", *p, dir.string()));
  }

  if (!job.outputs.report.empty()) {
    std::error_code ec;
    if (std::filesystem::exists(job.outputs.report, ec) && !std::filesystem::is_directory(job.outputs.report, ec))
      throw InputError(fmt::format("cannot write the report into '{}': it exists and is not a folder",
                                   job.outputs.report));
  }

  const bool tty = isatty(fileno(stderr));
  const int max_it = job.options.max_iterations;
  auto progress = [&](const IterationRecord& r, const Problem&) {
    const std::string line = fmt::format(
        "iter {:>4}/{}  total {}  hard {}  fairness {}  target {}  step {:.2e}  {:.3f} s", r.iteration, max_it,
        sci(r.energy.total), sci(r.energy.hard), sci(r.energy.fairness), sci(r.energy.target), r.step,
        r.time.total);
    std::string metrics;
    for (const auto& m : r.metrics) metrics += fmt::format("  {} {:.3e}", m.name, m.value);
    if (settings.verbose)
      std::fprintf(stderr, "%s%s\n", line.c_str(), metrics.c_str());
    else if (tty)
      std::fprintf(stderr, "\r%s%s\033[K", line.c_str(), metrics.c_str());
  };
  const auto [estimate_quantity, estimate_parameter] = estimate_setting(job.recipe);
  const TargetEstimate estimate_initial_run =
      curvature_target_estimate(mesh, problem.model_positions(), estimate_quantity, estimate_parameter);
  const double estimate_initial = estimate_initial_run.value;
  const std::string& estimate_method = estimate_initial_run.method;
  // A report needs the initial state and snapshots of a few iterations.
  std::optional<ReportBuilder> report_builder;
  if (!job.outputs.report.empty()) {
    report_builder.emplace(problem, job.options);
    report_builder->capture_initial(problem);
  }
  auto on_iteration = [&](const IterationRecord& r, const Problem& p) {
    progress(r, p);
    if (report_builder) report_builder->on_iteration(r, p);
  };
  RunReport report = optimize(problem, job.options, on_iteration);
  if (tty && !settings.verbose) std::fprintf(stderr, "\r\033[K");

  const auto positions = problem.model_positions();
  for (const auto& p : positions)
    if (!p.allFinite()) throw SolverError("the result has non-finite coordinates; nothing was written");
  const double estimate_result =
      curvature_target_estimate(mesh, positions, estimate_quantity, estimate_parameter).value;

  std::vector<std::string> written;
  if (!job.outputs.mesh.empty()) {
    write_mesh(job.outputs.mesh, mesh, positions);
    written.push_back(job.outputs.mesh);
  }
  if (!job.outputs.fields.empty()) {
    write_mesh(job.outputs.fields, mesh, positions, result_fields(problem, job.options, report, input));
    written.push_back(job.outputs.fields);
  }
  auto history = [&] {
    auto h = history_json(report, mesh);
    h["recipe"] = job.recipe;
    h["mesh_source"] = job.mesh_source;
    h["paraboloid"] = {{"quantity", estimate_quantity}, {"parameter", estimate_parameter},
                       {"initial", estimate_initial}, {"result", estimate_result}, {"method", estimate_method}};
    return h;
  };
  if (!job.outputs.history.empty()) {
    write_file_atomically(job.outputs.history, history().dump(1) + "\n");
    written.push_back(job.outputs.history);
  }
  std::string report_index;
  if (report_builder) {
    report_builder->capture_result(problem, report);
    ReportInputs in;
    in.title = "kappa: " + job.recipe.value("class", std::string("custom recipe"));
    in.description = job.recipe.value("description", std::string());
    in.description += (in.description.empty() ? "" : ". ") + std::string("Mesh: ") + job.mesh_source + ".";
    in.history = history();
    in.result_fields = result_fields(problem, job.options, report, input);
    in.extra_rows.push_back({estimate_quantity + " estimated by " + estimate_method, estimate_initial,
                             estimate_result});
    report_index = report_builder->write(job.outputs.report, report, mesh, in).front();
    written.push_back(job.outputs.report + "/");
  }

  const std::string cls = job.recipe.value("class", std::string("custom recipe"));
  std::printf("kappa: %s on %s (|V| %d, |E| %d, |F| %d)\n", cls.c_str(), job.mesh_source.c_str(),
              mesh.num_vertices(), mesh.num_edges(), mesh.num_faces());
  std::printf("  %s%s\n", report.converged ? "" : "not converged: ", report.reason.c_str());
  std::printf("  energy  total %s -> %s  (hard %s, fairness %s, target %s; max target per vertex %s)\n",
              sci(report.initial.total).c_str(), sci(report.best.total).c_str(), sci(report.best.hard).c_str(),
              sci(report.best.fairness).c_str(), sci(report.best.target).c_str(),
              sci(report.best_max_target).c_str());
  for (size_t k = 0; k < report.best_metrics.size(); ++k) {
    const auto& m = report.best_metrics[k];
    const double before = k < report.initial_metrics.size() ? report.initial_metrics[k].value : NAN;
    std::printf("  %s  %s -> %s\n", m.name.c_str(), sci(before).c_str(), sci(m.value).c_str());
  }
  std::printf("  target estimated by %s: %s initial %s -> result %s\n", estimate_method.c_str(),
              estimate_quantity.c_str(), sci(estimate_initial).c_str(), sci(estimate_result).c_str());
  const int n_it = static_cast<int>(report.iterations.size());
  std::printf("  best iterate %d of %d iterations, %.3f s (%.4f s per iteration), symbolic analysis %dx\n",
              report.best_iteration, n_it, report.seconds,
              n_it ? (report.seconds - report.setup_seconds) / n_it : 0.0, report.analyze_count);
  if (!written.empty()) {
    std::string w;
    for (const auto& p : written) w += (w.empty() ? "" : ", ") + p;
    std::printf("  wrote %s\n", w.c_str());
  }
  if (!report_index.empty()) std::printf("  report %s\n", report_index.c_str());
  return settings.strict && !report.converged ? 3 : 0;
}

}  // namespace kappa::cli
