// kappa bench: timed runs of a surface class on given or generated meshes.
//   kappa bench planar [MESH...] [--large FACES] [--generate-faces N,...] [--solvers cholmod,cg]
//                      [--eliminate-normals] [--analyze-only] [--max-factor-gib G] [--json FILE]
//   kappa bench autodiff [--size SxR] [--hand TERM] [--autodiff TERM] [--repeats K] [--quads] [--json FILE]
// The general part (bench_job) runs a job and collects per-phase times, the iterations
// and times at which a metric first falls below thresholds, and the memory peak; a
// subcommand per class chooses meshes, recipe and thresholds (`kappa bench minimal`
// can be added next to `planar`).
#include "commands.h"
#include "session.h"

#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/recipe.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <string>
#include <thread>
#include <vector>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include <sys/resource.h>
#include <unistd.h>

namespace kappa::cli {

namespace {

// A "Vm...:" line of /proc/self/status (kB there), in MiB; 0 if unknown.
double status_mib(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::stod(line.substr(key.size())) / 1024.0;
  return 0.0;
}

// Peak resident set size of this process (VmHWM), in MiB.
double peak_memory_mib() { return status_mib("VmHWM:"); }

// Current resident set size (VmRSS), in MiB.
double resident_memory_mib() { return status_mib("VmRSS:"); }

// User + system CPU time of this process so far, in seconds (all threads).
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// Resets VmHWM to the current RSS (Linux: "5" to /proc/self/clear_refs), so that the peak
// after a job is that job's own; returns false where the kernel does not allow it.
bool reset_peak_memory() {
  std::ofstream out("/proc/self/clear_refs");
  if (!out) return false;
  out << "5";
  out.flush();
  return static_cast<bool>(out);
}

struct Threshold {
  double value = 0;
  int iteration = -1;    // first iteration at or below the value (-1: never)
  double seconds = 0;    // sum of iteration times up to and including it
  double wall = 0;       // wall time from job creation (set-up included)
};

// Symbolic analysis of a pattern before any numeric work: nnz(L) and the memory a
// factorisation would need on top of what the process holds.
struct FactorEstimate {
  bool done = false;
  std::int64_t factor_nnz = 0;
  double analyze_seconds = 0;
  double rss_mib = 0;       // resident after set-up (mesh, problem, pattern)
  double factor_mib = 0;    // what the factorisation adds (factor_memory_mib, as the run checks it)
  double estimate_mib = 0;  // rss + factor_mib
  int eliminated_by_run = 0;  // unknowns the run's solver eliminates locally (solver.eliminate)
  // The other choice of solver.eliminate ("always" if the run eliminates nothing, else
  // "never"), analysed for comparison: unknowns of the factorised system and its nnz(L).
  bool compared = false;
  std::string compared_note;
  std::int64_t other_unknowns = 0, other_factor_nnz = 0;
  double other_analyze_seconds = 0;
};

struct BenchResult {
  std::string name;
  std::string solver;
  int vertices = 0, faces = 0, iterations = 0;
  std::int64_t free_unknowns = 0, rows = 0, hessian_nnz = 0;
  double setup_seconds = 0;  // job creation (mesh, terms, pattern) + optimizer set-up
  double run_seconds = 0;
  double run_cpu_seconds = 0;  // user + system CPU time of the process during optimize()
  PhaseTimes mean;           // per iteration
  PhaseTimes min;            // fastest iteration's phases (total: the fastest iteration)
  double metric_initial = 0, metric_final = 0;
  double metric_best_seen = 0;  // smallest value over the iterations (and the input)
  std::vector<Threshold> thresholds;
  double peak_mib = 0;
  bool peak_is_own = false;  // VmHWM was reset before the job
  std::string reason;
  bool not_factorised = false;  // skipped because the factor failed or would not fit
  std::int64_t factor_nnz = 0;  // as the solver reports it (cholmod: supernodal storage)
  int factorizations = 0;       // factorize() calls, retried steps included
  int retries = 0;              // rejected trial steps
  int cg_last_iterations = 0;
  std::int64_t cg_total_iterations = 0;
  double cg_last_residual = 0;
  double energy = 0;            // total energy of the best iterate
  bool converged = false;
  bool skipped = false;         // not run: the estimate exceeded the memory limit
  FactorEstimate estimate;
};

struct BenchSettings {
  std::string metric;
  std::vector<double> thresholds;
  bool verbose = false;
  bool estimate = false;         // symbolic analysis before running (cholmod)
  bool eliminate = false;        // also analyse the other choice of solver.eliminate
  bool analyze_only = false;     // stop after the estimate
  double max_factor_gib = 16.0;  // skip the run if the estimate exceeds this
};

// Runs `recipe`, following `metric` against `thresholds`.
BenchResult bench_job(const std::string& name, const nlohmann::json& recipe, const Registry& registry,
                      const std::string& metric, const std::vector<double>& thresholds, bool verbose,
                      const BenchSettings* settings = nullptr) {
  using Clock = std::chrono::steady_clock;
  BenchResult b;
  b.peak_is_own = reset_peak_memory();
  const auto t0 = Clock::now();
  double excluded = 0;  // seconds of the bench's own analysis, not part of the run
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - t0).count() - excluded; };
  Job job = make_job(recipe, registry, ".");
  const double job_seconds = since();
  b.name = name;
  b.solver = job.options.solver.name;
  b.vertices = job.problem->mesh().num_vertices();
  b.faces = job.problem->mesh().num_faces();
  b.free_unknowns = job.problem->num_free();
  b.hessian_nnz = job.problem->hessian_pattern().nnz();
  b.rows = job.problem->num_rows();
  for (double t : thresholds) b.thresholds.push_back({t});
  if (settings && settings->estimate && b.solver == "cholmod") {
    const auto ta = Clock::now();
    FactorEstimate& e = b.estimate;
    e.rss_mib = resident_memory_mib();
    std::string failed;
    // The analysis the run's solver does (with its local elimination, if any).
    const auto groups = job.problem->elimination_groups();
    try {
      auto solver = make_schur_solver(job.options.solver, groups);
      solver->analyze(job.problem->hessian_pattern());
      e.factor_nnz = solver->stats().factor_nnz;
      e.eliminated_by_run = solver->stats().eliminated;
      e.factor_mib = factor_memory_mib(solver->stats(), b.hessian_nnz, job.options.solver.reuse);
    } catch (const Error& err) {
      failed = err.what();  // e.g. CHOLMOD_TOO_LARGE: nnz(L) beyond the int interface
    }
    e.analyze_seconds = std::chrono::duration<double>(Clock::now() - ta).count();
    e.estimate_mib = e.rss_mib + e.factor_mib;
    e.done = true;
    if (!failed.empty()) {
      std::fprintf(stderr, "  %s: symbolic analysis failed: %s\n", name.c_str(), failed.c_str());
      b.skipped = true;
      b.not_factorised = true;
      b.reason = "not factorised: symbolic analysis failed: " + failed;
      e.estimate_mib = 0;
    }
    if (settings->eliminate) {
      SolverOptions other = job.options.solver;
      other.eliminate = e.eliminated_by_run > 0 ? "never" : "always";
      const auto tr = Clock::now();
      try {
        auto solver = make_schur_solver(other, groups);
        solver->analyze(job.problem->hessian_pattern());
        e.other_unknowns = b.free_unknowns - solver->stats().eliminated;
        e.other_factor_nnz = solver->stats().factor_nnz;
        e.compared = true;
        e.compared_note = "solver.eliminate " + other.eliminate;
      } catch (const Error& err) {
        e.compared_note = std::string("symbolic analysis failed: ") + err.what();
      }
      e.other_analyze_seconds = std::chrono::duration<double>(Clock::now() - tr).count();
    }
    std::fprintf(stderr, "  %s: %lld unknowns (%d eliminated locally), nnz(H) %lld, nnz(L) %lld (analyze %.2f s), "
                 "resident %.0f MiB, estimated peak with the factor %.0f MiB%s\n",
                 name.c_str(), (long long)b.free_unknowns, e.eliminated_by_run, (long long)b.hessian_nnz,
                 (long long)e.factor_nnz, e.analyze_seconds, e.rss_mib, e.estimate_mib,
                 e.compared ? fmt::format("; with {}: {} unknowns factorised, nnz(L) {} (analyze {:.2f} s)",
                                          e.compared_note, e.other_unknowns, e.other_factor_nnz,
                                          e.other_analyze_seconds).c_str()
                            : (settings->eliminate ? ("; comparison: " + e.compared_note).c_str() : ""));
    excluded += std::chrono::duration<double>(Clock::now() - ta).count();
    if (b.skipped) {
      b.peak_mib = peak_memory_mib();
      return b;
    }
    if (settings->analyze_only || e.estimate_mib > settings->max_factor_gib * 1024.0) {
      b.skipped = true;
      b.not_factorised = !settings->analyze_only;
      b.reason = settings->analyze_only
                     ? "analyze only"
                     : fmt::format("not factorised: estimated peak {:.1f} GiB exceeds the limit {:g} GiB",
                                   e.estimate_mib / 1024.0, settings->max_factor_gib);
      b.peak_mib = peak_memory_mib();
      b.factor_nnz = e.factor_nnz;
      return b;
    }
  }
  double cumulative = 0;
  b.min.total = b.min.evaluate = b.min.assemble = b.min.factorize = b.min.solve = INFINITY;
  b.metric_best_seen = INFINITY;
  auto on_iteration = [&](const IterationRecord& r, const Problem&) {
    cumulative += r.time.total;
    for (const auto& m : r.metrics)
      if (m.name == metric) {
        b.metric_best_seen = std::min(b.metric_best_seen, m.value);
        for (auto& t : b.thresholds)
          if (t.iteration < 0 && m.value <= t.value) t.iteration = r.iteration, t.seconds = cumulative, t.wall = since();
      }
    if (verbose) {
      std::string ms;
      for (const auto& m : r.metrics) ms += fmt::format("  {} {:.3e}", m.name, m.value);
      std::fprintf(stderr, "  %s iter %d  %.3f s (evaluate %.3f assemble %.3f factorize %.3f solve %.3f) retries %d%s\n",
                   name.c_str(), r.iteration, r.time.total, r.time.evaluate, r.time.assemble, r.time.factorize,
                   r.time.solve, r.retries, ms.c_str());
    }
  };
  const double cpu0 = cpu_seconds();
  const RunReport report = optimize(*job.problem, job.options, on_iteration);
  b.run_cpu_seconds = cpu_seconds() - cpu0;
  b.setup_seconds = job_seconds + report.setup_seconds;
  b.run_seconds = report.seconds - report.setup_seconds;
  b.iterations = static_cast<int>(report.iterations.size());
  b.free_unknowns = report.free_unknowns;
  b.rows = report.rows;
  b.hessian_nnz = report.hessian_nnz;
  b.reason = report.reason;
  b.factor_nnz = report.solver.factor_nnz;
  b.factorizations = report.solver.factorize_count;
  b.cg_last_iterations = report.solver.last_iterations;
  b.cg_total_iterations = report.solver.total_iterations;
  b.cg_last_residual = report.solver.last_residual;
  b.energy = report.best.total;
  b.converged = report.converged;
  for (const auto& r : report.iterations) {
    b.mean.evaluate += r.time.evaluate;
    b.mean.assemble += r.time.assemble;
    b.mean.factorize += r.time.factorize;
    b.mean.solve += r.time.solve;
    b.mean.total += r.time.total;
    b.retries += r.retries;
    if (r.time.total < b.min.total) b.min = r.time;
  }
  if (b.iterations > 0) {
    const double n = b.iterations;
    b.mean.evaluate /= n, b.mean.assemble /= n, b.mean.factorize /= n, b.mean.solve /= n, b.mean.total /= n;
  } else {
    b.min = PhaseTimes{};
  }
  for (const auto& m : report.initial_metrics)
    if (m.name == metric) {
      b.metric_initial = m.value, b.metric_best_seen = std::min(b.metric_best_seen, m.value);
      for (auto& t : b.thresholds)  // the input already meets it: iteration 0
        if (m.value <= t.value) t.iteration = 0, t.seconds = 0, t.wall = b.setup_seconds;
    }
  for (const auto& m : report.best_metrics)
    if (m.name == metric) b.metric_final = m.value;
  if (!std::isfinite(b.metric_best_seen)) b.metric_best_seen = b.metric_final;
  b.peak_mib = peak_memory_mib();
  return b;
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) {
      const auto c = line.find(':');
      return c == std::string::npos ? line : line.substr(c + 2);
    }
  return "unknown CPU";
}

