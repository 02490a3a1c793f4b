// The guided projection loop (thesis 4.5; DESIGN.md 1 and 6).
#include <kappa/error.h>
#include <kappa/optimizer.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace kappa {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Weights {
  const Problem& problem;
  const OptimizerOptions& options;
  std::vector<double> at(int it) const {
    std::vector<double> w(problem.terms().size());
    for (size_t t = 0; t < w.size(); ++t) {
      const auto& term = problem.terms()[t];
      w[t] = term.weight.at(it) * options.class_weight[static_cast<int>(term.row_class)].at(it);
    }
    return w;
  }
  bool settled(int it) const {
    if (!options.eps.settled(it)) return false;
    for (const auto& s : options.class_weight)
      if (!s.settled(it)) return false;
    for (const auto& term : problem.terms())
      if (!term.weight.settled(it)) return false;
    return true;
  }
};

Energies energies(const Problem& p, const std::vector<double>& sums, const std::vector<double>& w) {
  Energies e;
  for (size_t t = 0; t < sums.size(); ++t) {
    const double v = w[t] * w[t] * sums[t];
    switch (p.terms()[t].row_class) {
      case RowClass::hard: e.hard += v; break;
      case RowClass::fairness: e.fairness += v; break;
      case RowClass::target: e.target += v; break;
    }
  }
  e.total = e.hard + e.fairness + e.target;
  return e;
}

double max_target(const Problem& p, const std::vector<double>& w, std::vector<double>& scratch) {
  p.vertex_energy(RowClass::target, w, scratch);
  double m = 0.0;
  for (double v : scratch) m = std::max(m, v);
  return m;
}

double min_area_ratio(const Problem& p) {
  const auto& a = p.geometry().face_area;
  if (a.empty()) return 1.0;
  double sum = 0.0, lo = std::numeric_limits<double>::infinity();
  for (double v : a) {
    sum += v;
    lo = std::min(lo, v);
  }
  return sum > 0 ? lo / (sum / a.size()) : 0.0;
}

// "" when no tolerance is given or one is not met; otherwise the reason text.
// Throws when a tolerance names a metric no term reports.
std::string metrics_met(const std::vector<Metric>& tolerances, const std::vector<Metric>& metrics) {
  if (tolerances.empty()) return "";
  std::string text;
  bool met = true;
  for (const auto& t : tolerances) {
    const auto it = std::find_if(metrics.begin(), metrics.end(), [&](const Metric& m) { return m.name == t.name; });
    if (it == metrics.end()) {
      std::string names;
      for (const auto& m : metrics) names += (names.empty() ? "" : ", ") + m.name;
      throw RecipeError(fmt::format("stop.metrics names '{}', which no term reports (reported: {})", t.name,
                                    names.empty() ? "none" : names));
    }
    met = met && it->value <= t.value;
    text += fmt::format("{}{} {:.3g} <= {:.3g}", text.empty() ? "" : ", ", t.name, it->value, t.value);
  }
  return met ? text : "";
}

bool all_finite(const std::vector<double>& v) {
  for (double d : v)
    if (!std::isfinite(d)) return false;
  return true;
}

}  // namespace

