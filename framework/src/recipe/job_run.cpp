// One optimisation of a job and its history, shared by the CLI (apps/kappa/run_job.cpp)
// and the Python module (python/kappa_module.cpp).
#include <kappa/curvature.h>
#include <kappa/error.h>
#include <kappa/recipe.h>

#include <kappa/geometry.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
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

double surface_area(const Mesh& mesh, const std::vector<Vec3>& positions) {
  double a = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) a += 0.5 * face_vector_area2(mesh, positions.data(), f).norm();
  return a;
}

// Appends round `r` (which began after `done` iterations) to the run's report `total`.
void append_round(RunReport& total, RunReport r, int done) {
  for (auto& it : r.iterations) it.iteration += done;
  if (done == 0 && total.iterations.empty()) {
    total = std::move(r);
    return;
  }
  total.iterations.insert(total.iterations.end(), r.iterations.begin(), r.iterations.end());
  total.converged = r.converged;
  total.termination = r.termination;
  total.reason = r.reason;
  total.rejected_energy += r.rejected_energy;
  total.rejected_fold += r.rejected_fold;
  total.rejected_nonfinite += r.rejected_nonfinite;
  total.rejected_indefinite += r.rejected_indefinite;
  total.rejected_collapse += r.rejected_collapse;
  total.blocking_faces = r.blocking_faces;
  if (total.motion_switch_iteration == 0 && r.motion_switch_iteration > 0) {
    total.motion_switch_iteration = r.motion_switch_iteration + done;
    total.motion_switch_reason = r.motion_switch_reason;
  }
  total.analyze_count += r.analyze_count;
  total.best_iteration = done + r.best_iteration;
  total.best = r.best;
  total.best_max_target = r.best_max_target;
  total.best_metrics = r.best_metrics;
  total.seconds += r.seconds;
  total.setup_seconds += r.setup_seconds;
  total.solver = r.solver;
  total.solver_name = r.solver_name;
  total.solver_reason = r.solver_reason;
  total.factor_estimate_mib = r.factor_estimate_mib;
  total.memory_budget_mib = r.memory_budget_mib;
  total.unknowns = r.unknowns;
  total.free_unknowns = r.free_unknowns;
  total.rows = r.rows;
  total.jacobian_nnz = r.jacobian_nnz;
  total.hessian_nnz = r.hessian_nnz;
}