void print_table(const std::vector<BenchResult>& results, const std::string& metric) {
  std::printf("| mesh | V | F | free unknowns | iterations | %s initial -> final | to 1e-3: it / s (wall) | "
              "to 1e-4: it / s (wall) | s per iteration (evaluate+refresh / assemble / factorize / solve) | "
              "set-up s | peak MiB |\n",
              metric.c_str());
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& b : results) {
    if (b.skipped) continue;
    auto th = [&b](const Threshold& t) {
      return t.iteration < 0 ? fmt::format("not reached (best {:.2e})", b.metric_best_seen)
                             : fmt::format("{} / {:.3f} ({:.3f})", t.iteration, t.seconds, t.wall);
    };
    std::printf("| %s | %d | %d | %lld | %d | %.2e -> %.2e | %s | %s | %.4f (%.4f / %.4f / %.4f / %.4f) | %.2f | %.0f |\n",
                b.name.c_str(), b.vertices, b.faces, static_cast<long long>(b.free_unknowns), b.iterations,
                b.metric_initial, b.metric_final, th(b.thresholds[0]).c_str(), th(b.thresholds[1]).c_str(),
                b.mean.total, b.mean.evaluate, b.mean.assemble, b.mean.factorize, b.mean.solve, b.setup_seconds,
                b.peak_mib);
    std::fflush(stdout);
  }
}

