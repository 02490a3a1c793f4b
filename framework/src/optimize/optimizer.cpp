// The guided projection loop (thesis 4.5; docs/architecture.md, The method and Safeguards).
#include <kappa/error.h>
#include <kappa/optimizer.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <limits>
#include <numbers>

namespace kappa {

const char* to_string(Termination t) {
  switch (t) {
    case Termination::converged: return "converged";
    case Termination::iteration_limit: return "iteration_limit";
    case Termination::stalled: return "stalled";
    case Termination::diverged: return "diverged";
    case Termination::degenerate: return "degenerate";
    case Termination::solver_failure: return "solver_failure";
    case Termination::interrupted: return "interrupted";
  }
  return "unknown";
}

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Weights {
  const Problem& problem;
  const OptimizerOptions& options;
  // Schedules are read at options.schedule_offset + it.
  std::vector<double> at(int it) const {
    it += options.schedule_offset;
    std::vector<double> w(problem.terms().size());
    for (size_t t = 0; t < w.size(); ++t) {
      const auto& term = problem.terms()[t];
      w[t] = term.weight.at(it) * options.class_weight[static_cast<int>(term.row_class)].at(it);
    }
    return w;
  }
  bool settled(int it) const {
    it += options.schedule_offset;
    if (!options.eps.settled(it)) return false;
    for (const auto& s : options.class_weight)
      if (!s.settled(it)) return false;
    // A term without rows or elements (a closed-mesh barrier on an open mesh) adds nothing,
    // so its schedule holds nothing back.
    for (const auto& term : problem.terms())
      if ((term.row_count > 0 || term.element_count > 0) && !term.weight.settled(it)) return false;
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
      case RowClass::damping: e.damping += v; break;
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

// The smallest face area over the mean face area, and over the squared diagonal of the
// bounding box: the measure by which a mesh reader refuses a face as degenerate (at most
// 1e-14; mesh_validate.h). One pass, on every trial step.
struct SmallestFace {
  double of_mean = 1.0, of_diagonal = 1.0;
};
SmallestFace smallest_face(const Problem& p) {
  const auto& a = p.geometry().face_area;
  const int n = p.mesh().num_vertices();
  if (a.empty() || n == 0) return {};
  double sum = 0.0, lo = std::numeric_limits<double>::infinity();
  for (double v : a) {
    sum += v;
    lo = std::min(lo, v);
  }
  const Vec3* x = reinterpret_cast<const Vec3*>(p.x().data());
  Vec3 box_lo = x[0], box_hi = x[0];
  for (int v = 1; v < n; ++v) {
    box_lo = box_lo.cwiseMin(x[v]);
    box_hi = box_hi.cwiseMax(x[v]);
  }
  const double d2 = (box_hi - box_lo).squaredNorm();
  return {sum > 0 ? lo / (sum / a.size()) : 0.0, d2 > 0 ? lo / d2 : 0.0};
}

// The largest normal and the largest tangential part, over the vertices whose three
// coordinates are free, of a vector over the free unknowns in full motion (a step, a
// gradient), against the current vertex normals.
std::pair<double, double> normal_and_tangential_parts(const Problem& p, const std::vector<double>& d_free) {
  double normal_part = 0.0, tangential_part = 0.0;
  const auto& fi = p.free_index();
  const auto& nrm = p.geometry().vertex_normal;
  for (int v = 0; v < p.mesh().num_vertices(); ++v) {
    const int a = fi[3 * v], b = fi[3 * v + 1], c = fi[3 * v + 2];
    if (a < 0 || b < 0 || c < 0) continue;
    const Vec3 d(d_free[a], d_free[b], d_free[c]);
    const double dn = d.dot(nrm[v]);
    normal_part = std::max(normal_part, std::abs(dn));
    tangential_part = std::max(tangential_part, (d - dn * nrm[v]).norm());
  }
  return {normal_part, tangential_part};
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

// Faces whose unit normal turned by more than the angle with cosine `cos_limit` between
// `before` and the problem's current geometry (faces of zero area in either are skipped:
// their normal is undefined).
void folded_faces(const Problem& p, const std::vector<Vec3>& before, double cos_limit, std::vector<int>& out) {
  out.clear();
  const auto& now = p.geometry().face_normal;
  const auto& area = p.geometry().face_area;
  for (size_t f = 0; f < now.size() && f < before.size(); ++f)
    if (area[f] > 0 && before[f].squaredNorm() > 0 && now[f].dot(before[f]) < cos_limit) out.push_back(static_cast<int>(f));
}

// The relative fall of the total energy from `window` accepted iterations back to `now`.
double plateau_fall(const RunReport& report, int window, double now) {
  return (report.iterations[report.iterations.size() - window].energy.total - now) / std::max(std::abs(now), 1e-300);
}

// "faces 12 at (x, y, z), ..." for the first few faces of `faces` (model units).
std::string describe_faces(const Problem& p, const std::vector<int>& faces) {
  std::string s;
  const auto pos = p.model_positions();
  const size_t shown = std::min<size_t>(faces.size(), 5);
  for (size_t k = 0; k < shown; ++k) {
    Vec3 c = Vec3::Zero();
    const auto fv = p.mesh().face_vertices(faces[k]);
    for (int v : fv) c += pos[v];
    c /= static_cast<double>(fv.size());
    s += fmt::format("{}{} at ({:.4g}, {:.4g}, {:.4g})", k ? ", " : "", faces[k], c.x(), c.y(), c.z());
  }
  if (faces.size() > shown) s += fmt::format(" and {} more", faces.size() - shown);
  return s;
}

}  // namespace

// The factor's values (8 bytes per entry of nnz(L)), the solver's copy of the lower matrix
// and the assembled values (8 + 4 + 8 bytes per entry of the pattern); with factor reuse
// also its copy of the current matrix's values and pattern for the stale solves (8 + 4 more).
double factor_memory_mib(const SolverStats& s, std::int64_t pattern_nnz, bool reuse) {
  return (8.0 * static_cast<double>(s.factor_nnz) + (reuse ? 32.0 : 20.0) * static_cast<double>(pattern_nnz)) /
         (1024.0 * 1024.0);
}

// MemAvailable of /proc/meminfo in MiB; 0 when unknown.
double available_memory_mib() {
  std::FILE* f = std::fopen("/proc/meminfo", "r");
  if (!f) return 0.0;
  char line[256];
  double kib = 0.0;
  while (std::fgets(line, sizeof line, f))
    if (std::sscanf(line, "MemAvailable: %lf kB", &kib) == 1) break;
  std::fclose(f);
  return kib / 1024.0;
}

namespace {

// The interval [lo, hi] (or (lo, hi) with open ends) as a message shows it.
std::string interval(double lo, double hi, bool lo_open = false, bool hi_open = false) {
  auto bound = [](double v) {
    return v == std::numeric_limits<double>::infinity() ? std::string("inf") : fmt::format("{:g}", v);
  };
  return fmt::format("{}{}, {}{}", lo_open ? '(' : '[', bound(lo), bound(hi), hi_open ? ')' : ']');
}

}  // namespace

bool OptimizerOptions::is_valid(std::string* error) const {
  constexpr double inf = std::numeric_limits<double>::infinity();
  std::string e;
  auto number = [&](const char* key, double v, double lo, double hi, bool lo_open = false, bool hi_open = false) {
    if (!e.empty()) return;
    const bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
    if (!ok) e = fmt::format("'{}' must be a number in {}, not {}", key, interval(lo, hi, lo_open, hi_open), v);
  };
  auto integer = [&](const char* key, long long v, long long lo, long long hi) {
    if (e.empty() && (v < lo || v > hi)) e = fmt::format("'{}' must be an integer in [{}, {}], not {}", key, lo, hi, v);
  };
  auto schedule = [&](const std::string& key, const Schedule& s) {
    if (e.empty() && !s.within(0, std::numeric_limits<double>::max()))
      e = fmt::format("'{}' must be finite and >= 0 at every iteration (a number or a schedule in [0, inf))", key);
  };
  integer("stop.max_iterations", max_iterations, 0, std::numeric_limits<int>::max());
  integer("schedule_offset", schedule_offset, 0, std::numeric_limits<int>::max());
  number("stop.energy_rtol", energy_rtol, 0, inf, false, true);
  number("energy_atol", energy_atol, 0, inf, false, true);
  number("stop.step_tol", step_tol, 0, inf, false, true);
  integer("stop.plateau_iterations", plateau_iterations, 0, std::numeric_limits<int>::max());
  number("stop.plateau_rtol", plateau_rtol, 0, inf, false, true);
  schedule("solver.eps", eps);
  number("stop.fold_angle", fold_angle, 0, 180);
  for (const int it : reinitialize_at) integer("stop.reinitialize_at", it, 0, std::numeric_limits<int>::max());
  number("stop.reject_factor", reject_factor, 0, inf, false, true);
  // Every retry multiplies eps by 10: beyond 100 of them eps is no longer a number.
  integer("stop.max_retries", max_retries, 0, 100);
  number("stop.min_area_ratio", min_area_ratio, 0, 1, false, true);
  number("stop.divergence_factor", divergence_factor, 1, inf, false, true);
  integer("stop.divergence_patience", divergence_patience, 1, std::numeric_limits<int>::max());
  for (const auto& m : metric_tolerance)
    if (e.empty() && !(std::isfinite(m.value) && m.value >= 0))
      e = fmt::format("'stop.metrics.{}' must be a number in [0, inf), not {}", m.name, m.value);
  number("solver.cg_tolerance", solver.cg_tolerance, 0, 1, true, true);
  integer("solver.cg_max_iterations", solver.cg_max_iterations, 0, std::numeric_limits<int>::max());
  number("solver.max_memory", max_memory_mib, 0, inf, false, true);
  static const char* const class_keys[kRowClassCount] = {"weights.hard", "weights.fairness", "weights.target",
                                                         "weights.damping"};
  for (int c = 0; c < kRowClassCount; ++c) schedule(class_keys[c], class_weight[c]);
  number("damping_min", damping_min, 0, inf, false, true);
  number("damping_start", damping_start, damping_min, damping_max);
  number("damping_max", damping_max, 0, inf, false, true);
  number("solver.motion_switch", motion_switch_rtol, 0, 1);
  number("solver.normal_start", normal_start_rtol, 0, 1);
  number("solver.relax", relax, 0, 1);
  if (error) *error = e;
  return e.empty();
}

RunReport optimize(Problem& problem, const OptimizerOptions& options, const IterationCallback& on_iteration) {
  if (std::string invalid; !options.is_valid(&invalid)) throw InputError(invalid);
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

  // Under adaptive damping the loop raises eps itself when a Newton model is not convex.
  SolverOptions solver_options = options.solver;
  if (options.adaptive_damping) solver_options.shift_on_failure = false;
  // One solver per step subspace (full, normal), each analysed once, on first use.
  std::unique_ptr<LinearSolver> solvers[2];
  const double budget = options.max_memory_mib > 0 ? options.max_memory_mib : 0.8 * available_memory_mib();
  report.memory_budget_mib = budget;
  report.solver_name = solver_options.name == "auto" ? "cholmod" : solver_options.name;
  auto active_solver = [&]() -> LinearSolver& {
    const int k = problem.normal_motion_active() ? 1 : 0;
    if (!solvers[k]) {
      const bool direct = solver_options.name == "auto" || solver_options.name == "cholmod" || solver_options.name == "ldlt";
      solvers[k] = make_schur_solver(solver_options, problem.elimination_groups());
      if (direct && solver_options.reuse) solvers[k] = make_reusing_solver(std::move(solvers[k]));
      if (solver_options.name == "pcg" && k == 0) solvers[k]->set_lines(problem.solver_lines());
      solvers[k]->analyze(problem.solver_pattern());
      if (direct) {
        const double estimate =
            factor_memory_mib(solvers[k]->stats(), problem.solver_pattern().nnz(), solver_options.reuse);
        report.factor_estimate_mib = std::max(report.factor_estimate_mib, estimate);
        const bool fits = !(budget > 0) || estimate <= budget;
        if (solver_options.name == "auto") {
          if (fits) {
            report.solver_reason = budget > 0 ? fmt::format("cholmod: its factor (estimated {:.3g} MiB) fits the memory "
                                                            "budget of {:.3g} MiB",
                                                            estimate, budget)
                                              : "cholmod: the available memory is unknown";
          } else {
            report.solver_reason = fmt::format("pcg: cholmod's factor would need an estimated {:.3g} MiB, over the "
                                               "memory budget of {:.3g} MiB",
                                               estimate, budget);
            report.solver_name = "pcg";
            solver_options.name = "pcg";
            if (!(solver_options.cg_tolerance > 1e-10)) solver_options.cg_tolerance = 1e-4;
            solvers[k] = make_schur_solver(solver_options, problem.elimination_groups());
            if (k == 0) solvers[k]->set_lines(problem.solver_lines());
            solvers[k]->analyze(problem.solver_pattern());
          }
        } else if (!fits) {
          throw SolverError(fmt::format(
              "the {} factorisation needs an estimated {:.3g} MiB (nnz(L) {}), over the memory budget of {:.3g} MiB; "
              "use --solver pcg (or solver \"auto\"), or raise --max-memory",
              solver_options.name, estimate, solvers[k]->stats().factor_nnz, budget));
        } else if (report.solver_reason.empty()) {
          report.solver_reason = fmt::format("{} as requested (factor estimated {:.3g} MiB, budget {:.3g} MiB)",
                                             solver_options.name, estimate, budget);
        }
      } else if (report.solver_reason.empty()) {
        report.solver_reason = solver_options.name + " as requested";
      }
    }
    return *solvers[k];
  };

  const Weights weights{problem, options};
  std::vector<double> sums, new_sums, best_sums, vertex_scratch, hx, rhs, dx(problem.num_free());
  std::vector<double> hs, rs, ds(problem.num_solver_unknowns()), relaxed_sums, u_solver, z1;
  std::vector<Problem::RankOne> rank_ones;
  // The first damping tried on an indefinite Newton model: 1e-4 of the mean diagonal.
  double indefinite_floor = 0.0;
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
  const SmallestFace input_face = smallest_face(problem);
  const double area_limit =
      options.min_area_ratio > 0 ? std::min(options.min_area_ratio, 0.1 * input_face.of_mean) : -1.0;
  // Always on under adaptive damping: a step that takes a face to numerical zero area (1e-10
  // of the mean, or a tenth of the input's smallest ratio) is rejected, never accepted; the
  // run does not end for it (connectivity stays valid: no zero-area face is ever written).
  const double collapse_limit = std::min(1e-10, 0.1 * input_face.of_mean);
  // A face the written mesh could not be read back with (the reader's 1e-14 of the squared
  // diagonal, with a margin of 10, or a tenth of the input's smallest) is a collapse too.
  const double readable_limit = std::min(1e-13, 0.1 * input_face.of_diagonal);

  bool stopped = false;
  if (const std::string met = metrics_met(options.metric_tolerance, report.initial_metrics); !met.empty()) {
    report.converged = true;
    report.termination = Termination::converged;
    report.reason = "converged: the input already meets the tolerances (" + met + ")";
    stopped = true;
  } else if (options.adaptive_damping && std::abs(report.initial.total) <= options.energy_atol) {
    // An input at the energy's minimum (a flat patch under willmore): no step can lower it.
    report.converged = true;
    report.termination = Termination::converged;
    report.reason = fmt::format("converged: the input's energy {:.3g} is at the absolute tolerance {:.3g}",
                                report.initial.total, options.energy_atol);
    stopped = true;
  }
  const double cos_fold = options.fold_angle > 0 ? std::cos(options.fold_angle * M_PI / 180.0) : -2.0;
  std::vector<Vec3> normals_before;
  std::vector<int> folds;
  int above_divergence = 0;
  double eps_state = 0;  // adaptive damping: eps carried to the next iteration
  // After the exact Newton model was found not convex, the next iterations start from the
  // convexified one, and the exact model is tried again after 1, 2, 4, ... of them: a failed
  // factorisation costs as much as a successful one (the indefinite directions of a large
  // mesh show in the last separators), so a run whose exact model stays indefinite pays
  // log2(iterations) of them instead of one per iteration (docs/numerics.md).
  int exact_skip = 0, exact_backoff = 1;
  bool has_damping = false;
  for (const auto& t : problem.terms()) has_damping = has_damping || t.row_class == RowClass::damping;
  double mu = has_damping ? options.damping_start : 0.0;  // damping parameter (damping-class terms)
  double damping_nu = 2.0;
  // Terms with a rank-one part have state to update after accepted steps.
  bool has_accept_hooks = false;
  {
    std::vector<Problem::RankOne> parts;
    problem.rank_one_parts(weights.at(0), parts);
    has_accept_hooks = !parts.empty();
  }
  std::vector<double> w_step;
  std::vector<double> predicted_sums;
  double last_rel = std::numeric_limits<double>::quiet_NaN(), last_step = last_rel;
  // Energy changes below this are rounding: the relative tolerance, or the absolute one
  // for energies that reached zero (zero-residual problems).
  auto tolerance = [&](double energy) { return std::max(options.energy_rtol * std::abs(energy), options.energy_atol); };
  // A change of the energy or of the step's model below the tolerance means convergence
  // only while the damping mu does not hold the step back (at most 100 times its start);
  // above, the run has stalled.
  // Measured on the shared open and closed meshes (docs/numerics.md, F3): runs that end at
  // a minimiser have mu of at most 6; runs that ended "converged" with mu of 2.6e3 to 2.2e8
  // were ballooning (cmc on boundaries no surface of its H spans) or crawling on specks.
  auto damping_small = [&](double m) { return !has_damping || m <= 1e2 * options.damping_start; };
  auto interrupted = [&] { return options.interrupt && options.interrupt->load(std::memory_order_relaxed); };
  auto can_switch = [&] {
    return problem.vertex_motion() == VertexMotion::full_then_normal && !problem.normal_motion_active();
  };
  auto switch_motion = [&](int iteration, const char* why) {
    problem.use_normal_motion();
    exact_skip = 0;  // a new model: its exact Hessian is tried first
    exact_backoff = 1;
    report.motion_switch_iteration = iteration;
    report.motion_switch_reason = why;
  };
  if (can_switch() && options.normal_start_rtol > 0 && !stopped) {
    // An input at rest along the surface (a surface of revolution, a symmetric patch):
    // the energy gradient has no tangential part, so full steps would move the vertices
    // along their normals only, at the cost of a factor about nine times larger.
    problem.assemble(weights.at(0), 0.0, hx, rhs);
    const auto [normal_part, tangential_part] = normal_and_tangential_parts(problem, rhs);
    if (normal_part > 0 && tangential_part < options.normal_start_rtol * normal_part)
      switch_motion(1, "the input is at rest along the surface (the energy gradient's tangential part below "
                       "solver.normal_start of its normal part)");
  }
  active_solver();  // the first motion's pattern is analysed as part of the set-up
  report.setup_seconds = seconds_since(t_start);

  for (int it = 0; it < options.max_iterations && !stopped; ++it) {
    const auto t_it = Clock::now();
    IterationRecord rec;
    rec.iteration = it + 1;
    const auto w = weights.at(it);
    const Energies e_cur = energies(problem, sums, w);
    double eps = std::max(options.eps.at(options.schedule_offset + it), eps_state);
    // Raises the damping after a rejected trial: mu first while there are damping terms.
    // mu scales the damping rows' weight, so mu^2 is Levenberg-Marquardt's lambda: on a
    // rejected step lambda grows by nu, and nu doubles at every further rejection
    // (Nielsen's rule).
    auto raise_damping = [&] {
      if (has_damping && mu < options.damping_max) {
        mu = std::max(std::sqrt(damping_nu) * mu, 1e-3 * options.damping_start);
        damping_nu *= 2.0;
      }
      else if (options.adaptive_damping)
        eps = std::max(4.0 * eps, indefinite_floor);
      else
        eps *= 10.0;
    };
    bool accepted = false;
    // This iteration's model uses the convexified element Hessians.
    bool convex = options.adaptive_damping && exact_skip > 0 && problem.num_elements() > 0;
    if (exact_skip > 0) --exact_skip;
    double predicted = 0;
    normals_before = problem.geometry().face_normal;
    for (;;) {
      if (interrupted()) {
        report.termination = Termination::interrupted;
        report.reason = fmt::format("interrupted at iteration {}; the best iterate (iteration {}) is kept", it + 1,
                                    report.best_iteration);
        stopped = true;
        break;
      }
      auto t0 = Clock::now();
      w_step = w;
      for (size_t t = 0; t < w_step.size(); ++t)
        if (problem.terms()[t].row_class == RowClass::damping) w_step[t] *= mu;
      problem.assemble(w_step, eps, hx, rhs, convex);
      rec.time.assemble += seconds_since(t0);
      if (indefinite_floor == 0.0) {
        double sum = 0.0;
        const auto& pat = problem.hessian_pattern();
        for (int j = 0; j < pat.n; ++j) sum += std::abs(hx[pat.col_start[j]]);
        indefinite_floor = pat.n > 0 ? std::sqrt(1e-4 * sum / pat.n) : 1.0;
      }
      problem.restrict_system(hx, rhs, hs, rs);
      t0 = Clock::now();
      LinearSolver& solver = active_solver();
      ds.resize(problem.num_solver_unknowns());
      // Rows give J^T J, the convexified elements positive semidefinite blocks, eps and the
      // damping a positive diagonal: such a matrix may be solved on an earlier factor. The
      // exact element Hessians may be indefinite, which only a factorisation tells.
      solver.set_reuse_allowed(problem.num_elements() == 0 || convex);
      const FactorResult fr = solver.factorize(hs);
      rec.time.factorize += seconds_since(t0);
      rec.shift = fr.shift;
      if (!fr.ok && fr.not_positive_definite && options.adaptive_damping && !convex && problem.num_elements() > 0) {
        // The exact Newton model is not convex: take the modified Newton step, with every
        // energy element's Hessian projected onto the positive semidefinite matrices.
        ++rec.rejected_indefinite;
        convex = true;
        exact_skip = exact_backoff;
        exact_backoff = std::min(2 * exact_backoff, 1 << 20);
        continue;
      }
      if (fr.ok && !convex) exact_backoff = 1;
      if (!fr.ok && fr.not_positive_definite && options.adaptive_damping && rec.retries < 4 * options.max_retries) {
        // Rounding in a (near) null space, e.g. the rigid motions of a closed surface
        // under a shape energy: only eps reaches every direction.
        ++rec.retries;
        ++rec.rejected_indefinite;
        eps = std::max(4.0 * eps, indefinite_floor);
        continue;
      }
      if (!fr.ok) {
        report.termination = Termination::solver_failure;
        report.reason = "linear solver failed: " + fr.message;
        stopped = true;
        break;
      }
      t0 = Clock::now();
      solver.solve(rs, ds);
      // Rank-one parts (Sherman-Morrison): (H + w u u^T)^-1 r = H^-1 r - H^-1 u w (u . H^-1 r) / (1 + w u . H^-1 u).
      problem.rank_one_parts(w, rank_ones);
      for (const auto& part : rank_ones) {
        problem.restrict_vector(part.u, u_solver);
        z1.resize(u_solver.size());
        solver.solve(u_solver, z1);
        double ur = 0.0, uz = 0.0;
        for (size_t k = 0; k < u_solver.size(); ++k) {
          ur += u_solver[k] * ds[k];
          uz += u_solver[k] * z1[k];
        }
        const double f = part.weight * ur / (1.0 + part.weight * uz);
        for (size_t k = 0; k < ds.size(); ++k) ds[k] -= f * z1[k];
      }
      problem.expand_step(ds, dx);
      rec.time.solve += seconds_since(t0);
      std::copy(problem.x().begin(), problem.x().end(), x_prev.begin());
      const bool step_ok = all_finite(dx);
      // A step that folds faces over is first shortened along its own direction (no new
      // solve; every multiple of a descent step of a convex majoriser descends too), then
      // re-solved with more damping.
      double alpha = 1.0;
      Energies e_new;
      bool finite = false, folded = false, degenerate = false, collapsed = false;
      double area_ratio = 0.0;
      for (int backtrack = 0;; ++backtrack) {
        if (alpha != 1.0)
          for (double& d : dx) d *= 0.25;
        if (step_ok && options.adaptive_damping) {
          problem.predicted_term_sums(dx, predicted_sums);
          for (const auto& part : rank_ones) {
            double ud = 0.0;
            for (size_t k = 0; k < dx.size(); ++k) ud += part.u[k] * dx[k];
            predicted_sums[part.term] += 0.5 * part.weight / (w[part.term] * w[part.term]) * ud * ud;
          }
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
        e_new = step_ok ? energies(problem, new_sums, w) : Energies{};
        finite = step_ok && std::isfinite(e_new.total);
        folds.clear();
        if (finite && cos_fold > -1.5) folded_faces(problem, normals_before, cos_fold, folds);
        folded = finite && !folds.empty();
        // Under adaptive damping a step that collapses a face below the opt-in area limit
        // is rejected like one that raises the energy.
        const SmallestFace smallest = step_ok ? smallest_face(problem) : SmallestFace{0.0, 0.0};
        area_ratio = smallest.of_mean;
        degenerate = options.adaptive_damping && step_ok && area_ratio < area_limit;
        collapsed = options.adaptive_damping && step_ok &&
                    (area_ratio < collapse_limit || smallest.of_diagonal < readable_limit);
        if (!(folded && options.adaptive_damping && backtrack < 3)) break;
        ++rec.retries;
        ++rec.rejected_fold;
        std::copy(x_prev.begin(), x_prev.end(), problem.x().begin());
        alpha *= 0.25;
      }
      const double allowed = options.adaptive_damping
                                 ? e_cur.total + 1e-14 * std::abs(e_cur.total)
                                 : e_cur.total + (options.reject_factor - 1.0) * std::max(std::abs(e_cur.total), 1e-300);
      if (finite && e_new.total <= allowed && !degenerate && !collapsed && !folded) {
        accepted = true;
        rec.convex = convex;
        rec.energy = e_new;
        rec.min_area_ratio = area_ratio;
        if (options.adaptive_damping) {
          const double expected = e_cur.total - predicted;
          rec.gain = expected > 0 ? (e_cur.total - e_new.total) / expected : 1.0;
          rec.mu = mu;
          if (has_damping && mu > 0) {
            // Nielsen: lambda *= max(1/3, 1 - (2 rho - 1)^3) after an accepted step.
            const double r = 2.0 * std::min(rec.gain, 1.0) - 1.0;
            mu *= std::sqrt(std::max(1.0 / 3.0, 1.0 - r * r * r));
            damping_nu = 2.0;
            if (mu < 1e-6 * options.damping_start) mu = options.damping_min;
            eps_state = eps > options.eps.at(options.schedule_offset + it) ? eps / 2.0 : 0.0;
          } else {
            eps_state = rec.gain > 0.75 ? eps / 2.0 : (rec.gain < 0.25 ? eps * 2.0 : eps);
          }
        }
        break;
      }
      // Rejected: restore the iterate and its rows, retry with more damping.
      if (finite && !folded && !degenerate && !collapsed && options.adaptive_damping &&
          std::abs(e_cur.total - predicted) <= tolerance(e_cur.total) && weights.settled(it)) {
        // The model itself predicts no decrease above the tolerance: rounding decides
        // the sign of the change, so the iterate is converged (Newton's last step), or,
        // under a damping that holds the step back, stalled.
        std::copy(x_prev.begin(), x_prev.end(), problem.x().begin());
        problem.refresh(it);
        problem.evaluate(it);
        report.converged = damping_small(mu);
        report.termination = report.converged ? Termination::converged : Termination::stalled;
        report.reason =
            !report.converged
                ? fmt::format("stalled: the damping holds the step back (mu {:.3g}, over 100 times its start) and the "
                              "step's model predicts a relative decrease of only {:.3g}; the best iterate (iteration "
                              "{}) is kept",
                              mu, (e_cur.total - predicted) / std::max(std::abs(e_cur.total), 1e-300),
                              report.best_iteration)
            : options.energy_rtol * std::abs(e_cur.total) >= options.energy_atol
                ? fmt::format("converged: the step's model predicts a relative decrease of {:.3g}, below {:.3g}",
                              (e_cur.total - predicted) / std::max(std::abs(e_cur.total), 1e-300), options.energy_rtol)
                : fmt::format("converged: the energy {:.3g} is at the absolute tolerance (the step's model predicts a "
                              "change of {:.3g}, below {:.3g})",
                              e_cur.total, std::abs(e_cur.total - predicted), options.energy_atol);
        stopped = true;
        break;
      }
      if (!finite)
        ++rec.rejected_nonfinite;
      else if (folded)
        ++rec.rejected_fold;
      else if (collapsed && !degenerate)
        ++rec.rejected_collapse;
      else
        ++rec.rejected_energy;
      std::copy(x_prev.begin(), x_prev.end(), problem.x().begin());
      problem.refresh(it);
      problem.evaluate(it);
      if (++rec.retries > options.max_retries && can_switch()) {
        // Full steps found nothing acceptable: the normal endgame may (it cannot fold
        // faces tangentially).
        switch_motion(it + 1, "no acceptable full step");
        rec.retries = 0;
        continue;
      }
      if (rec.retries > options.max_retries) {
        if (degenerate) {
          report.termination = Termination::degenerate;
          report.reason = fmt::format(
              "stopped: the mesh is degenerating (after {} damped retries at iteration {} the smallest face area is "
              "{:.2g} of the mean, limit {:.2g}); the best iterate (iteration {}) is kept",
              options.max_retries, it + 1, area_ratio, area_limit, report.best_iteration);
        } else if (collapsed) {
          report.termination = Termination::stalled;
          const auto& a = problem.geometry().face_area;
          const int f = static_cast<int>(std::min_element(a.begin(), a.end()) - a.begin());
          report.blocking_faces = {f};
          report.reason = fmt::format(
              "stalled: {} damped retries at iteration {} each collapsed a face to zero area (smallest area {:.2g} of "
              "the mean); blocking faces: {}; the best iterate (iteration {}) is kept",
              options.max_retries, it + 1, area_ratio, describe_faces(problem, report.blocking_faces),
              report.best_iteration);
        } else if (folded) {
          report.termination = Termination::stalled;
          report.blocking_faces = folds;
          report.reason = fmt::format(
              "stalled: {} damped retries at iteration {} each folded faces over (turned a normal by more than {:g} "
              "degrees); blocking faces: {}; the best iterate (iteration {}) is kept",
              options.max_retries, it + 1, options.fold_angle, describe_faces(problem, folds), report.best_iteration);
        } else {
          report.termination = Termination::stalled;
          report.reason = fmt::format(
              "stalled: {} damped retries at iteration {} gave no acceptable step (energy {:.6g} -> {}); the best "
              "iterate (iteration {}) is kept",
              options.max_retries, it + 1, e_cur.total, finite ? fmt::format("{:.6g}", e_new.total) : "non-finite",
              report.best_iteration);
        }
        stopped = true;
        break;
      }
      raise_damping();
    }
    rec.eps = eps;
    report.rejected_energy += rec.rejected_energy;
    report.rejected_fold += rec.rejected_fold;
    report.rejected_nonfinite += rec.rejected_nonfinite;
    report.rejected_indefinite += rec.rejected_indefinite;
    report.rejected_collapse += rec.rejected_collapse;
    if (!accepted) {
      rec.time.total = seconds_since(t_it);
      break;
    }
    if (options.relax > 0) {
      // Vertex averaging along the surface; kept if the energy stays below the previous
      // iterate's (the shape moves only to second order).
      std::copy(problem.x().begin(), problem.x().end(), x_prev.begin());
      problem.relax_tangentially(options.relax);
      problem.refresh(it + 1);
      problem.evaluate(it + 1);
      problem.term_sums(relaxed_sums);
      const Energies e_relaxed = energies(problem, relaxed_sums, w);
      folds.clear();
      if (cos_fold > -1.5) folded_faces(problem, normals_before, cos_fold, folds);
      if (std::isfinite(e_relaxed.total) && e_relaxed.total < e_cur.total && folds.empty()) {
        rec.energy = e_relaxed;
        new_sums.swap(relaxed_sums);
        rec.relaxed = true;
      } else {
        std::copy(x_prev.begin(), x_prev.end(), problem.x().begin());
        problem.refresh(it + 1);
        problem.evaluate(it + 1);
      }
    }
    if (has_accept_hooks) {
      // Terms update their state (multipliers); the next iteration starts from the
      // energies they now give.
      problem.accept(it + 1);
      problem.refresh(it + 1);
      problem.evaluate(it + 1);
      problem.term_sums(new_sums);
    }
    if (can_switch()) {
      // Switch when the full steps mostly slide vertices along the surface: the shape has
      // settled and only tangential drift, which the normal steps leave out, remains (or
      // when a step no longer pays).
      const auto [normal_part, tangential_part] = normal_and_tangential_parts(problem, dx);
      const double decrease = std::abs(e_cur.total - rec.energy.total) / std::max(std::abs(e_cur.total), 1e-300);
      if (normal_part < options.motion_switch_rtol * tangential_part)
        switch_motion(it + 1, "full steps slide vertices along the surface (normal part below solver.motion_switch "
                              "of the tangential part)");
      else if (decrease < 1e-9)
        switch_motion(it + 1, "full steps no longer lower the energy");
    }
    rec.normal_motion = problem.normal_motion_active();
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
    last_rel = std::abs(rec.energy.total - e_cur.total) / std::max(std::abs(e_cur.total), 1e-300);
    // Small steps or energy changes mean convergence only when the damping does not make
    // them small.
    const bool damping_settled = (!has_damping || rec.mu <= 1e-2 * options.damping_start) &&
                                 (!options.adaptive_damping || eps <= 2.0 * options.eps.at(options.schedule_offset + it));
    const bool settled = weights.settled(it) && weights.settled(it + 1) && damping_settled;
    const double excess = rec.energy.total - best_now;
    double fell = 0;  // the plateau rule's relative fall over its window, where it is read
    if (rec.min_area_ratio < area_limit) {
      report.termination = Termination::degenerate;
      report.reason = fmt::format(
          "stopped: the mesh is degenerating (smallest face area is {:.2g} of the mean, limit {:.2g}); "
          "the best iterate (iteration {}) is kept",
          rec.min_area_ratio, area_limit, report.best_iteration);
      stopped = true;
    } else if ((above_divergence = excess > (options.divergence_factor - 1.0) * std::abs(best_now) && excess > 0
                                       ? above_divergence + 1
                                       : 0) >= options.divergence_patience) {
      report.termination = Termination::diverged;
      report.reason = fmt::format(
          "diverged: for {} iterations the energy (now {:.3g}) exceeded {:g} times that of the best iterate "
          "({:.3g}, iteration {}), which is kept",
          above_divergence, rec.energy.total, options.divergence_factor, best_now, report.best_iteration);
      stopped = true;
    } else if (const std::string met = metrics_met(options.metric_tolerance, rec.metrics); !met.empty()) {
      report.converged = true;
      report.termination = Termination::converged;
      report.reason = "converged: " + met;
      stopped = true;
    } else if (options.adaptive_damping && weights.settled(it) &&
               std::abs(rec.energy.total - e_cur.total) <= tolerance(e_cur.total) &&
               std::abs(e_cur.total - predicted) <= tolerance(e_cur.total)) {
      // Neither the energy nor its model change: nothing is left to gain (converged), or
      // nothing at this damping (stalled).
      report.converged = damping_small(rec.mu);
      report.termination = report.converged ? Termination::converged : Termination::stalled;
      report.reason =
          !report.converged
              ? fmt::format("stalled: the damping holds the steps back (mu {:.3g}, over 100 times its start); "
                            "relative energy change {:.3g} and predicted change {:.3g}, both below {:.3g}; the best "
                            "iterate (iteration {}) is kept",
                            rec.mu, last_rel,
                            std::abs(e_cur.total - predicted) / std::max(std::abs(e_cur.total), 1e-300),
                            options.energy_rtol, report.best_iteration)
          : options.energy_rtol * std::abs(e_cur.total) >= options.energy_atol
              ? fmt::format("converged: relative energy change {:.3g} and predicted change {:.3g}, both below {:.3g}",
                            last_rel, std::abs(e_cur.total - predicted) / std::max(std::abs(e_cur.total), 1e-300),
                            options.energy_rtol)
              : fmt::format("converged: the energy {:.3g} is at the absolute tolerance (change {:.3g}, predicted "
                            "{:.3g}, both below {:.3g})",
                            rec.energy.total, std::abs(rec.energy.total - e_cur.total),
                            std::abs(e_cur.total - predicted), options.energy_atol);
      stopped = true;
    } else if (rec.step < options.step_tol && damping_settled) {
      report.converged = true;
      report.termination = Termination::converged;
      report.reason = fmt::format("converged: step {:.3g} below {:.3g}", rec.step, options.step_tol);
      stopped = true;
    } else if (const int window = options.plateau_iterations;
               window > 0 && static_cast<int>(report.iterations.size()) >= window && weights.settled(it + 1 - window) &&
               (fell = plateau_fall(report, window, rec.energy.total)) <= options.plateau_rtol) {
      report.converged = damping_small(rec.mu);
      report.termination = report.converged ? Termination::converged : Termination::stalled;
      report.reason =
          report.converged
              ? fmt::format("converged: a plateau (the energy fell by {:.3g} of it over the last {} iterations, at "
                            "most {:.3g})",
                            fell, window, options.plateau_rtol)
              : fmt::format("stalled: the energy fell by {:.3g} of it over the last {} iterations (at most {:.3g}) "
                            "with the damping at mu {:.3g}, over 100 times its start; the best iterate (iteration "
                            "{}) is kept",
                            fell, window, options.plateau_rtol, rec.mu, report.best_iteration);
      stopped = true;
    } else if (settled && last_rel < options.energy_rtol) {
      report.converged = true;
      report.termination = Termination::converged;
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
  if (report.reason.empty()) {
    report.termination = Termination::iteration_limit;
    report.reason = fmt::format("iteration limit {} reached (last relative energy change {:.3g}, step {:.3g})",
                                options.max_iterations, last_rel, last_step);
  }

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
  report.solver = (solvers[1] ? solvers[1] : solvers[0])->stats();
  report.solver.analyze_count = 0;
  report.solver.factorize_count = 0;
  report.solver.reused = report.solver.reuse_applications = report.solver.reuse_renewed = 0;
  for (const auto& sv : solvers)
    if (sv) {
      report.solver.analyze_count += sv->stats().analyze_count;
      report.solver.factorize_count += sv->stats().factorize_count;
      report.solver.reused += sv->stats().reused;
      report.solver.reuse_applications += sv->stats().reuse_applications;
      report.solver.reuse_renewed += sv->stats().reuse_renewed;
    }
  report.analyze_count = report.solver.analyze_count;
  report.seconds = seconds_since(t_start);
  return report;
}


namespace {

// The Laplacian of the vertices whose three coordinates are free, factorised; the held
// vertices are the boundary data. Graph weights (1 per edge: Tutte's embedding), or on
// triangle meshes cotangent weights clamped below at 1e-3 (a geometric Laplacian whose
// solutions are smooth on irregular triangulations, where the graph Laplacian's wobble
// with the valences).
struct FreeLaplacian {
  std::vector<int> index;   // free index of each vertex, -1 where held or isolated
  std::vector<int> column;  // the vertex of each free index
  int held = 0;
  std::vector<double> held_sum;  // per free vertex and coordinate: the weighted sum over its held neighbours
  std::unique_ptr<LinearSolver> solver;
  bool ok = false;  // factorised (false where a free component holds no vertex)
  int size() const { return static_cast<int>(column.size()); }
};

FreeLaplacian free_laplacian(const Problem& problem, bool cotangent) {
  FreeLaplacian L;
  const Mesh& mesh = problem.mesh();
  const int nv = mesh.num_vertices();
  const auto& fixed = problem.variables().fixed_mask();
  L.index.assign(nv, -1);
  for (int v = 0; v < nv; ++v) {
    if (mesh.is_isolated_vertex(v)) continue;
    if (!fixed[3 * v] && !fixed[3 * v + 1] && !fixed[3 * v + 2]) {
      L.index[v] = L.size();
      L.column.push_back(v);
    } else {
      ++L.held;
    }
  }
  const int n = L.size();
  if (n == 0 || L.held == 0) return L;
  // Edge weights by halfedge pair: (cot a + cot b) / 2 of the corners opposite the edge.
  std::vector<double> weight(mesh.num_edges(), 1.0);
  if (cotangent && mesh.max_face_degree() == 3) {
    const std::vector<Vec3> p = problem.model_positions();
    std::fill(weight.begin(), weight.end(), 0.0);
    for (int h = 0; h < mesh.num_halfedges(); ++h) {
      if (mesh.is_boundary_halfedge(h)) continue;
      const Vec3& a = p[mesh.from(h)];
      const Vec3& b = p[mesh.to(h)];
      const Vec3& o = p[mesh.to(mesh.next(h))];
      const Vec3 u = a - o, w = b - o;
      const double cross = u.cross(w).norm();
      if (cross > 0) weight[h / 2] += 0.5 * u.dot(w) / cross;
    }
    for (double& w : weight) w = std::max(w, 1e-3);
  }
  SparsePattern pattern;
  pattern.n = n;
  pattern.col_start.assign(n + 1, 0);
  std::vector<double> values;
  L.held_sum.assign(3 * static_cast<size_t>(n), 0.0);
  const std::vector<double>& x = problem.x();
  std::vector<std::pair<int, double>> rows;
  for (int j = 0; j < n; ++j) {
    const int v = L.column[j];
    rows.clear();
    double diagonal = 0;
    for (int h : mesh.vertex_out_halfedges(v)) {
      const int w = mesh.to(h);
      const double we = weight[h / 2];
      diagonal += we;
      if (L.index[w] > j) rows.emplace_back(L.index[w], we);
      if (L.index[w] < 0)
        for (int c = 0; c < 3; ++c) L.held_sum[3 * static_cast<size_t>(j) + c] += we * x[3 * w + c];
    }
    std::sort(rows.begin(), rows.end());
    pattern.row_index.push_back(j);
    values.push_back(diagonal);
    for (size_t k = 0; k < rows.size(); ++k) {
      if (k > 0 && rows[k].first == rows[k - 1].first) {  // two edges to one neighbour
        values.back() -= rows[k].second;
        continue;
      }
      pattern.row_index.push_back(rows[k].first);
      values.push_back(-rows[k].second);
    }
    pattern.col_start[j + 1] = static_cast<int>(pattern.row_index.size());
  }
  SolverOptions so;
  so.name = "cholmod";
  so.shift_on_failure = false;
  L.solver = make_linear_solver(so);
  L.solver->analyze(pattern);
  L.ok = L.solver->factorize(values).ok;
  return L;
}

// A candidate first iterate, measured with the problem's own geometry: its total energy
// at the first iteration's weights, its smallest face over the mean, its folded edges
// (faces turned more than 90 degrees apart). Leaves the problem at the candidate.
struct StartCandidate {
  double energy = 0, smallest_face = 0;
  int folds = 0;
};

StartCandidate measure_start(Problem& problem, const std::vector<double>& x, const std::vector<double>& w0) {
  StartCandidate c;
  std::copy(x.begin(), x.end(), problem.x().begin());
  problem.reinitialize();
  problem.refresh(0);
  problem.evaluate(0);
  std::vector<double> sums;
  problem.term_sums(sums);
  c.energy = energies(problem, sums, w0).total;
  c.smallest_face = smallest_face(problem).of_mean;
  const Mesh& mesh = problem.mesh();
  const auto& normal = problem.geometry().face_normal;
  for (int e = 0; e < mesh.num_edges(); ++e) {
    const int h = mesh.edge_halfedge(e);
    const int f = mesh.face(h), g = mesh.face(h ^ 1);
    if (f >= 0 && g >= 0 && normal[f].dot(normal[g]) <= 0.0) ++c.folds;
  }
  return c;
}

// Why a candidate is not kept, or "" where it is: it must be finite, fold no edge,
// collapse no face and lower the input's energy by more than 1e-9 of it.
std::string start_rejection(const StartCandidate& c, double energy_input, double smallest_input, bool lower = true) {
  const double collapse = std::min(1e-10, 0.1 * smallest_input);
  if (!std::isfinite(c.energy)) return "its energy is not finite";
  if (c.folds > 0) return fmt::format("it folds {} edges (faces turned more than 90 degrees apart)", c.folds);
  if (!(c.smallest_face >= collapse)) return fmt::format("it collapses a face ({:.3g} of the mean area)", c.smallest_face);
  if (lower && !(c.energy < energy_input - 1e-9 * std::abs(energy_input)))
    return fmt::format("it does not lower the energy by more than 1e-9 of it ({:.9g} against the input's {:.9g})",
                       c.energy, energy_input);
  return {};
}

// Per vertex: the angle defect 2 pi - sum of its corner angles and its barycentric cell
// (defect / cell is the discrete Gaussian curvature of an interior vertex); the dome's
// measure, on positions x in the problem's units.
struct AngleDefects {
  std::vector<double> defect, area;
};
AngleDefects angle_defects(const Mesh& mesh, const std::vector<double>& x) {
  AngleDefects d;
  const int nv = mesh.num_vertices();
  d.defect.assign(nv, 2 * std::numbers::pi);
  d.area.assign(nv, 0.0);
  const auto at = [&x](int v) { return Vec3(x[3 * v], x[3 * v + 1], x[3 * v + 2]); };
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto fv = mesh.face_vertices(f);
    const int k = static_cast<int>(fv.size());
    Vec3 twice_area = Vec3::Zero();
    for (int i = 0; i < k; ++i) twice_area += at(fv[i]).cross(at(fv[(i + 1) % k]));
    const double cell = 0.5 * twice_area.norm() / k;
    for (int i = 0; i < k; ++i) {
      const Vec3 p = at(fv[i]), a = at(fv[(i + 1) % k]) - p, b = at(fv[(i + k - 1) % k]) - p;
      d.defect[fv[i]] -= std::atan2(a.cross(b).norm(), a.dot(b));
      d.area[fv[i]] += cell;
    }
  }
  return d;
}

// The mean Gaussian curvature sum defect / sum area over `vertices`, by Gauss-Bonnet.
double mean_gaussian_curvature(const AngleDefects& d, const std::vector<int>& vertices) {
  double defect = 0, area = 0;
  for (int v : vertices) {
    defect += d.defect[v];
    area += d.area[v];
  }
  return area > 0 ? defect / area : 0.0;
}

}  // namespace

StartReport apply_start(Problem& problem, const OptimizerOptions& options, const std::string& method,
                        double gaussian_target) {
  StartReport report;
  report.method = method;
  if (method == "input") {
    report.reason = "the input";
    return report;
  }
  if (method != "harmonic" && method != "dome")
    throw InputError(fmt::format("unknown start '{}'; valid: input, harmonic, dome", method));
  const Mesh& mesh = problem.mesh();
  // The dome's conditions, before any solve: a positive target, free interior vertices
  // (all three coordinates free), and an input flat against the target there.
  const double scale2 = problem.length_scale() * problem.length_scale();
  const double target = gaussian_target * scale2;  // in the unknowns' units
  std::vector<int> interior;
  if (method == "dome") {
    const auto& fixed = problem.variables().fixed_mask();
    for (int v = 0; v < mesh.num_vertices(); ++v)
      if (!mesh.is_isolated_vertex(v) && !mesh.is_boundary_vertex(v) && !fixed[3 * v] && !fixed[3 * v + 1] &&
          !fixed[3 * v + 2])
        interior.push_back(v);
    if (!(target > 0) || interior.empty()) {
      report.reason = !(target > 0) ? "a dome needs a positive Gaussian curvature target (cgc's K)"
                                    : "no free interior vertex";
      return report;
    }
    const AngleDefects d0 = angle_defects(mesh, problem.x());
    std::vector<double> k;
    for (int v : interior) k.push_back(d0.area[v] > 0 ? std::abs(d0.defect[v]) / d0.area[v] : 0.0);
    if (const double m = median(std::move(k)); m >= 0.01 * target) {
      report.reason = fmt::format("the input is not flat against the target (median |K| {:.4g}, K {:.4g})",
                                  m / scale2, gaussian_target);
      return report;
    }
  }
  FreeLaplacian L = free_laplacian(problem, method == "dome");
  const int n = L.size();
  if (n == 0 || L.held == 0) {
    report.reason = n == 0 ? "no vertex is free" : fmt::format("no vertex is held, so the {} start is not determined", method);
    return report;
  }
  if (!L.ok) {
    // A free component without a held vertex: its Laplacian is singular.
    report.reason = "the Laplace equation has no unique solution (a part of the mesh holds no vertex)";
    return report;
  }
  const std::vector<double> saved = problem.x();
  const Weights weights{problem, options};
  const auto w0 = weights.at(0);
  // The input, measured as the candidates are.
  std::vector<double> sums;
  problem.refresh(0);
  problem.evaluate(0);
  problem.term_sums(sums);
  report.energy_input = energies(problem, sums, w0).total;
  problem.metrics(0, report.input_metrics);
  const double smallest_in = smallest_face(problem).of_mean;
  report.moved = n;
  std::vector<double> b(n), u(n);

  std::vector<double> best = saved;
  StartCandidate chosen;
  if (method == "harmonic") {
    // Each free vertex the mean of its neighbours: one solve per coordinate.
    for (int c = 0; c < 3; ++c) {
      for (int j = 0; j < n; ++j) b[j] = L.held_sum[3 * static_cast<size_t>(j) + c];
      L.solver->solve(b, u);
      for (int j = 0; j < n; ++j) best[3 * L.column[j] + c] = u[j];
    }
    chosen = measure_start(problem, best, w0);
  } else {
    // A dome: the cotangent Poisson solution (L d = A, A the vertex areas, d = 0 at the held
    // vertices; positive inside by the maximum principle) along the input's vertex normals,
    // at the height where the mean Gaussian curvature of the free interior vertices (their
    // angle defects over their area, Gauss-Bonnet) is the target's. A flat input is a
    // stationary point of cgc's energy, whose rows are quadratic in the normal offsets there:
    // no Gauss-Newton step leaves it (the first-order model of K - c has no preferred side).
    // The dome is for such inputs only: flat against the target (the median |K| of the free
    // interior vertices below 1% of it, checked above).
    const auto& area = problem.geometry().vertex_area;
    for (int j = 0; j < n; ++j) b[j] = area[L.column[j]];
    L.solver->solve(b, u);
    // Mapped through a spherical cap's profile: on a disc of radius a, u = (a^2 - r^2) / 4,
    // so with a^2 = 4 max u the height sqrt(R^2 - 4 (max u - u)) - sqrt(R^2 - a^2) is the
    // cap of the sphere of radius R >= a through the boundary circle, from flat (R large)
    // to the hemisphere (R = a). Elsewhere a cap-like dome over the held loop.
    const double top = *std::max_element(u.begin(), u.end());
    const double a2 = 4 * top;
    const std::vector<Vec3> normal(problem.geometry().vertex_normal.begin(), problem.geometry().vertex_normal.end());
    std::vector<double> x = saved;
    double apex = 0;
    // t = a / R in (0, 1]; side: along the normals or against them.
    const auto place = [&](double t, double side) {
      const double r2 = a2 / (t * t);
      const double base = std::sqrt(std::max(0.0, r2 - a2));
      apex = 0;
      for (int j = 0; j < n; ++j) {
        const double z = std::sqrt(std::max(0.0, r2 - 4 * (top - u[j]))) - base;
        apex = std::max(apex, z);
        for (int c = 0; c < 3; ++c)
          x[3 * L.column[j] + c] = saved[3 * L.column[j] + c] + side * z * normal[L.column[j]][c];
      }
      return mean_gaussian_curvature(angle_defects(mesh, x), interior) - target;
    };
    chosen.energy = INFINITY;
    double height = 0;
    std::string why_not = "no dome up to the hemisphere over the held vertices reaches it";
    for (const double side : {1.0, -1.0}) {
      // The first t of a scan where the mean reaches the target, then bisection.
      constexpr int kScan = 32;
      double lo = 0, hi = -1;
      for (int i = 1; i <= kScan && hi < 0; ++i) {
        const double t = static_cast<double>(i) / kScan;
        if (place(t, side) >= 0) hi = t;
        else lo = t;
      }
      if (hi < 0) continue;
      for (int i = 0; i < 40; ++i) {
        const double mid = 0.5 * (lo + hi);
        (place(mid, side) >= 0 ? hi : lo) = mid;
      }
      place(hi, side);
      const StartCandidate cand = measure_start(problem, x, w0);
      const std::string why = start_rejection(cand, report.energy_input, smallest_in, false);
      if (!why.empty()) {
        why_not = why;
      } else if (cand.energy < chosen.energy) {
        chosen = cand;
        best = x;
        height = side * apex;
      }
    }
    if (!std::isfinite(chosen.energy)) {
      report.reason = fmt::format("no dome has the target's mean Gaussian curvature {:.4g} ({})", gaussian_target,
                                  why_not);
      measure_start(problem, saved, w0);
      return report;
    }
    report.height = height * problem.length_scale();
    measure_start(problem, best, w0);
  }
  report.energy_start = chosen.energy;
  report.smallest_face = chosen.smallest_face;
  report.folds = chosen.folds;
  if (const std::string why = start_rejection(chosen, report.energy_input, smallest_in, method == "harmonic");
      !why.empty()) {
    report.reason = why;
    measure_start(problem, saved, w0);
    return report;
  }
  report.used = true;
  report.reason = method == "harmonic"
                      ? fmt::format("harmonic start: {} vertices moved, energy {:.4g} -> {:.4g}", n,
                                    report.energy_input, report.energy_start)
                      : fmt::format("dome start: {} vertices moved along the normals by up to {:.4g} (mean Gaussian "
                                    "curvature {:.4g} by the angle defects), energy {:.4g} -> {:.4g}",
                                    n, report.height, gaussian_target, report.energy_input, report.energy_start);
  return report;
}

}  // namespace kappa