// The rounds of a run with "remesh" (execute_job). `round_start`: the positions the last
// round began from (on the last mesh).
RunReport optimize_with_remeshing(Job& job, const IterationCallback& on_iteration, std::vector<RemeshRound>& rounds,
                                  std::vector<Vec3>& round_start) {
  using Clock = std::chrono::steady_clock;
  const nlohmann::json& rm = job.recipe["remesh"];
  const int every = rm["every"].get<int>();
  const double fixed_length = rm["edge_length"].get<double>();
  const int sweeps = rm["sweeps"].get<int>();
  const double settle = rm["settle"].get<double>();
  for (int f = 0; f < job.problem->mesh().num_faces(); ++f)
    if (job.problem->mesh().face_degree(f) != 3)
      throw InputError(fmt::format("'remesh' needs a triangle mesh; face {} of {} has {} vertices", f,
                                   job.mesh_source, job.problem->mesh().face_degree(f)));
  const std::vector<Vec3> p0 = job.problem->model_positions();
  const double area0 = surface_area(job.problem->mesh(), p0);
  const double length0 = mean_edge_length(job.problem->mesh(), p0.data());
  const int budget = job.options.max_iterations;
  RunReport total;
  int done = 0, last_round_limit = 0;
  // Once remeshing has settled (a round's best energy within `settle` of the previous
  // round's), the rest of the budget is one last round on the current mesh: the remesher
  // keeps flipping and collapsing a few edges every time, and a run that restarts every
  // `every` iterations cannot meet its convergence tolerances.
  bool last_round = false;
  double previous_energy = NAN;
  int settled_at = 0;
  std::string remesh_failure;
  for (;;) {
    OptimizerOptions o = job.options;
    o.max_iterations = last_round_limit = last_round ? budget - done : std::min(every, budget - done);
    o.schedule_offset = done;
    round_start = job.problem->model_positions();
    IterationCallback hook;
    if (on_iteration)
      hook = [&on_iteration, done](const IterationRecord& r, const Problem& p) {
        IterationRecord numbered = r;
        numbered.iteration += done;
        on_iteration(numbered, p);
      };
    RunReport r = optimize(*job.problem, o, hook);
    const Termination t = r.termination;
    const int n = static_cast<int>(r.iterations.size());
    append_round(total, std::move(r), done);
    done += n;
    // A round that used its iterations, or stalled after some progress (a fold or a
    // collapsing face that new connectivity may resolve), goes on after remeshing.
    const bool go_on = done < budget && n > 0 &&
                       (t == Termination::iteration_limit || t == Termination::stalled || t == Termination::degenerate);
    if (!go_on || last_round) break;
    const double energy = total.best.total;
    if (settle > 0 && t == Termination::iteration_limit && std::isfinite(previous_energy) &&
        std::abs(energy - previous_energy) <= settle * std::abs(previous_energy)) {
      last_round = true;
      settled_at = done;
      continue;
    }
    previous_energy = energy;
    const auto start = Clock::now();
    const Mesh& mesh = job.problem->mesh();
    const std::vector<Vec3> p = job.problem->model_positions();
    RemeshRound round;
    round.iteration = done;
    round.vertices_before = mesh.num_vertices();
    round.faces_before = mesh.num_faces();
    round.edge_length = fixed_length > 0 ? fixed_length : length0 * std::sqrt(surface_area(mesh, p) / area0);
    Mesh next;
    try {
      next = remesh_isotropic(mesh, p, {round.edge_length, sweeps, 0.5}, &round.stats);
    } catch (const Error& e) {
      // E.g. a face the remesher left degenerate: the rest of the budget is one last
      // round on the current mesh, as after settling.
      remesh_failure = fmt::format("; remeshing at iteration {} failed ({}), the run went on without remeshing", done,
                                   e.what());
      last_round = true;
      continue;
    }
    round.vertices = next.num_vertices();
    round.edges = next.num_edges();
    round.faces = next.num_faces();
    job.problem = job.rebuild_problem(std::move(next));
    round.seconds = std::chrono::duration<double>(Clock::now() - start).count();
    total.seconds += round.seconds;
    rounds.push_back(round);
  }
  // The last round's limit is its share of the run's; the run's is stop.max_iterations.
  const std::string round_limit = fmt::format("iteration limit {} reached", last_round_limit);
  if (total.termination == Termination::iteration_limit && total.reason.starts_with(round_limit))
    total.reason = fmt::format("iteration limit {} reached", budget) + total.reason.substr(round_limit.size());
  if (!rounds.empty())
    total.reason += fmt::format(" (remeshed {} times, the last at iteration {}: |V| {} -> {}{})", rounds.size(),
                                rounds.back().iteration, rounds.front().vertices_before, rounds.back().vertices,
                                settled_at > 0 ? fmt::format("; settled at iteration {}", settled_at) : "");
  total.reason += remesh_failure;
  return total;
}

// The value of metric `name` in `list` (NaN if it is not there).
double metric_value(const std::vector<Metric>& list, const std::string& name) {
  for (const Metric& m : list)
    if (m.name == name) return m.value;
  return NAN;
}

