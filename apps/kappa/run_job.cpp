// Running a job: progress line, outputs written atomically, the final statement.
#include "run_job.h"
#include "interrupt.h"

#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>
#include <kappa/report.h>

#include <fmt/format.h>

#include <cctype>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <unistd.h>

namespace kappa::cli {

namespace {

std::string sci(double v) { return fmt::format("{:.3e}", v); }

bool stderr_is_terminal() {
  static const bool tty = isatty(fileno(stderr));
  return tty;
}

}  // namespace

void check_outputs(const std::vector<OutputPath>& outputs, const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  // The same file however it is spelled ("./a.obj", "sub/../a.obj", a symbolic link).
  auto identity = [](const std::string& p) {
    std::error_code ec;
    const fs::path c = fs::weakly_canonical(fs::absolute(p), ec);
    return ec ? fs::absolute(p).lexically_normal() : c;
  };
  std::vector<std::pair<fs::path, const OutputPath*>> seen;
  for (const OutputPath& o : outputs) {
    if (o.path.empty()) continue;
    const std::string name = fmt::format("{} '{}'", o.option, o.path);
    fs::path p(o.path);
    if (o.kind == OutputPath::folder && !p.has_filename()) p = p.parent_path();  // "report/" is the folder report
    std::string ext = p.extension().string();
    for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    switch (o.kind) {
      case OutputPath::mesh:
        if (ext != ".obj" && ext != ".off" && ext != ".ply" && ext != ".stl")
          throw InputError(name + ": a mesh is written as .obj, .off, .ply or .stl");
        break;
      case OutputPath::fields:
        if (ext != ".ply") throw InputError(name + ": fields are written as .ply (the only format that holds them)");
        break;
      case OutputPath::json:
        if (ext != ".json") throw InputError(name + ": this output is JSON; name it .json");
        break;
      case OutputPath::png:
        if (ext != ".png") throw InputError(name + ": the output must be a .png file");
        break;
      case OutputPath::folder: break;
    }
    std::error_code ec;
    const bool exists = fs::exists(p, ec);
    if (o.kind == OutputPath::folder) {
      if (exists && !fs::is_directory(p, ec)) throw InputError(name + ": it exists and is not a folder");
    } else if (exists && fs::is_directory(p, ec)) {
      throw InputError(name + ": it is a folder");
    }
    // The folder the output is written in (a report's own folder, if it exists).
    const fs::path dir = o.kind == OutputPath::folder && exists ? p
                         : p.has_parent_path()                 ? p.parent_path()
                                                               : fs::path(".");
    if (!fs::is_directory(dir, ec)) throw InputError(fmt::format("{}: folder '{}' does not exist", name, dir.string()));
    if (::access(dir.c_str(), W_OK | X_OK) != 0)
      throw InputError(fmt::format("{}: folder '{}' is not writable", name, dir.string()));
    const fs::path id = identity(o.path);
    for (const auto& [other, by] : seen)
      if (other == id)
        throw InputError(fmt::format("{} and {} name the same file '{}'; every output needs its own", by->option,
                                     o.option, o.path));
    for (const auto& in : inputs)
      if (!in.empty() && identity(in) == id)
        throw InputError(fmt::format("{}: it is the input '{}'; write the result elsewhere", name, in));
    seen.emplace_back(id, &o);
  }
}

std::vector<OutputPath> recipe_outputs(const std::string& mesh, const std::string& fields, const std::string& history,
                                       const std::string& report, bool cli) {
  return {{mesh, OutputPath::mesh, cli ? "-o" : "output.mesh"},
          {fields, OutputPath::fields, cli ? "--fields" : "output.fields"},
          {history, OutputPath::json, cli ? "--history" : "output.history"},
          {report, OutputPath::folder, cli ? "--report" : "output.report"}};
}

void progress_phase(const RunSettings& settings, const std::string& text) {
  if (settings.quiet) return;
  if (stderr_is_terminal() && !settings.verbose)
    std::fprintf(stderr, "\rkappa: %s\033[K", text.c_str());
  else
    std::fprintf(stderr, "kappa: %s\n", text.c_str());
  std::fflush(stderr);
}

int run_job(Job& job, const RunSettings& settings) {
  using Clock = std::chrono::steady_clock;
  Problem& problem = *job.problem;
  const Mesh& mesh = problem.mesh();
  for (const auto& w : job.warnings) std::fprintf(stderr, "kappa: warning: %s\n", w.c_str());
  if (mesh.num_faces() == 0)
    throw RunFailure(kExitEmptyMesh, fmt::format("{}: the mesh has no faces (an empty file, or not a mesh); "
                                                 "nothing was written", job.mesh_source));

  // The commands check their outputs before reading the mesh; this covers every caller.
  check_outputs(recipe_outputs(job.outputs.mesh, job.outputs.fields, job.outputs.history, job.outputs.report, false),
                {job.mesh_source});

  // A report's pictures and fields follow one connectivity from input to result.
  if (job.recipe.contains("remesh") && !job.outputs.report.empty())
    throw InputError("a report cannot follow a remeshing run yet (the connectivity changes); drop \"remesh\" "
                     "(--remesh) or the report; nothing was written");

  // SIGINT / SIGTERM end the loop with the best iterate, which is written below.
  job.options.interrupt = install_interrupt_handlers();

  const bool live = stderr_is_terminal() && !settings.verbose && !settings.quiet;
  const bool lines = !settings.quiet && !live;  // a log: phases and iterations as lines
  const int max_it = job.options.max_iterations;
  auto last_line = Clock::now();
  auto progress = [&](const IterationRecord& r, const Problem&) {
    if (settings.quiet) return;
    const auto now = Clock::now();
    // Without a terminal: every iteration, at most one line every 10 s (the first always).
    if (lines && !settings.verbose && r.iteration > 1 && now - last_line < std::chrono::seconds(10)) return;
    last_line = now;
    const std::string line = iteration_progress_line(r, max_it);
    if (live)
      std::fprintf(stderr, "\r%s\033[K", line.c_str());
    else
      std::fprintf(stderr, "%s\n", line.c_str());
    std::fflush(stderr);
  };
  // A report needs the initial state and snapshots of a few iterations.
  std::optional<ReportBuilder> report_builder;
  if (!job.outputs.report.empty()) {
    report_builder.emplace(problem, job.options);
    report_builder->capture_initial(problem);
  }
  progress_phase(settings, fmt::format("optimising: |V| {}, |F| {}, {} rows; at most {} iterations (the first "
                                       "includes the symbolic analysis)",
                                       mesh.num_vertices(), mesh.num_faces(), problem.num_rows(), max_it));
  last_line = Clock::now();
  auto on_iteration = [&](const IterationRecord& r, const Problem& p) {
    progress(r, p);
    if (report_builder && !r.polish) report_builder->on_iteration(r, p);  // snapshots of the run's own problem
  };
  const JobRun run = execute_job(job, !job.outputs.fields.empty() || report_builder.has_value(), on_iteration);
  const Mesh& result_mesh = job.problem->mesh();  // a new mesh after remeshing
  const RunReport& report = run.report;
  const auto& positions = run.positions;
  const std::optional<Fields>& fields = run.fields;
  const RunEstimate& estimate = run.estimate;
  if (live) std::fprintf(stderr, "\r\033[K");
  const bool interrupted = report.termination == Termination::interrupted;
  switch (run.defect) {
    case RunDefect::none: break;
    case RunDefect::non_finite: throw RunFailure(kExitNonFinite, run.defect_message + "; nothing was written");
    case RunDefect::solver_failure: throw RunFailure(kExitSolverFailure, run.defect_message + "; nothing was written");
    case RunDefect::no_progress: throw RunFailure(kExitNoProgress, run.defect_message + "; nothing was written");
    case RunDefect::no_improvement:
      throw RunFailure(kExitNoImprovement, run.defect_message + "; nothing was written");
    case RunDefect::runaway: throw RunFailure(kExitRunaway, run.defect_message + "; nothing was written");
  }
  if (report.best_iteration == 0 && !report.iterations.empty() && report.termination != Termination::converged)
    std::fprintf(stderr,
                 "kappa: warning: the result is the input: none of the %zu accepted iterations has a lower energy "
                 "(measured with the last weights) than the input\n",
                 report.iterations.size());
  if (interrupted) progress_phase(settings, "interrupted; writing the best iterate");

  // The input's colours, UVs and normals go to the outputs (the connectivity is the
  // input's); what an output's format cannot hold, or the input had beyond them, is
  // named in one notice line each.
  // After remeshing there is nothing to carry them on.
  const VertexAttributes no_attributes;
  const VertexAttributes& attributes = run.remesh.empty() ? job.attributes : no_attributes;
  if (!run.remesh.empty() && !job.attributes.empty())
    std::fprintf(stderr, "kappa: note: the input's %s were dropped: remeshing changed the vertices\n",
                 job.attributes.names().c_str());
  std::vector<std::string> written;
  auto note_dropped = [&](const std::string& out) {
    const std::string missing = attributes_not_written(out, attributes);
    if (!missing.empty())
      std::fprintf(stderr, "kappa: note: %s cannot hold the input's %s; they were dropped\n", out.c_str(),
                   missing.c_str());
  };
  if (!job.outputs.mesh.empty()) {
    write_mesh(job.outputs.mesh, result_mesh, positions, {}, attributes);
    note_dropped(job.outputs.mesh);
    written.push_back(job.outputs.mesh);
  }
  if (!job.outputs.fields.empty()) {
    write_mesh(job.outputs.fields, result_mesh, positions, *fields, attributes);
    note_dropped(job.outputs.fields);
    written.push_back(job.outputs.fields);
  }
  if (!written.empty() && !attributes.dropped.empty()) {
    std::string d;
    for (const auto& x : attributes.dropped) d += (d.empty() ? "" : "; ") + x;
    std::fprintf(stderr, "kappa: note: not carried from %s to the result: %s\n", job.mesh_source.c_str(), d.c_str());
  }
  auto history = [&] { return job_history_json(job, run); };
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
    in.result_fields = *fields;
    in.extra_rows.push_back({estimate.quantity + " estimated by " + estimate.method, estimate.initial,
                             estimate.result});
    in.extra_rows.push_back({estimate.quantity + " estimated by " + estimate.method + ", median",
                             estimate.initial_median, estimate.result_median});
    report_index = report_builder->write(job.outputs.report, report, mesh, in).front();
    written.push_back(job.outputs.report.ends_with('/') ? job.outputs.report : job.outputs.report + "/");
  }