// The second table: sizes of the linear system, factorisations, the best value when a
// threshold was not reached, the fastest iteration, the memory estimate.
void print_detail_table(const std::vector<BenchResult>& results, const std::string& metric) {
  std::printf("| mesh | solver | unknowns | nnz(H) | nnz(L) | factorisations (retries) | %s best | "
              "fastest iteration s (evaluate / assemble / factorize / solve) | estimated peak MiB | peak MiB | "
              "stop |\n",
              metric.c_str());
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& b : results) {
    const std::string est = b.estimate.done ? fmt::format("{:.0f}", b.estimate.estimate_mib) : std::string("-");
    const std::string nnzl = b.solver == "cholmod" ? fmt::format("{}", b.factor_nnz) : std::string("-");
    if (b.skipped) {
      std::printf("| %s | %s | %lld | %lld | %s | - | - | - | %s | %.0f | %s |\n", b.name.c_str(), b.solver.c_str(),
                  (long long)b.free_unknowns, (long long)b.hessian_nnz, nnzl.c_str(), est.c_str(), b.peak_mib,
                  b.reason.c_str());
      continue;
    }
    std::printf("| %s | %s | %lld | %lld | %s | %d (%d) | %.2e | %.4f (%.4f / %.4f / %.4f / %.4f) | %s | %.0f | %s |\n",
                b.name.c_str(), b.solver.c_str(), (long long)b.free_unknowns, (long long)b.hessian_nnz, nnzl.c_str(),
                b.factorizations, b.retries, b.metric_best_seen, b.min.total, b.min.evaluate, b.min.assemble,
                b.min.factorize, b.min.solve, est.c_str(), b.peak_mib, b.reason.c_str());
  }
  bool any = false;
  for (const auto& b : results) any = any || b.estimate.compared;
  if (any) {
    std::printf("\nlocal elimination of auxiliary unknowns (solver.eliminate), symbolic only:\n\n");
    std::printf("| mesh | run: unknowns factorised | run: nnz(L) | other choice | unknowns factorised | nnz(L) | ratio |\n");
    std::printf("|---|---|---|---|---|---|---|\n");
    for (const auto& b : results)
      if (b.estimate.compared)
        std::printf("| %s | %lld | %lld | %s | %lld | %lld | %.2f |\n", b.name.c_str(),
                    (long long)(b.free_unknowns - b.estimate.eliminated_by_run), (long long)b.estimate.factor_nnz,
                    b.estimate.compared_note.c_str(), (long long)b.estimate.other_unknowns,
                    (long long)b.estimate.other_factor_nnz,
                    static_cast<double>(b.estimate.other_factor_nnz) / static_cast<double>(b.estimate.factor_nnz));
  }
  std::fflush(stdout);
}

nlohmann::json result_json(const BenchResult& b) {
  auto phases = [](const PhaseTimes& t) {
    return nlohmann::json{{"evaluate", t.evaluate}, {"assemble", t.assemble}, {"factorize", t.factorize},
                          {"solve", t.solve}, {"total", t.total}};
  };
  nlohmann::json th = nlohmann::json::array();
  for (const auto& t : b.thresholds)
    th.push_back({{"value", t.value}, {"reached", t.iteration >= 0}, {"iteration", t.iteration},
                  {"iteration_seconds", t.seconds}, {"wall_seconds", t.wall}});
  nlohmann::json j = {{"mesh", b.name}, {"solver", b.solver}, {"vertices", b.vertices}, {"faces", b.faces},
                      {"unknowns", b.free_unknowns}, {"rows", b.rows}, {"hessian_nnz", b.hessian_nnz},
                      {"factor_nnz", b.factor_nnz}, {"skipped", b.skipped}, {"reason", b.reason},
                      {"iterations", b.iterations}, {"factorizations", b.factorizations}, {"retries", b.retries},
                      {"metric_initial", b.metric_initial}, {"metric_final", b.metric_final},
                      {"metric_best", b.metric_best_seen}, {"thresholds", th},
                      {"per_iteration_mean", phases(b.mean)}, {"per_iteration_min", phases(b.min)},
                      {"setup_seconds", b.setup_seconds}, {"run_seconds", b.run_seconds},
                      {"run_cpu_seconds", b.run_cpu_seconds},
                      {"peak_mib", b.peak_mib}, {"peak_is_own", b.peak_is_own}};
  if (b.solver == "cg" || b.solver == "pcg") j["cg"] = {{"last_iterations", b.cg_last_iterations},
                                                           {"total_iterations", b.cg_total_iterations},
                                                           {"last_residual", b.cg_last_residual}};
  if (b.estimate.done) {
    const auto& e = b.estimate;
    j["estimate"] = {{"factor_nnz", e.factor_nnz}, {"analyze_seconds", e.analyze_seconds}, {"resident_mib", e.rss_mib},
                     {"factor_mib", e.factor_mib}, {"estimated_peak_mib", e.estimate_mib}};
    j["estimate"]["eliminated"] = e.eliminated_by_run;
    if (e.compared)
      j["other_elimination"] = {{"choice", e.compared_note}, {"unknowns_factorised", e.other_unknowns},
                                {"factor_nnz", e.other_factor_nnz}, {"analyze_seconds", e.other_analyze_seconds}};
  }
  return j;
}