// TargetCheck (kappa/recipe.h) of a finished run.
TargetCheck check_target(const Job& job, const JobRun& run) {
  TargetCheck t;
  const RunReport& report = run.report;
  if (!job.options.metric_tolerance.empty()) {
    t.source = "metric";
    t.statistic = "value";
    t.improved = true;
    for (const Metric& tol : job.options.metric_tolerance) {
      const double before = metric_value(job.start.used ? job.start.input_metrics : report.initial_metrics, tol.name);
      const double after = metric_value(report.best_metrics, tol.name);
      const bool better = after < before || after <= tol.value;
      // The first metric that did not improve, else the first one, names the check.
      if (t.name.empty() || (t.improved && !better)) {
        t.name = tol.name;
        t.initial = before;
        t.result = after;
      }
      t.improved = t.improved && better;
    }
    return t;
  }
  const RunEstimate& e = run.estimate;
  // The area-weighted mean, not the plain one: on irregular real meshes a few vertices
  // with tiny cells carry most of the plain mean (docs/recipes.md, "When a run does not
  // converge").
  if (std::isfinite(e.initial_area_weighted) && std::isfinite(e.result_area_weighted)) {
    t.source = "estimate";
    t.statistic = "area-weighted mean";
    t.name = e.quantity;
    t.initial = e.initial_area_weighted;
    t.result = e.result_area_weighted;
    t.improved = t.result < t.initial || t.result <= 0;
    return t;
  }
  t.source = "energy";
  t.statistic = "total";
  t.name = "energy";
  t.initial = job.start.used ? job.start.energy_input : report.initial.total;
  t.result = report.best.total;
  t.improved = report.best.total < t.initial;
  return t;
}

// The polish stage of a converged run (Job::make_polish): a job of the polish recipe on
// the result, whose best iterate becomes the result only if it converged with finite
// positions. Its time counts in the run's seconds.
void run_polish(Job& job, JobRun& run, const IterationCallback& on_iteration) {
  JobRun::Polish& polish = run.polish;
  Problem& problem = *job.problem;
  Mesh mesh = problem.mesh();
  mesh.positions() = problem.model_positions();
  Job pj = job.make_polish(std::move(mesh));
  pj.options.interrupt = job.options.interrupt;  // Ctrl-C ends the polish too (its result is then not used)
  polish.ran = true;
  for (const auto& t : pj.problem->terms()) polish.term_names.push_back(t.name);
  IterationCallback hook;
  if (on_iteration)
    hook = [&on_iteration](const IterationRecord& r, const Problem& p) {
      IterationRecord marked = r;
      marked.polish = true;
      on_iteration(marked, p);
    };
  polish.report = optimize(*pj.problem, pj.options, hook);
  run.report.seconds += polish.report.seconds;
  const RunReport& pr = polish.report;
  const std::vector<Vec3> p = pj.problem->model_positions();
  const bool finite = std::all_of(p.begin(), p.end(), [](const Vec3& q) { return q.allFinite(); });
  if (pr.termination != Termination::converged || !finite || pr.iterations.empty()) {
    polish.reason = pr.iterations.empty() && pr.termination == Termination::converged
                        ? "nothing to polish: " + pr.reason
                        : fmt::format("not used (the result is the run's): {}", finite ? pr.reason : "not finite");
    return;
  }
  problem.set_model_positions(p);
  problem.reinitialize();
  const int last = run.report.iterations.empty() ? 0 : run.report.iterations.back().iteration;
  problem.refresh(last);
  problem.evaluate(last);
  polish.used = true;
  polish.reason = fmt::format("{} iteration{}, {:.3g} s: {}", pr.iterations.size(), pr.iterations.size() == 1 ? "" : "s",
                              pr.seconds, pr.reason);
}

}  // namespace