  const std::string cls = job.recipe.value("class", std::string("custom recipe"));
  std::printf("kappa: %s on %s (|V| %d, |E| %d, |F| %d)\n", cls.c_str(), job.mesh_source.c_str(),
              result_mesh.num_vertices(), result_mesh.num_edges(), result_mesh.num_faces());
  if (!run.remesh.empty())
    std::printf("  connectivity changed: remeshed %zu times (every %d iterations); |V| %d -> %d, |F| %d -> %d\n",
                run.remesh.size(), job.recipe["remesh"]["every"].get<int>(), run.remesh.front().vertices_before,
                result_mesh.num_vertices(), run.remesh.front().faces_before, result_mesh.num_faces());
  std::printf("  %s%s\n", report.converged ? "" : "not converged: ", report.reason.c_str());
  if (job.start.method != "input")
    std::printf("  start: %s\n", job.start.used ? job.start.reason.c_str()
                                               : ("the input (the " + job.start.method + " start is not used: " + job.start.reason + ")").c_str());
  if (!run.polish.reason.empty())
    std::printf("  polish: %s\n", run.polish.reason.c_str());
  std::printf("  energy  total %s -> %s  (hard %s, fairness %s, target %s; max target per vertex %s)\n",
              sci(job.start.used ? job.start.energy_input : report.initial.total).c_str(), sci(report.best.total).c_str(), sci(report.best.hard).c_str(),
              sci(report.best.fairness).c_str(), sci(report.best.target).c_str(),
              sci(report.best_max_target).c_str());
  for (size_t k = 0; k < report.best_metrics.size(); ++k) {
    const auto& m = report.best_metrics[k];
    const auto& initial = job.start.used ? job.start.input_metrics : report.initial_metrics;  // the input's
    const double before = k < initial.size() ? initial[k].value : NAN;
    std::printf("  %s  %s -> %s\n", m.name.c_str(), sci(before).c_str(), sci(m.value).c_str());
  }
  std::printf("  target estimated by %s: %s initial %s -> result %s (median %s -> %s)\n", estimate.method.c_str(),
              estimate.quantity.c_str(), sci(estimate.initial).c_str(), sci(estimate.result).c_str(),
              sci(estimate.initial_median).c_str(), sci(estimate.result_median).c_str());
  if (estimate.worse())
    std::printf("  warning: %s by %s rose in the median and the area-weighted mean (%s -> %s): the result meets %s "
                "its energy's own discretisation, not the class by this independent estimate (docs/surface-classes.md, "
                "\"When the estimates disagree\")\n",
                estimate.quantity.c_str(), estimate.method.c_str(), sci(estimate.initial_area_weighted).c_str(),
                sci(estimate.result_area_weighted).c_str(), report.converged ? "(converged)" : "at best");
  if (const TargetCheck& t = run.target; !t.source.empty() && !report.converged)
    std::printf("  target check (%s): %s %s %s -> %s, %s\n", t.source.c_str(), t.name.c_str(), t.statistic.c_str(),
                sci(t.initial).c_str(), sci(t.result).c_str(), t.improved ? "improved" : "not improved");
  const int n_it = static_cast<int>(report.iterations.size());
  const double polish_seconds = run.polish.ran ? run.polish.report.seconds : 0.0;  // in report.seconds
  std::printf("  best iterate %d of %d iterations, %.3f s (%.4f s per iteration%s), symbolic analysis %dx\n",
              report.best_iteration, n_it, report.seconds,
              n_it ? (report.seconds - polish_seconds - report.setup_seconds) / n_it : 0.0,
              run.polish.ran ? fmt::format("; the polish {:.3f} s", polish_seconds).c_str() : "",
              report.analyze_count);
  if (!report.solver_reason.empty()) std::printf("  solver %s\n", report.solver_reason.c_str());
  if (report.solver.reused > 0)
    std::printf("  factor reuse: %lld of %lld matrices solved on an earlier factor (%lld preconditioner applications; "
                "%lld renewed mid-solve)\n",
                static_cast<long long>(report.solver.reused),
                static_cast<long long>(report.solver.reused + report.solver.factorize_count -
                                       report.solver.reuse_renewed),
                static_cast<long long>(report.solver.reuse_applications),
                static_cast<long long>(report.solver.reuse_renewed));
  if (!written.empty()) {
    std::string w;
    for (const auto& p : written) w += (w.empty() ? "" : ", ") + p;
    std::printf("  wrote %s\n", w.c_str());
  }
  if (!report_index.empty()) std::printf("  report %s\n", report_index.c_str());
  std::fflush(stdout);
  if (interrupted) {
    std::fprintf(stderr, "kappa: interrupted (%s): wrote the best iterate (iteration %d)\n",
                 interrupt_signal() == SIGTERM ? "SIGTERM" : "SIGINT", report.best_iteration);
    return kExitInterrupted;
  }
  return settings.strict && !report.converged ? kExitNotConverged : kExitSuccess;
}

}  // namespace kappa::cli