RunReport optimize(Problem& problem, const OptimizerOptions& options, const IterationCallback& on_iteration) {
  const auto t_start = Clock::now();
  RunReport report;
  for (const auto& t : problem.terms()) {
    report.term_names.push_back(t.name);
    report.term_classes.push_back(to_string(t.row_class));
  }
  report.unknowns = problem.variables().size();
  report.free_unknowns = problem.num_free();
  report.rows = problem.num_rows();
  report.jacobian_nnz = problem.jacobian_nnz();
  report.hessian_nnz = problem.hessian_pattern().nnz();

  auto solver = make_schur_solver(options.solver, problem.elimination_groups());
  if (options.solver.name == "pcg") solver->set_lines(problem.solver_lines());
  solver->analyze(problem.hessian_pattern());

  const Weights weights{problem, options};
  std::vector<double> sums, new_sums, best_sums, vertex_scratch, hx, rhs, dx(problem.num_free());
  std::vector<double> x_prev(problem.x().size()), x_best = problem.x();

  problem.refresh(0);
  problem.evaluate(0);
  problem.term_sums(sums);
  for (size_t t = 0; t < sums.size(); ++t)
    if (!std::isfinite(sums[t]))
      throw InputError(fmt::format("the initial state gives non-finite residuals in term '{}'",
                                   problem.terms()[t].name));
  {
    const auto w0 = weights.at(0);
    report.initial = energies(problem, sums, w0);
    report.initial_max_target = max_target(problem, w0, vertex_scratch);
    problem.metrics(0, report.initial_metrics);
  }
  best_sums = sums;
  report.best_iteration = 0;
  const double area_limit = std::min(options.min_area_ratio, 0.1 * min_area_ratio(problem));
  report.setup_seconds = seconds_since(t_start);

  bool stopped = false;
  if (const std::string met = metrics_met(options.metric_tolerance, report.initial_metrics); !met.empty()) {
    report.converged = true;
    report.reason = "converged: the input already meets the tolerances (" + met + ")";
    stopped = true;
  }
  int above_divergence = 0;
  double eps_state = 0;  // adaptive damping: eps carried to the next iteration
  std::vector<double> predicted_sums;
  double last_rel = std::numeric_limits<double>::quiet_NaN(), last_step = last_rel;
  for (int it = 0; it < options.max_iterations && !stopped; ++it) {
    const auto t_it = Clock::now();
    IterationRecord rec;
    rec.iteration = it + 1;
    const auto w = weights.at(it);
    const Energies e_cur = energies(problem, sums, w);
    double eps = std::max(options.eps.at(it), eps_state);
    bool accepted = false;
    double predicted = 0;
    for (;;) {
      auto t0 = Clock::now();
      problem.assemble(w, eps, hx, rhs);
      rec.time.assemble += seconds_since(t0);
      t0 = Clock::now();
      const FactorResult fr = solver->factorize(hx);
      rec.time.factorize += seconds_since(t0);
      rec.shift = fr.shift;
      if (!fr.ok) {
        report.reason = "linear solver failed: " + fr.message;
        stopped = true;
        break;
      }
      t0 = Clock::now();
      solver->solve(rhs, dx);
      rec.time.solve += seconds_since(t0);
      std::copy(problem.x().begin(), problem.x().end(), x_prev.begin());
      const bool step_ok = all_finite(dx);
      if (step_ok && options.adaptive_damping) {
        problem.predicted_term_sums(dx, predicted_sums);
        predicted = energies(problem, predicted_sums, w).total;
      }
      t0 = Clock::now();
      if (step_ok) {
        problem.apply_step(dx);
        problem.project(it + 1);
        problem.refresh(it + 1);
        problem.evaluate(it + 1);
        problem.term_sums(new_sums);
      }
      rec.time.evaluate += seconds_since(t0);
      const Energies e_new = step_ok ? energies(problem, new_sums, w) : Energies{};
      const double allowed = options.adaptive_damping ? e_cur.total : options.reject_factor * std::max(e_cur.total, 1e-300);
      // Under adaptive damping a step that collapses a face is rejected like one that
      // raises the energy: with more damping (carried to the next iterations) the retry
      // usually keeps the faces; shrinking a face lowers the residuals of rows that are
      // not scale-invariant, so the energy alone allows it. The plain schedule resets eps
      // every iteration, so there a degenerating mesh stops the run instead (below).
      const double area_ratio = step_ok ? min_area_ratio(problem) : 0.0;
      const bool degenerate = options.adaptive_damping && step_ok && area_ratio < area_limit;
      if (step_ok && std::isfinite(e_new.total) && e_new.total <= allowed && !degenerate) {
        accepted = true;
        rec.energy = e_new;
        rec.min_area_ratio = area_ratio;
        if (options.adaptive_damping) {
          const double expected = e_cur.total - predicted;
          rec.gain = expected > 0 ? (e_cur.total - e_new.total) / expected : 1.0;
          eps_state = rec.gain > 0.75 ? eps / 2.0 : (rec.gain < 0.25 ? eps * 2.0 : eps);
        }
        break;
      }
      // Rejected: restore the iterate and its rows, retry with more damping.
      std::copy(x_prev.begin(), x_prev.end(), problem.x().begin());
      problem.refresh(it);
      problem.evaluate(it);
      if (++rec.retries > options.max_retries) {
        report.reason =
            degenerate
                ? fmt::format("stopped: the mesh is degenerating (after {} damped retries at iteration {} the "
                              "smallest face area is {:.2g} of the mean, limit {:.2g}); the best iterate (iteration "
                              "{}) is kept",
                              options.max_retries, it + 1, area_ratio, area_limit, report.best_iteration)
                : fmt::format("diverged: {} damped retries at iteration {} gave no acceptable step (energy {} -> {})",
                              options.max_retries, it + 1, e_cur.total, e_new.total);
        stopped = true;
        break;
      }
      eps *= options.adaptive_damping ? 4.0 : 10.0;
    }
    rec.eps = eps;
    if (!accepted) {
      rec.time.total = seconds_since(t_it);
      break;
    }
    rec.step = problem.max_abs_step(dx);
    rec.max_target = max_target(problem, w, vertex_scratch);
    problem.metrics(it + 1, rec.metrics);
    rec.term_energy.resize(new_sums.size());
    for (size_t t = 0; t < new_sums.size(); ++t) rec.term_energy[t] = w[t] * w[t] * new_sums[t];

    // Best iterate, compared under the weights of this iteration.
    const double best_now = energies(problem, best_sums, w).total;
    if (rec.energy.total <= best_now) {
      std::copy(problem.x().begin(), problem.x().end(), x_best.begin());
      best_sums = new_sums;
      report.best_iteration = it + 1;
    }
    sums.swap(new_sums);

    last_step = rec.step;
    last_rel = std::abs(rec.energy.total - e_cur.total) / std::max(e_cur.total, 1e-300);
    const bool settled = weights.settled(it) && weights.settled(it + 1);
    if (rec.min_area_ratio < area_limit) {
      report.reason = fmt::format(
          "stopped: the mesh is degenerating (smallest face area is {:.2g} of the mean, limit {:.2g}); "
          "the best iterate (iteration {}) is kept",
          rec.min_area_ratio, area_limit, report.best_iteration);
      stopped = true;
    } else if ((above_divergence = rec.energy.total > options.divergence_factor * best_now ? above_divergence + 1 : 0) >=
               options.divergence_patience) {
      report.reason = fmt::format(
          "diverged: for {} iterations the energy (now {:.3g}) exceeded {:g} times that of the best iterate "
          "({:.3g}, iteration {}), which is kept",
          above_divergence, rec.energy.total, options.divergence_factor, best_now, report.best_iteration);
      stopped = true;
    } else if (const std::string met = metrics_met(options.metric_tolerance, rec.metrics); !met.empty()) {
      report.converged = true;
      report.reason = "converged: " + met;
      stopped = true;
    } else if (rec.step < options.step_tol) {
      report.converged = true;
      report.reason = fmt::format("converged: step {:.3g} below {:.3g}", rec.step, options.step_tol);
      stopped = true;
    } else if (settled && last_rel < options.energy_rtol) {
      report.converged = true;
      report.reason = fmt::format("converged: relative energy change {:.3g} below {:.3g}", last_rel,
                                  options.energy_rtol);
      stopped = true;
    }
    if (!stopped &&
        std::find(options.reinitialize_at.begin(), options.reinitialize_at.end(), it + 1) !=
            options.reinitialize_at.end()) {
      problem.reinitialize();
      problem.refresh(it + 1);
      problem.evaluate(it + 1);
      problem.term_sums(sums);
    }
    rec.time.total = seconds_since(t_it);
    report.iterations.push_back(rec);
    if (on_iteration) on_iteration(report.iterations.back(), problem);
  }
  if (report.reason.empty())
    report.reason = fmt::format("iteration limit {} reached (last relative energy change {:.3g}, step {:.3g})",
                                options.max_iterations, last_rel, last_step);

  // Return the best iterate with its rows evaluated.
  std::copy(x_best.begin(), x_best.end(), problem.x().begin());
  const int last = report.iterations.empty() ? 0 : report.iterations.back().iteration;
  problem.refresh(last);
  problem.evaluate(last);
  problem.term_sums(sums);
  const auto w_last = weights.at(std::max(0, last - 1));
  report.best = energies(problem, sums, w_last);
  report.best_max_target = max_target(problem, w_last, vertex_scratch);
  problem.metrics(last, report.best_metrics);
  report.solver = solver->stats();
  report.analyze_count = report.solver.analyze_count;
  report.seconds = seconds_since(t_start);
  return report;
}

}  // namespace kappa