struct PlanarBenchArgs {
  std::vector<std::string> meshes;
  long large = 0;
  int large_iterations = 3;
  std::vector<long> generate_faces;
  std::string shape = "saddle";
  std::vector<std::string> solvers{"cholmod"};
  std::string ordering;
  int iterations = -1;
  double cg_tolerance = 0;
  int cg_max_iterations = -1;
  double max_factor_gib = 16.0;
  bool analyze_only = false, eliminate_normals = false, estimate = false;
  std::string json_out;
  bool verbose = false;
};

// A generated, perturbed quad mesh with about `faces` faces: a saddle grid (open, with a
// boundary that glides) or a torus (closed).
nlohmann::json generated_mesh(const std::string& shape, long faces, std::string& name) {
  if (shape == "saddle") {
    const int n = static_cast<int>(std::lround(std::sqrt(static_cast<double>(faces)))) + 1;
    const double spacing = 1.0 / (n - 1);
    name = fmt::format("saddle {}x{} quads, perturbed", n - 1, n - 1);
    return {{"generate", "saddle"}, {"n", n}, {"size", 1.0}, {"a", 0.5}, {"quad", true},
            {"perturb", 0.2 * spacing}, {"seed", 1}};
  }
  if (shape == "torus") {
    // R = 1, r = 0.4: segments / rings = R / r keeps the quads near square.
    const int rings = std::max(3, static_cast<int>(std::lround(std::sqrt(static_cast<double>(faces) * 0.4))));
    const int segments = std::max(3, static_cast<int>(std::lround(static_cast<double>(faces) / rings)));
    const double spacing = 2 * 3.141592653589793 * 0.4 / rings;
    name = fmt::format("torus {}x{} quads, perturbed", segments, rings);
    return {{"generate", "torus"}, {"R", 1.0}, {"r", 0.4}, {"segments", segments}, {"rings", rings},
            {"quad", true}, {"perturb", 0.2 * spacing}, {"seed", 1}};
  }
  throw InputError("kappa bench planar: --shape must be saddle or torus, got '" + shape + "'");
}

void add_bench_planar(CLI::App& bench, GlobalOptions& g) {
  auto a = std::make_shared<PlanarBenchArgs>();
  auto* c = bench.add_subcommand("planar", "class planar on quad meshes: time to planarity 1e-3 and 1e-4, phases, memory");
  c->add_option("meshes", a->meshes, "quad / polygon meshes to run (default class settings)")->type_name("MESH");
  c->add_option("--large", a->large, "also a generated, perturbed quad saddle with about this many faces")
      ->type_name("FACES");
  c->add_option("--large-iterations", a->large_iterations, "iterations on generated meshes (default 3)");
  c->add_option("--generate-faces", a->generate_faces,
                "generated, perturbed quad meshes of about these many faces (a ladder, comma separated)")
      ->delimiter(',')
      ->type_name("FACES");
  c->add_option("--shape", a->shape, "generated mesh: saddle (default, open) or torus (closed)");
  c->add_option("--solvers", a->solvers, "linear solvers to run each mesh with (default cholmod; e.g. cholmod,cg)")
      ->delimiter(',');
  c->add_option("--ordering", a->ordering, "cholmod fill-reducing ordering: auto, amd, metis (class default), nesdis");
  c->add_option("--iterations", a->iterations, "iteration limit on the given meshes (default: the class's)");
  c->add_option("--cg-tolerance", a->cg_tolerance, "cg relative residual (default: the solver's, 1e-10)");
  c->add_option("--cg-max-iterations", a->cg_max_iterations, "cg iterations per solve (default: the solver's, 2 n)");
  c->add_flag("--estimate", a->estimate,
              "symbolic analysis first on every mesh (always on for generated meshes with cholmod): nnz(L) and the "
              "estimated memory peak");
  c->add_option("--max-factor-gib", a->max_factor_gib,
                "do not factorise when the estimated peak exceeds this (GiB, default 16)");
  c->add_flag("--analyze-only", a->analyze_only, "only the symbolic analysis and the estimate, no iterations");
  c->add_flag("--eliminate-normals", a->eliminate_normals,
              "also analyse the other choice of solver.eliminate (local elimination of auxiliary unknowns such as "
              "the face normals): nnz(L) of both");
  c->add_option("--json", a->json_out, "also write every result as JSON");
  c->add_flag("--verbose", a->verbose, "one line per iteration on stderr");
  c->final_callback([a, &g] {
    if (a->meshes.empty() && a->large <= 0 && a->generate_faces.empty())
      throw InputError("kappa bench planar: give meshes and/or --large FACES or --generate-faces N,...");
    Session s;
    s.load(g.plugin_dirs);
    const std::string metric = "planarity_max";
    std::printf("kappa bench planar: %s, %d hardware threads, %s\n\n", cpu_model().c_str(),
                static_cast<int>(std::thread::hardware_concurrency()), "class planar defaults");
    std::vector<BenchResult> results;
    BenchSettings settings;
    settings.metric = metric;
    settings.thresholds = {1e-3, 1e-4};
    settings.verbose = a->verbose || g.verbose;
    settings.eliminate = a->eliminate_normals;
    settings.analyze_only = a->analyze_only;
    settings.max_factor_gib = a->max_factor_gib;
    auto run = [&](const std::string& name, nlohmann::json recipe, bool generated) {
      for (const auto& solver : a->solvers) {
        nlohmann::json so = {{"name", solver}};
        if (!a->ordering.empty()) so["ordering"] = a->ordering;
        if (a->cg_tolerance > 0) so["cg_tolerance"] = a->cg_tolerance;
        if (a->cg_max_iterations >= 0) so["cg_max_iterations"] = a->cg_max_iterations;
        recipe["solver"] = so;
        BenchSettings here = settings;
        here.estimate = generated || a->estimate || a->analyze_only || a->eliminate_normals;
        const std::string label = a->solvers.size() > 1 ? fmt::format("{} [{}]", name, solver) : name;
        results.push_back(bench_job(label, recipe, s.registry, metric, settings.thresholds, settings.verbose, &here));
        // A mesh whose factor does not fit is still run, with the iterative back end.
        const bool over_budget = results.back().skipped && !a->analyze_only &&
                                 results.back().not_factorised;
        const bool pcg_listed = std::find(a->solvers.begin(), a->solvers.end(), "pcg") != a->solvers.end();
        if (over_budget && solver != "pcg" && !pcg_listed) {
          std::fprintf(stderr, "  %s: %s; running it with solver pcg instead (--solvers pcg skips the analysis)\n",
                       name.c_str(), results.back().reason.c_str());
          recipe["solver"]["name"] = "pcg";
          recipe["solver"].erase("cg_tolerance");
          if (a->cg_tolerance > 0) recipe["solver"]["cg_tolerance"] = a->cg_tolerance;
          BenchSettings iterative = settings;
          iterative.estimate = false;
          results.push_back(bench_job(fmt::format("{} [pcg: the factor exceeds the budget]", name), recipe, s.registry,
                                      metric, settings.thresholds, settings.verbose, &iterative));
        }
      }
    };
    for (const auto& m : a->meshes) {
      nlohmann::json r = {{"mesh", {{"file", m}}}, {"class", "planar"}};
      if (a->iterations > 0) r["stop"] = {{"max_iterations", a->iterations}};
      run(m, r, false);
    }
    // --large (a contract): one saddle; --generate-faces: a ladder of --shape.
    std::vector<std::pair<long, std::string>> ladder;
    for (const long faces : a->generate_faces) ladder.emplace_back(faces, a->shape);
    if (a->large > 0) ladder.emplace_back(a->large, "saddle");
    for (const auto& [faces, shape] : ladder) {
      if (faces <= 0) throw InputError("kappa bench planar: --generate-faces needs positive counts");
      std::string name;
      const nlohmann::json mesh = generated_mesh(shape, faces, name);
      run(name, {{"mesh", mesh}, {"class", "planar"}, {"stop", {{"max_iterations", a->large_iterations}}}}, true);
    }
    std::printf("\n");
    print_table(results, metric);
    std::printf("\n");
    print_detail_table(results, metric);
    if (!a->json_out.empty()) {
      nlohmann::json rows = nlohmann::json::array();
      for (const auto& b : results) rows.push_back(result_json(b));
      write_file_atomically(a->json_out, rows.dump(1) + "\n");
    }
  });
}

}  // namespace

