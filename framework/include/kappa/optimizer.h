#pragma once
// The guided projection loop (thesis 4.5, docs/architecture.md, The method and Safeguards): weights with schedules,
// regularisation eps, re-initialisation, stopping rules, step safeguards, best iterate,
// per-iteration history.
#include <kappa/export.h>
#include <kappa/linear_solver.h>
#include <kappa/problem.h>
#include <kappa/schedule.h>

#include <atomic>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace kappa {

// How a run ended (RunReport::termination): the machine-readable half of the reason.
enum class Termination {
  converged,        // a convergence criterion held (energy, step or metric tolerances)
  iteration_limit,  // max_iterations accepted steps without convergence
  stalled,          // no acceptable step: every damped retry was rejected
  diverged,         // the energy stayed far above the best iterate's
  degenerate,       // a face collapsed below stop.min_area_ratio (opt-in rule)
  solver_failure,   // the linear solver could not factorise or solve
  interrupted,      // OptimizerOptions::interrupt was raised
};
KAPPA_API const char* to_string(Termination t);

struct KAPPA_API OptimizerOptions {
  int max_iterations = 100;
  // Every schedule (term and class weights, eps) is read at this many iterations past the
  // loop's own count: a run that continues an earlier one on a new mesh (remeshing
  // rounds, docs/recipes.md) keeps its ramps instead of starting them again.
  int schedule_offset = 0;
  // Converged when the relative change of the total energy (both iterates measured with
  // the same weights) falls below this, once every schedule has settled.
  double energy_rtol = 1e-9;
  // Energy changes at or below this (normalised units) count as none: a zero-residual
  // problem whose energy reached rounding level has converged.
  double energy_atol = 1e-24;
  // Converged when max |dx| (normalised units) falls below this.
  double step_tol = 1e-9;
  // A plateau: when the total energy fell by at most plateau_rtol of it over the last
  // plateau_iterations iterations (weights settled over them), the run ends: converged
  // where the damping is small (mu at most 100 times its start), else stalled. 0 iterations
  // (the default): no such rule. For flows that crawl along a valley of nearly equal
  // energies (Willmore flow of a closed surface near the round sphere: the vertices drift
  // along it) long after the shape has settled.
  int plateau_iterations = 0;
  double plateau_rtol = 1e-4;
  Schedule eps = Schedule(1e-3);     // regularisation (normalised units, docs/numerics.md, N3)
  // Adaptive damping (Levenberg-Marquardt): eps follows the gain ratio rho = actual /
  // predicted energy decrease of each step (eps / 2 when rho > 0.75, eps * 2 when
  // rho < 0.25) and never falls below the schedule; a step that raises the energy is
  // rejected and retried with eps * 4. The predicted decrease is the step's model: the
  // linearised rows and the energy elements' second-order expansion.
  bool adaptive_damping = false;
  // A trial step that turns some face's normal by more than this angle (degrees) is
  // rejected as a fold and retried with more damping (0, the default: no check). Faces that shrink
  // are not a reason to reject or stop; faces that flip over are.
  double fold_angle = 0.0;
  // Checked before every trial step: when it reads true the run ends with the best
  // iterate and Termination::interrupted (e.g. set by a SIGINT handler).
  const std::atomic<bool>* interrupt = nullptr;
  std::vector<int> reinitialize_at;  // iterations after which auxiliary blocks are re-set
  // A step is rejected if the energy is not finite or grows by more than this factor
  // (below 1: unless it falls to this fraction; 0 rejects every step); it is retried with
  // eps * 10, at most max_retries times (at most 100).
  double reject_factor = 1e3;
  int max_retries = 6;
  // Opt-in (0 disables it, the default): stop when the smallest face area falls below this
  // fraction of the mean face area, or below a tenth of the input's own ratio if that is
  // lower. Small faces in the input, or faces that shrink legitimately (a helicoid's
  // axis, a collapsing cap) are no reason to stop; folds are rejected instead (fold_angle).
  double min_area_ratio = 0.0;
  // Stop as diverged when the energy exceeds this multiple of the best iterate's energy
  // (both measured with the current weights) for divergence_patience iterations in a row;
  // guided projection has transient spikes of the hard energy that it recovers from.
  double divergence_factor = 1e4;
  int divergence_patience = 5;
  // Converged when every listed metric (as the terms report it) is at or below its
  // tolerance; checked on the input too, so a mesh that already meets them stays put.
  std::vector<Metric> metric_tolerance;
  SolverOptions solver;
  // Memory the factorisation may take, MiB (0: 80% of the memory available when the run
  // starts, /proc/meminfo MemAvailable). After the symbolic analysis a direct solver's
  // predicted factor is compared with it: solver "auto" switches to pcg, an explicit
  // direct solver stops the run with a SolverError naming estimate and budget.
  double max_memory_mib = 0;
  // Schedules per row class, multiplied with each term's own weight.
  Schedule class_weight[kRowClassCount] = {Schedule(1.0), Schedule(1.0), Schedule(1.0), Schedule(1.0)};
  // Damping-class terms: their weight is multiplied by mu, which starts at damping_start,
  // falls by 4 after a step whose gain is above 0.75 (never below damping_min), doubles
  // below a gain of 0.25, and is raised 4x before eps when a trial step is rejected.
  double damping_start = 1.0, damping_min = 0.0, damping_max = 1e8;
  // VertexMotion::full_then_normal: switch to normal steps after an accepted full step
  // whose largest normal displacement is below this fraction of its largest tangential
  // one (the shape has settled, vertices slide), or that no longer lowers the energy, or
  // when no full step is acceptable.
  double motion_switch_rtol = 0.1;
  // VertexMotion::full_then_normal: start in normal motion when the input is at rest
  // along the surface, i.e. the largest tangential part of the energy gradient at an
  // unconstrained vertex is below this fraction of the largest normal part (surfaces of
  // revolution and other symmetric inputs, where full steps move no vertex along the
  // surface and only cost a factor nine times larger). 0: always start with full motion.
  double normal_start_rtol = 1e-4;
  // Tangential relaxation after each accepted step (Problem::relax_tangentially), kept
  // only where the relaxed iterate's energy is still below the previous iterate's (0: off).
  double relax = 0.0;