JobRun execute_job(Job& job, bool with_fields, const IterationCallback& on_iteration) {
  JobRun run;
  // The quantity is chosen once, by make_job (Job::estimate).
  run.estimate.quantity = job.estimate.name;
  run.estimate.parameter = job.estimate.parameter;
  run.input = job.problem->mesh().positions();
  // Of the input, also where the run starts elsewhere (Job::start): what the user gave is
  // what the result is measured against.
  const TargetEstimate initial = curvature_target_estimate(
      job.problem->mesh(), job.start.used ? job.problem->mesh().positions() : job.problem->model_positions(),
      job.estimate, job.estimate_options);
  run.estimate.initial = initial.value;
  run.estimate.initial_area_weighted = initial.area_weighted;
  run.estimate.initial_median = initial.median;
  run.estimate.method = initial.method;
  std::vector<Vec3> round_start;
  if (job.recipe.contains("remesh"))
    run.report = optimize_with_remeshing(job, on_iteration, run.remesh, round_start);
  else
    run.report = optimize(*job.problem, job.options, on_iteration);
  if (job.make_polish && run.report.termination == Termination::converged) {
    run_polish(job, run, on_iteration);
  } else if (job.recipe.contains("polish") && job.recipe["polish"].is_object()) {
    run.polish.reason = !job.polish_skipped.empty() ? "not run: " + job.polish_skipped
                                                    : "not run: the run did not converge";
  }
  Problem& problem = *job.problem;  // the last round's with "remesh"
  const Mesh& mesh = problem.mesh();
  const RunReport& report = run.report;
  run.positions = problem.model_positions();
  if (with_fields) run.fields = result_fields(problem, job.options, report, run.remesh.empty() ? run.input : round_start);

  const bool interrupted = report.termination == Termination::interrupted;
  if (const std::string bad = first_non_finite(run.positions, report, run.fields ? &*run.fields : nullptr);
      !bad.empty()) {
    run.defect = RunDefect::non_finite;
    run.defect_message = fmt::format("the result is not finite ({}; {})", bad, report.reason);
  } else if (report.termination == Termination::solver_failure) {
    run.defect = RunDefect::solver_failure;
    run.defect_message = fmt::format("{} (iteration {})", report.reason, report.iterations.size() + 1);
  } else if (const double d0 = bounding_box_diagonal(run.input), d1 = bounding_box_diagonal(run.positions);
             !mesh.boundary_loops().empty() && d1 > kRunawayGrowth * d0) {
    // The target estimate cannot see this: a cmc balloon's |H - c| may well fall a little.
    // Only with a boundary: a closed surface may legitimately grow to its class's size
    // (cgc with K = c becomes a sphere of radius 1 / sqrt(c) from any size).
    run.defect = RunDefect::runaway;
    run.defect_message =
        fmt::format("the surface ran away: its bounding box diagonal grew from {:.4g} to {:.4g} (more than {:g} "
                    "times), so the energy has no minimum near the input ({}); a surface of this class with these "
                    "parameters may not exist for this boundary",
                    d0, d1, kRunawayGrowth, report.reason);
  } else if (report.iterations.empty() && job.options.max_iterations > 0 && !interrupted &&
             report.termination != Termination::converged) {
    // Every step rejected: the "result" would be the input, which is no result. A run
    // asked for zero iterations, one that starts converged, or an interrupted one is not this.
    run.defect = RunDefect::no_progress;
    run.defect_message = fmt::format("no step improved the input ({})", report.reason);
  }
  if (run.defect != RunDefect::none) return run;
  const TargetEstimate result = curvature_target_estimate(mesh, run.positions, job.estimate, job.estimate_options);
  run.estimate.result = result.value;
  run.estimate.result_area_weighted = result.area_weighted;
  run.estimate.result_median = result.median;
  run.target = check_target(job, run);
  // A run that cannot converge in its budget gives a result only where it got closer to
  // its target than the input was (docs/recipes.md, "When a run does not converge").
  // Zero iterations asked for, or "stop": {"require_improvement": false}, is not checked.
  const auto stop = job.recipe.find("stop");
  const bool required = job.options.max_iterations > 0 &&
                        (stop == job.recipe.end() || stop->value("require_improvement", true));
  if (required && !report.converged && !interrupted && !run.target.improved) {
    const TargetCheck& t = run.target;
    run.defect = RunDefect::no_improvement;
    const bool estimate = t.source == "estimate";
    const std::string what = estimate ? fmt::format("{} estimated by {}, area-weighted mean", t.name, run.estimate.method)
                             : t.source == "metric" ? "the metric " + t.name
                                                    : std::string("the total energy");
    const std::string median = estimate ? fmt::format("; the median {:.4g} -> {:.4g}", run.estimate.initial_median,
                                                      run.estimate.result_median)
                                        : std::string();
    run.defect_message =
        fmt::format("not converged: {}; and the target did not improve: {} {:.4g} -> {:.4g} (input -> best "
                    "iterate {}{})",
                    report.reason, what, t.initial, t.result, report.best_iteration, median);
  }
  return run;
}