// kappa bench minimal: the minimal class on cylinders of increasing size with each linear
// solver; per-phase time per iteration, nnz(L), cholmod's speed-up over cg in one run.
void add_bench_minimal(CLI::App& bench, GlobalOptions& g) {
  struct Args {
    std::vector<std::string> sizes{"20x11", "40x21", "80x41", "160x81", "320x161"};
    std::vector<std::string> solvers{"cholmod", "ldlt", "cg"};
    int cg_max_vertices = 4000, ldlt_max_vertices = 15000, iterations = 100;
    std::string json_out;
  };
  auto a = std::make_shared<Args>();
  auto* c = bench.add_subcommand("minimal", "minimal class on cylinders of increasing size, each solver");
  c->add_option("--sizes", a->sizes, "segments x rings, e.g. 40x21 (repeatable or comma separated)")->delimiter(',');
  c->add_option("--solvers", a->solvers, "solvers to compare")->delimiter(',');
  c->add_option("--cg-max-vertices", a->cg_max_vertices, "skip cg above this many vertices");
  c->add_option("--ldlt-max-vertices", a->ldlt_max_vertices, "skip ldlt above this many vertices");
  c->add_option("--iterations", a->iterations, "iteration limit per run");
  c->add_option("--json", a->json_out, "also write the rows as JSON");
  c->final_callback([a, &g] {
    Session s;
    s.load(g.plugin_dirs);
    std::printf("%-9s %7s %9s %10s %11s %-8s %4s %10s %9s %9s %9s %9s %9s %8s\n", "size", "|V|", "unknowns",
                "nnz(H)", "nnz(L)", "solver", "it", "energy", "eval", "assemble", "factorize", "solve",
                "iter", "total");
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& size : a->sizes) {
      int seg = 0, rings = 0;
      if (std::sscanf(size.c_str(), "%dx%d", &seg, &rings) != 2 || seg < 3 || rings < 2)
        throw InputError("--sizes entry '" + size + "' must be SEGMENTSxRINGS, e.g. 40x21");
      std::map<std::string, BenchResult> by_solver;
      for (const auto& solver : a->solvers) {
        const int v = seg * rings;
        if ((solver == "cg" && v > a->cg_max_vertices) || (solver == "ldlt" && v > a->ldlt_max_vertices)) continue;
        const nlohmann::json recipe = {
            {"mesh", {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0}, {"segments", seg}, {"rings", rings}}},
            {"class", "minimal"},
            {"solver", {{"name", solver}}},
            {"stop", {{"max_iterations", a->iterations}}}};
        const BenchResult b = bench_job(size, recipe, s.registry, "", {}, false);
        by_solver[solver] = b;
        const auto& t = b.mean;
        const double seconds = b.setup_seconds + b.run_seconds;
        std::printf("%-9s %7d %9lld %10lld %11lld %-8s %4d %10.3e %8.4fs %8.4fs %8.4fs %8.4fs %8.4fs %7.2fs\n",
                    size.c_str(), b.vertices, (long long)b.free_unknowns, (long long)b.hessian_nnz,
                    (long long)b.factor_nnz, solver.c_str(), b.iterations, b.energy, t.evaluate, t.assemble,
                    t.factorize, t.solve, t.total, seconds);
        std::fflush(stdout);
        rows.push_back({{"size", size}, {"vertices", b.vertices}, {"unknowns", b.free_unknowns},
                        {"hessian_nnz", b.hessian_nnz}, {"factor_nnz", b.factor_nnz}, {"solver", solver},
                        {"iterations", b.iterations}, {"converged", b.converged}, {"energy", b.energy},
                        {"seconds", seconds},
                        {"per_iteration", {{"evaluate", t.evaluate}, {"assemble", t.assemble},
                                           {"factorize", t.factorize}, {"solve", t.solve}, {"total", t.total}}}});
      }
      if (by_solver.count("cholmod") && by_solver.count("cg")) {
        const auto& ch = by_solver["cholmod"];
        const auto& cg = by_solver["cg"];
        std::printf("          cholmod vs cg on %s: %.1fx faster in total, final energies %.3e vs %.3e\n",
                    size.c_str(), (cg.setup_seconds + cg.run_seconds) / (ch.setup_seconds + ch.run_seconds),
                    ch.energy, cg.energy);
      }
      if (by_solver.count("cholmod")) {
        const auto& t = by_solver["cholmod"].mean;
        std::printf("          cholmod %s: evaluation + assembly %.1f%% of an iteration\n", size.c_str(),
                    100.0 * (t.evaluate + t.assemble) / t.total);
      }
    }
    std::printf("peak memory %.1f MiB\n", peak_memory_mib());
    if (!a->json_out.empty()) write_file_atomically(a->json_out, rows.dump(1) + "\n");
  });
}