  // True if every field is in its range; otherwise false and, if `error` is given, one
  // line naming the first bad field by its recipe key (e.g. "'stop.max_iterations' must
  // be an integer in [0, 2147483647], not -3"; docs/recipes.md). optimize() refuses
  // options that are not valid (InputError with that line).
  bool is_valid(std::string* error) const;
};

struct KAPPA_API Energies {
  double total = 0, hard = 0, fairness = 0, target = 0;  // total = hard + fairness + target
  double damping = 0;  // the damping rows' energy (not part of the objective)
};

struct KAPPA_API PhaseTimes {
  double evaluate = 0, assemble = 0, factorize = 0, solve = 0, total = 0;
};

struct KAPPA_API IterationRecord {
  int iteration = 0;
  bool polish = false;      // an iteration of a recipe's polish stage (Job::make_polish), numbered from 1
  Energies energy;          // after the step, with the weights the step used
  double max_target = 0;    // largest per-vertex weighted target energy after the step
  double step = 0;          // max |dx| (normalised units)
  double eps = 0;           // regularisation used
  double mu = 0;            // damping parameter used (0 without damping-class terms)
  double gain = std::numeric_limits<double>::quiet_NaN();  // actual / predicted decrease (adaptive damping)
  double shift = 0;         // diagonal shift the factorisation needed (0: none)
  int retries = 0;          // rejected trial steps before this one
  int rejected_energy = 0, rejected_fold = 0, rejected_nonfinite = 0;  // retries by reason
  int rejected_indefinite = 0;  // factorisations of a non-convex Newton model (damping raised)
  int rejected_collapse = 0;    // steps that collapsed a face to numerical zero area
  bool normal_motion = false;   // the step moved vertices along their normals only
  bool relaxed = false;         // tangential relaxation was applied after the step
  bool convex = false;          // the step's model convexified the element Hessians (modified Newton)
  double min_area_ratio = 0;
  PhaseTimes time;
  std::vector<double> term_energy;  // weighted, per term
  std::vector<Metric> metrics;      // reported by the terms after the step
};

