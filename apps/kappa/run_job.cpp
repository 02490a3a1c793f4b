// Running a job: progress line, outputs written atomically, the final statement.
#include "commands.h"

#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>

namespace kappa::cli {

namespace {

std::string sci(double v) { return fmt::format("{:.3e}", v); }

// The recipe's "estimate" (default quantity "H"): quantity and parameter for
// paraboloid_target_estimate; "parameter_from" names a term parameter of the recipe.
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
  for (const std::string* p : {&job.outputs.mesh, &job.outputs.fields, &job.outputs.history}) {
    if (p->empty()) continue;
    const auto dir = std::filesystem::path(*p).parent_path();
    std::error_code ec;
    if (!dir.empty() && !std::filesystem::is_directory(dir, ec))
      throw InputError(fmt::format("cannot write '{}': folder '{}' does not exist", *p, dir.string()));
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
  const double estimate_initial =
      paraboloid_target_estimate(mesh, problem.model_positions(), estimate_quantity, estimate_parameter);
  RunReport report = optimize(problem, job.options, progress);
  if (tty && !settings.verbose) std::fprintf(stderr, "\r\033[K");

  const auto positions = problem.model_positions();
  for (const auto& p : positions)
    if (!p.allFinite()) throw SolverError("the result has non-finite coordinates; nothing was written");
  const double estimate_result = paraboloid_target_estimate(mesh, positions, estimate_quantity, estimate_parameter);

  std::vector<std::string> written;
  if (!job.outputs.mesh.empty()) {
    write_mesh(job.outputs.mesh, mesh, positions);
    written.push_back(job.outputs.mesh);
  }
  if (!job.outputs.fields.empty()) {
    write_mesh(job.outputs.fields, mesh, positions, result_fields(problem, job.options, report, input));
    written.push_back(job.outputs.fields);
  }
  if (!job.outputs.history.empty()) {
    auto h = history_json(report, mesh);
    h["recipe"] = job.recipe;
    h["mesh_source"] = job.mesh_source;
    h["paraboloid"] = {{"quantity", estimate_quantity}, {"parameter", estimate_parameter},
                       {"initial", estimate_initial}, {"result", estimate_result}};
    write_file_atomically(job.outputs.history, h.dump(1) + "\n");
    written.push_back(job.outputs.history);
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
  std::printf("  target estimated by the osculating paraboloid: %s initial %s -> result %s\n",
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
  return settings.strict && !report.converged ? 3 : 0;
}

}  // namespace kappa::cli