namespace {

// The neck radius a of the catenoid r = a cosh(z / a) through two circles of radius r0 at
// z = +-h/2 (the larger root: the stable catenoid).
double catenoid_neck_radius(double r0, double h) {
  double a = 0.85 * r0;
  for (int i = 0; i < 100; ++i) {
    const double u = 0.5 * h / a;
    a -= (a * std::cosh(u) - r0) / (std::cosh(u) - u * std::sinh(u));
  }
  return a;
}

double catenoid_max_radial_error(const std::vector<Vec3>& p, double a) {
  double err = 0;
  for (const auto& q : p) {
    const double exact = a * std::cosh(q.z() / a);
    err = std::max(err, std::abs(std::hypot(q.x(), q.y()) - exact) / exact);
  }
  return err;
}

// The executable `name` on PATH, or "" (a name with a '/' is taken as a path).
std::string find_on_path(const std::string& name) {
  if (name.find('/') != std::string::npos) return access(name.c_str(), X_OK) == 0 ? name : "";
  const char* path = std::getenv("PATH");
  const std::string dirs = path ? path : "";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string candidate = dirs.substr(start, end - start) + "/" + name;
    if (end > start && access(candidate.c_str(), X_OK) == 0) return candidate;
    start = end + 1;
  }
  return "";
}

// Surface Evolver's datafile of a mesh whose boundary vertices and edges are fixed.
std::string evolver_datafile(const Mesh& m, const std::vector<Vec3>& p) {
  std::string out = "vertices\n";
  for (int v = 0; v < m.num_vertices(); ++v)
    out += fmt::format("{} {:.17g} {:.17g} {:.17g}{}\n", v + 1, p[v].x(), p[v].y(), p[v].z(),
                       m.is_boundary_vertex(v) ? " fixed" : "");
  std::map<std::pair<int, int>, int> edge_id;
  std::vector<std::pair<int, int>> edges;
  auto id = [&](int a, int b) {
    if (const auto it = edge_id.find({b, a}); it != edge_id.end()) return -it->second;
    const auto [it, added] = edge_id.try_emplace({a, b}, static_cast<int>(edges.size()) + 1);
    if (added) edges.emplace_back(a, b);
    return it->second;
  };
  std::string faces = "faces\n";
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fv = m.face_vertices(f);
    faces += fmt::format("{}", f + 1);
    for (size_t k = 0; k < fv.size(); ++k) faces += fmt::format(" {}", id(fv[k], fv[(k + 1) % fv.size()]));
    faces += "\n";
  }
  out += "edges\n";
  for (size_t e = 0; e < edges.size(); ++e) {
    const auto [a, b] = edges[e];
    const bool boundary = !edge_id.count({b, a});  // one face only
    out += fmt::format("{} {} {}{}\n", e + 1, a + 1, b + 1, boundary ? " fixed" : "");
  }
  return out + faces;
}

struct EvolverRun {
  bool ok = false;
  double seconds = 0, load_seconds = 0, area = NAN;
  std::vector<Vec3> positions;
  std::string error;
};

// `evolver -f CMDS DATAFILE`: its wall time, the area that `print total_area` printed and
// the vertices that `list vertices` printed.
EvolverRun run_evolver(const std::string& evolver, const std::filesystem::path& dir, const std::string& tag,
                       const std::string& commands, int num_vertices) {
  using Clock = std::chrono::steady_clock;
  EvolverRun r;
  const auto fe = dir / (tag + ".fe"), cmd = dir / (tag + ".cmd"), out = dir / (tag + ".out");
  write_file_atomically(cmd.string(), commands);
  const std::string line =
      fmt::format("'{}' -f '{}' '{}' > '{}' 2>&1 < /dev/null", evolver, cmd.string(), fe.string(), out.string());
  const auto t0 = Clock::now();
  const int status = std::system(line.c_str());
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  if (status != 0) {
    r.error = fmt::format("evolver exited with status {}", status);
    return r;
  }
  std::ifstream in(out);
  r.positions.assign(num_vertices, Vec3::Constant(NAN));
  int found = 0;
  std::string l;
  while (std::getline(in, l)) {
    std::istringstream t(l);
    // The leading numbers of the line (a vertex: id x y z, then attributes such as "fixed").
    std::vector<double> numbers;
    std::string word;
    bool only_numbers = true;
    while (t >> word) {
      char* end = nullptr;
      const double d = std::strtod(word.c_str(), &end);
      if (end == word.c_str() || *end != '\0') {
        only_numbers = false;
        break;
      }
      numbers.push_back(d);
    }
    if (only_numbers && numbers.size() == 1 && std::isnan(r.area)) r.area = numbers[0];
    if (numbers.size() >= 4 && numbers[0] >= 1 && numbers[0] <= num_vertices && numbers[0] == std::floor(numbers[0])) {
      r.positions[static_cast<int>(numbers[0]) - 1] = Vec3(numbers[1], numbers[2], numbers[3]);
      ++found;
    }
  }
  r.ok = found >= num_vertices;
  if (!r.ok) r.error = fmt::format("evolver listed {} of {} vertices", found, num_vertices);
  return r;
}