struct KAPPA_API RunReport {
  bool converged = false;
  Termination termination = Termination::iteration_limit;
  std::string reason;
  int rejected_energy = 0, rejected_fold = 0, rejected_nonfinite = 0;  // over the run
  int rejected_indefinite = 0;
  int rejected_collapse = 0;
  std::vector<int> blocking_faces;  // stalled on folds: the faces that folded in the last trial
  int motion_switch_iteration = 0;  // full_then_normal: the first iteration in normal motion (0: none)
  std::string motion_switch_reason;
  int analyze_count = 0;
  int best_iteration = 0;  // 0: the initial state
  Energies initial;
  double initial_max_target = 0;
  std::vector<Metric> initial_metrics;
  Energies best;
  double best_max_target = 0;
  std::vector<Metric> best_metrics;
  double seconds = 0, setup_seconds = 0;
  std::vector<IterationRecord> iterations;
  std::vector<std::string> term_names;
  std::vector<std::string> term_classes;
  SolverStats solver;
  // The solver the run used and why ("auto": the choice against the memory budget).
  std::string solver_name, solver_reason;
  double factor_estimate_mib = 0, memory_budget_mib = 0;
  std::int64_t unknowns = 0, free_unknowns = 0, rows = 0, jacobian_nnz = 0, hessian_nnz = 0;
};

using IterationCallback = std::function<void(const IterationRecord&, const Problem&)>;

// MemAvailable of /proc/meminfo, MiB (0 when unknown): the default memory budget of a run
// (80% of it) and of `kappa batch` (docs/batch.md).
// A start other than the input (recipe "start"; docs/recipes.md, "The start"). "harmonic"
// moves every vertex whose three coordinates are free to the solution of the graph
// Laplace equation (each such vertex the mean of its neighbours) with the other vertices
// held: Tutte's embedding where the held vertices form one convex planar loop, and in
// general a surface spanning the held vertices without the input's bulges. It is kept
// only if it lowers the energy at the first iteration's weights, turns no two adjacent
// faces more than 90 degrees apart and collapses no face; then the other blocks are
// initialised from it. "dome" (for a positive `gaussian_target` K, model units) moves the
// same vertices along the input's vertex normals by the cotangent Poisson solution (L d =
// A, d = 0 at the held vertices) at the height where the free interior vertices' mean
// Gaussian curvature by their angle defects (Gauss-Bonnet) is K; only for an input flat
// against K (median |K| below 1% of it), kept without folds or collapsed faces though its
// energy may be higher: a flat input is a stationary point of cgc's energy that no
// Gauss-Newton step leaves (docs/surface-classes.md, "The dome start"). "input" (or a start
// that is not kept) leaves the problem as it is.
struct KAPPA_API StartReport {
  std::string method = "input";  // what the recipe asked for
  bool used = false;             // the run starts from it
  int moved = 0;                 // vertices the start moves
  double energy_input = 0, energy_start = 0;  // total energy at the first iteration's weights
  double smallest_face = 0;      // of the start: smallest face area over the mean
  int folds = 0;                 // interior edges whose faces' normals are more than 90 degrees apart
  double height = 0;             // "dome": its height (model units; negative: against the input's normals)
  std::vector<Metric> input_metrics;  // the terms' metrics of the input (harmonic only)
  std::string reason;            // why it was used or not
};
KAPPA_API StartReport apply_start(Problem& problem, const OptimizerOptions& options, const std::string& method,
                                  double gaussian_target = 0.0);

KAPPA_API double available_memory_mib();

// Memory a direct factorisation adds, MiB, from its symbolic analysis (stats.factor_nnz)
// and the solver's pattern (pattern_nnz entries); `reuse` adds the copy of the matrix kept
// for solves on an earlier factor. The optimizer's memory check and `kappa bench` use it.
KAPPA_API double factor_memory_mib(const SolverStats& stats, std::int64_t pattern_nnz, bool reuse);

// Runs the loop on a problem that is set up. On return x holds the best iterate.
KAPPA_API RunReport optimize(Problem& problem, const OptimizerOptions& options,
                   const IterationCallback& on_iteration = {});

}  // namespace kappa