bool RunEstimate::worse() const {
  const auto above = [](double before, double after) {
    return std::isfinite(before) && std::isfinite(after) && after > 1.01 * before;
  };
  // Against a target c (H - c, K - c) a result within 1% of c is not worse, however it
  // compares with an input that was closer still (cgc on a unit hemisphere: 2.5e-4 ->
  // 1.6e-3, the one-ring fit's own error).
  if (parameter != 0 && std::abs(result_median) < 0.01 * std::abs(parameter)) return false;
  return above(initial_median, result_median) && above(initial_area_weighted, result_area_weighted);
}

nlohmann::json job_history_json(const Job& job, const JobRun& run) {
  auto h = history_json(run.report, job.problem->mesh());
  h["recipe"] = job.recipe;
  h["mesh_source"] = job.mesh_source;
  const RunEstimate& e = run.estimate;
  h["paraboloid"] = {{"quantity", e.quantity}, {"parameter", e.parameter}, {"initial", e.initial},
                     {"result", e.result}, {"method", e.method}, {"source", job.estimate_source},
                     {"initial_area_weighted", e.initial_area_weighted},
                     {"result_area_weighted", e.result_area_weighted},
                     {"initial_median", e.initial_median},
                     {"result_median", e.result_median},
                     {"worse", e.worse()}};
  if (!job.estimate_params.empty()) h["paraboloid"]["class_parameters"] = job.estimate_params;
  if (!run.target.source.empty())
    h["target_check"] = {{"source", run.target.source},   {"name", run.target.name},
                         {"statistic", run.target.statistic}, {"initial", run.target.initial},
                         {"result", run.target.result},   {"improved", run.target.improved}};
  const StartReport& st = job.start;
  h["start"] = {{"method", st.method}, {"used", st.used}, {"reason", st.reason}};
  if (st.method != "input")
    h["start"].update({{"moved", st.moved}, {"energy_input", st.energy_input}, {"energy_start", st.energy_start},
                       {"smallest_face", st.smallest_face}, {"folds", st.folds}});
  if (st.method == "dome") h["start"]["height"] = st.height;
  for (const Metric& m : st.input_metrics) h["start"]["input_metrics"][m.name] = m.value;
  if (const JobRun::Polish& pol = run.polish; !pol.reason.empty()) {
    h["polish"] = {{"ran", pol.ran}, {"used", pol.used}, {"reason", pol.reason}};
    if (pol.ran) {
      const RunReport& pr = pol.report;
      nlohmann::json its = nlohmann::json::array();
      for (const auto& it : pr.iterations) its.push_back(iteration_json(it, pol.term_names));
      h["polish"].update({{"converged", pr.converged}, {"termination", to_string(pr.termination)},
                          {"seconds", pr.seconds}, {"energy_initial", pr.initial.total},
                          {"energy_best", pr.best.total}, {"best_iteration", pr.best_iteration},
                          {"iterations", its}});
    }
  }
  if (job.recipe.contains("remesh")) {
    nlohmann::json rounds = nlohmann::json::array();
    for (const RemeshRound& r : run.remesh)
      rounds.push_back({{"iteration", r.iteration}, {"vertices_before", r.vertices_before},
                        {"faces_before", r.faces_before}, {"vertices", r.vertices}, {"edges", r.edges},
                        {"faces", r.faces}, {"edge_length", r.edge_length}, {"splits", r.stats.splits},
                        {"collapses", r.stats.collapses}, {"flips", r.stats.flips}, {"seconds", r.seconds}});
    h["remesh"] = rounds;
  }
  return h;
}

}  // namespace kappa