// kappa bench evolver: the catenoid (kappa gen cylinder, radius 1, height 1, both circles
// fixed) by the minimal class and by Surface Evolver's Newton iteration (hessian_seek,
// then hessian steps) on identical meshes, in one run.
void add_bench_evolver(CLI::App& bench, GlobalOptions& g) {
  struct Args {
    std::vector<std::string> sizes{"20x11", "40x21", "80x41", "160x81"};
    std::string evolver = "evolver";
    int newton_steps = 5;
    std::string json_out;
  };
  auto a = std::make_shared<Args>();
  auto* c = bench.add_subcommand(
      "evolver", "the catenoid by the minimal class and by Surface Evolver's Newton iteration, side by side");
  c->footer(
      "Per size: kappa's minimal class with normal motion (the algorithm of Evolver's hessian_normal) and\n"
      "with its default recipe, and `evolver -f CMDS mesh.fe` running hessian_seek and N hessian steps on\n"
      "the same mesh (boundary fixed). Times: kappa in-process (set-up + iterations) and the history's\n"
      "iteration time; Evolver's process wall time, and its Newton part (wall time minus that of a run\n"
      "that only loads the datafile). Max radial error against the smooth catenoid. Skips Evolver with a\n"
      "message where it is absent (Debian: apt-get install evolver-nox).");
  c->add_option("--sizes", a->sizes, "segments x rings (comma separated)")->delimiter(',');
  c->add_option("--evolver", a->evolver, "the Surface Evolver executable (default: evolver on PATH)");
  c->add_option("--newton-steps", a->newton_steps, "hessian steps after hessian_seek (default 5)")
      ->check(CLI::Range(1, 100));
  c->add_option("--json", a->json_out, "also write the rows as JSON");
  c->final_callback([a, &g] {
    using Clock = std::chrono::steady_clock;
    const std::string evolver = find_on_path(a->evolver);
    if (evolver.empty())
      std::printf("skipped Surface Evolver: '%s' not found (Debian: apt-get install evolver-nox)\n",
                  a->evolver.c_str());
    Session s;
    s.load(g.plugin_dirs);
    std::string tmpl = (std::filesystem::temp_directory_path() / "kappa-bench-evolver-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw InputError("bench evolver: cannot create a temporary folder");
    const std::filesystem::path dir(tmpl);
    const double neck = catenoid_neck_radius(1.0, 1.0);
    std::printf("%-7s %6s | kappa normal motion: %3s %8s %8s %8s | default: %3s %8s %8s | evolver: %8s %8s %8s\n",
                "size", "|V|", "it", "iter s", "wall s", "error", "it", "wall s", "error", "wall s", "newton s",
                "error");
    nlohmann::json rows = nlohmann::json::array();
    for (const auto& size : a->sizes) {
      int seg = 0, rings = 0;
      if (std::sscanf(size.c_str(), "%dx%d", &seg, &rings) != 2 || seg < 3 || rings < 2)
        throw InputError("--sizes entry '" + size + "' must be SEGMENTSxRINGS, e.g. 40x21");
      const nlohmann::json mesh = {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0},
                                   {"segments", seg}, {"rings", rings}};
      struct KappaRun {
        int iterations = 0;
        double iteration_seconds = 0, wall = 0, error = 0;
        bool converged = false;
      };
      auto run_kappa = [&](const std::string& motion) {
        nlohmann::json recipe = {{"mesh", mesh}, {"class", "minimal"}};
        if (!motion.empty()) recipe["solver"] = {{"motion", motion}};
        const auto t0 = Clock::now();
        Job job = make_job(recipe, s.registry, ".");
        const RunReport rep = optimize(*job.problem, job.options);
        KappaRun k;
        k.wall = std::chrono::duration<double>(Clock::now() - t0).count();
        k.iterations = static_cast<int>(rep.iterations.size());
        for (const auto& it : rep.iterations) k.iteration_seconds += it.time.total;
        k.error = catenoid_max_radial_error(job.problem->model_positions(), neck);
        k.converged = rep.converged;
        return k;
      };
      const KappaRun normal = run_kappa("normal"), dflt = run_kappa("");
      EvolverRun ev;
      if (!evolver.empty()) {
        Job job = make_job({{"mesh", mesh}, {"class", "minimal"}}, s.registry, ".");
        const Mesh& m = job.problem->mesh();
        write_file_atomically((dir / (size + ".fe")).string(), evolver_datafile(m, job.problem->model_positions()));
        std::string cmds = "hessian_seek\n";
        for (int i = 0; i < a->newton_steps; ++i) cmds += "hessian\n";
        ev = run_evolver(evolver, dir, size, cmds + "print total_area\nlist vertices\nquit\n", m.num_vertices());
        ev.load_seconds = run_evolver(evolver, dir, size + "-load", "quit\n", 0).seconds;
        if (!ev.ok) std::printf("  evolver on %s: %s\n", size.c_str(), ev.error.c_str());
      }
      const double ev_error = ev.ok ? catenoid_max_radial_error(ev.positions, neck) : NAN;
      std::printf("%-7s %6d |                      %3d %8.4f %8.4f %7.4f%% |          %3d %8.4f %7.4f%% |          "
                  "%8.4f %8.4f %7.4f%%\n",
                  size.c_str(), seg * rings, normal.iterations, normal.iteration_seconds, normal.wall,
                  100 * normal.error, dflt.iterations, dflt.wall, 100 * dflt.error, ev.seconds,
                  ev.seconds - ev.load_seconds, 100 * ev_error);
      std::fflush(stdout);
      auto kappa_json = [](const KappaRun& k) {
        return nlohmann::json{{"iterations", k.iterations}, {"iteration_seconds", k.iteration_seconds},
                              {"wall_seconds", k.wall}, {"max_radial_error", k.error}, {"converged", k.converged}};
      };
      rows.push_back({{"size", size},
                      {"vertices", seg * rings},
                      {"kappa_normal", kappa_json(normal)},
                      {"kappa_default", kappa_json(dflt)},
                      {"evolver", {{"ran", ev.ok},
                                   {"wall_seconds", ev.seconds},
                                   {"load_seconds", ev.load_seconds},
                                   {"newton_steps", a->newton_steps},
                                   {"max_radial_error", ev.ok ? nlohmann::json(ev_error) : nlohmann::json(nullptr)},
                                   {"area", std::isfinite(ev.area) ? nlohmann::json(ev.area) : nlohmann::json(nullptr)}}}});
    }
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
    if (!a->json_out.empty()) write_file_atomically(a->json_out, rows.dump(1) + "\n");
  });
}

}  // namespace

// kappa bench autodiff: the per-iteration work (refresh + evaluate of all rows) of a term
// with a hand-written gradient against the same rows written as a residual only
// (kappa/residual_term.h), on one thread, on a generated cylinder; the best and the median
// of the repeats, and the largest difference of the rows (they must be the same rows).
void add_bench_autodiff(CLI::App& bench, GlobalOptions& g) {
  struct Args {
    std::string size = "400x201";
    std::string hand = "fairness_edge_length", autodiff = "fairness_edge_length_autodiff";
    int repeats = 30;
    bool quads = false;
    std::string json_out;
  };
  auto a = std::make_shared<Args>();
  auto* c = bench.add_subcommand("autodiff", "a hand-written gradient against dual numbers (kappa/residual_term.h): "
                                             "refresh + evaluate time of the same rows");
  c->add_option("--size", a->size, "cylinder segments x rings");
  c->add_option("--hand", a->hand, "the term with the hand-written gradient");
  c->add_option("--autodiff", a->autodiff, "the same rows written as a residual only");
  c->add_option("--repeats", a->repeats, "timed refresh + evaluate passes per term (>= 1)");
  c->add_flag("--quads", a->quads, "a quad cylinder instead of triangles");
  c->add_option("--json", a->json_out, "also write the results as JSON");
  c->final_callback([a, &g] {
    int seg = 0, rings = 0;
    if (std::sscanf(a->size.c_str(), "%dx%d", &seg, &rings) != 2 || seg < 3 || rings < 2)
      throw InputError("kappa bench autodiff: --size '" + a->size + "' must be SEGMENTSxRINGS, e.g. 400x201");
    if (a->repeats < 1) throw InputError("kappa bench autodiff: --repeats must be at least 1");
    Session s;
    s.load(g.plugin_dirs);
    ShapeSpec spec{"cylinder", {{"segments", seg}, {"rings", rings}}, a->quads};
    const Mesh mesh = Mesh::build(generate(spec).soup, "cylinder " + a->size);
    struct Run {
      std::string term;
      int rows = 0;
      double best = 0, median = 0;  // seconds per refresh + evaluate
      std::vector<double> residual, gradient;
    };
    std::vector<Run> runs;
    std::vector<std::unique_ptr<Problem>> problems;
    for (const std::string& name : {a->hand, a->autodiff}) {
      const TermInfo* info = s.registry.find_term(name);
      if (!info) throw InputError("kappa bench autodiff: unknown term '" + name + "'");
      auto p = std::make_unique<Problem>(mesh);
      p->add_term(name, info->row_class, info->create(Registry::resolve_params(info->params, {}, name)));
      p->setup();  // a term that needs other terms' blocks is refused here (one line, exit 2)
      p->refresh(0);
      Run r{name, p->num_rows()};
      r.residual.assign(p->num_rows(), 0.0);
      r.gradient.assign(p->row_start().back(), 0.0);
      const RowOutput out(r.residual.data(), r.gradient.data(), p->row_start().data());
      const Context ctx = p->context(0);
      Term& term = *p->terms()[0].term;
      std::vector<double> times;
      tbb::task_arena serial(1);
      serial.execute([&] {
        for (int k = 0; k < a->repeats + 1; ++k) {  // the first pass warms the caches, untimed
          const auto t0 = std::chrono::steady_clock::now();
          term.refresh(ctx);
          term.evaluate(ctx, 0, r.rows, out);
          const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          if (k > 0) times.push_back(t);
        }
      });
      std::sort(times.begin(), times.end());
      r.best = times.front();
      r.median = times[times.size() / 2];
      runs.push_back(std::move(r));
      problems.push_back(std::move(p));
    }
    const Run &h = runs[0], &d = runs[1];
    if (h.rows != d.rows || problems[0]->row_support() != problems[1]->row_support())
      throw InputError(fmt::format("kappa bench autodiff: '{}' and '{}' do not have the same rows ({} and {} rows; "
                                   "same supports required)", h.term,
                                   d.term, h.rows, d.rows));
    double dr = 0, dg = 0;
    for (size_t i = 0; i < h.residual.size(); ++i) dr = std::max(dr, std::abs(h.residual[i] - d.residual[i]));
    for (size_t i = 0; i < h.gradient.size(); ++i) dg = std::max(dg, std::abs(h.gradient[i] - d.gradient[i]));
    std::printf("kappa bench autodiff: %s, one thread, %s cylinder %s (%d vertices, %d faces), %d repeats\n",
                cpu_model().c_str(), a->quads ? "quad" : "triangle", a->size.c_str(), mesh.num_vertices(),
                mesh.num_faces(), a->repeats);
    std::printf("%-32s %9s %12s %12s %10s\n", "term", "rows", "best", "median", "ns/row");
    for (const Run& r : runs)
      std::printf("%-32s %9d %10.3f ms %10.3f ms %10.1f\n", r.term.c_str(), r.rows, 1e3 * r.best, 1e3 * r.median,
                  1e9 * r.best / std::max(r.rows, 1));
    std::printf("ratio autodiff / hand-written: %.2f (best), %.2f (median); largest difference: residual %.1e, "
                "gradient %.1e\n",
                d.best / h.best, d.median / h.median, dr, dg);
    if (!a->json_out.empty()) {
      nlohmann::json j = {{"cpu", cpu_model()}, {"mesh", a->size}, {"quads", a->quads},
                          {"vertices", mesh.num_vertices()}, {"faces", mesh.num_faces()}, {"repeats", a->repeats},
                          {"ratio_best", d.best / h.best}, {"ratio_median", d.median / h.median},
                          {"max_residual_difference", dr}, {"max_gradient_difference", dg}};
      for (const Run& r : runs)
        j["terms"].push_back({{"term", r.term}, {"rows", r.rows}, {"best_seconds", r.best}, {"median_seconds", r.median}});
      write_file_atomically(a->json_out, j.dump(1) + "\n");
    }
  });
}

// bench_curvature.cpp: the curvature estimators on meshes with exact curvature.
void add_bench_curvature(CLI::App& bench, GlobalOptions& g);
// bench_batch.cpp: kappa batch over folders of test meshes, jobs per hour and overhead.
void add_bench_batch(CLI::App& bench, GlobalOptions& g);

void add_bench(CLI::App& app, GlobalOptions& g) {
  auto* bench = app.add_subcommand("bench", "benchmarks: timed runs of a class (see `kappa bench --help`)");
  bench->require_subcommand(1);
  add_bench_minimal(*bench, g);
  add_bench_evolver(*bench, g);
  add_bench_planar(*bench, g);
  add_bench_curvature(*bench, g);
  add_bench_batch(*bench, g);
  add_bench_autodiff(*bench, g);
}

}  // namespace kappa::cli
