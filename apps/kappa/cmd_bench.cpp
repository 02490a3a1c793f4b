// kappa bench: timed runs of a surface class on given or generated meshes.
//   kappa bench planar [MESH...] [--large FACES] [--iterations N]
// The general part (bench_job) runs a job and collects per-phase times, the iterations
// and times at which a metric first falls below thresholds, and the memory peak; a
// subcommand per class chooses meshes, recipe and thresholds (`kappa bench minimal`
// can be added next to `planar`).
#include "commands.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <string>
#include <thread>

namespace kappa::cli {

namespace {

// Peak resident set size of this process (VmHWM), in MiB; 0 if unknown.
double peak_memory_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0.0;
}

struct Threshold {
  double value = 0;
  int iteration = -1;    // first iteration at or below the value (-1: never)
  double seconds = 0;    // sum of iteration times up to and including it
  double wall = 0;       // wall time from job creation (set-up included)
};

struct BenchResult {
  std::string name;
  int vertices = 0, faces = 0, iterations = 0;
  std::int64_t free_unknowns = 0, rows = 0, hessian_nnz = 0;
  double setup_seconds = 0;  // job creation (mesh, terms, pattern) + optimizer set-up
  double run_seconds = 0;
  PhaseTimes mean;           // per iteration
  double metric_initial = 0, metric_final = 0;
  std::vector<Threshold> thresholds;
  double peak_mib = 0;
  std::string reason;
  std::int64_t factor_nnz = 0;  // as the solver reports it (cholmod: supernodal storage)
  double energy = 0;            // total energy of the best iterate
  bool converged = false;
};

// Runs `recipe`, following `metric` against `thresholds`.
BenchResult bench_job(const std::string& name, const nlohmann::json& recipe, const Registry& registry,
                      const std::string& metric, const std::vector<double>& thresholds, bool verbose) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  auto since = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  Job job = make_job(recipe, registry, ".");
  const double job_seconds = since();
  BenchResult b;
  b.name = name;
  b.vertices = job.problem->mesh().num_vertices();
  b.faces = job.problem->mesh().num_faces();
  for (double t : thresholds) b.thresholds.push_back({t});
  double cumulative = 0;
  auto on_iteration = [&](const IterationRecord& r, const Problem&) {
    cumulative += r.time.total;
    for (const auto& m : r.metrics)
      if (m.name == metric)
        for (auto& t : b.thresholds)
          if (t.iteration < 0 && m.value <= t.value) t.iteration = r.iteration, t.seconds = cumulative, t.wall = since();
    if (verbose) {
      std::string ms;
      for (const auto& m : r.metrics) ms += fmt::format("  {} {:.3e}", m.name, m.value);
      std::fprintf(stderr, "  %s iter %d  %.3f s (evaluate %.3f assemble %.3f factorize %.3f solve %.3f)%s\n",
                   name.c_str(), r.iteration, r.time.total, r.time.evaluate, r.time.assemble, r.time.factorize,
                   r.time.solve, ms.c_str());
    }
  };
  const RunReport report = optimize(*job.problem, job.options, on_iteration);
  b.setup_seconds = job_seconds + report.setup_seconds;
  b.run_seconds = report.seconds - report.setup_seconds;
  b.iterations = static_cast<int>(report.iterations.size());
  b.free_unknowns = report.free_unknowns;
  b.rows = report.rows;
  b.hessian_nnz = report.hessian_nnz;
  b.reason = report.reason;
  b.factor_nnz = report.solver.factor_nnz;
  b.energy = report.best.total;
  b.converged = report.converged;
  for (const auto& r : report.iterations) {
    b.mean.evaluate += r.time.evaluate;
    b.mean.assemble += r.time.assemble;
    b.mean.factorize += r.time.factorize;
    b.mean.solve += r.time.solve;
    b.mean.total += r.time.total;
  }
  if (b.iterations > 0) {
    const double n = b.iterations;
    b.mean.evaluate /= n, b.mean.assemble /= n, b.mean.factorize /= n, b.mean.solve /= n, b.mean.total /= n;
  }
  for (const auto& m : report.initial_metrics)
    if (m.name == metric) b.metric_initial = m.value;
  for (const auto& m : report.best_metrics)
    if (m.name == metric) b.metric_final = m.value;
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
    auto th = [](const Threshold& t) {
      return t.iteration < 0 ? std::string("not reached") : fmt::format("{} / {:.3f} ({:.3f})", t.iteration, t.seconds, t.wall);
    };
    std::printf("| %s | %d | %d | %lld | %d | %.2e -> %.2e | %s | %s | %.4f (%.4f / %.4f / %.4f / %.4f) | %.2f | %.0f |\n",
                b.name.c_str(), b.vertices, b.faces, static_cast<long long>(b.free_unknowns), b.iterations,
                b.metric_initial, b.metric_final, th(b.thresholds[0]).c_str(), th(b.thresholds[1]).c_str(),
                b.mean.total, b.mean.evaluate, b.mean.assemble, b.mean.factorize, b.mean.solve, b.setup_seconds,
                b.peak_mib);
    std::fflush(stdout);
  }
}

struct PlanarBenchArgs {
  std::vector<std::string> meshes;
  long large = 0;
  int large_iterations = 3;
  bool verbose = false;
};

void add_bench_planar(CLI::App& bench, GlobalOptions& g) {
  auto a = std::make_shared<PlanarBenchArgs>();
  auto* c = bench.add_subcommand("planar", "class planar on quad meshes: time to planarity 1e-3 and 1e-4, phases, memory");
  c->add_option("meshes", a->meshes, "quad / polygon meshes to run (default class settings)")->type_name("MESH");
  c->add_option("--large", a->large, "also a generated, perturbed quad saddle with about this many faces")
      ->type_name("FACES");
  c->add_option("--large-iterations", a->large_iterations, "iterations on the generated mesh (default 3)");
  c->add_flag("--verbose", a->verbose, "one line per iteration on stderr");
  c->final_callback([a, &g] {
    if (a->meshes.empty() && a->large <= 0) throw InputError("kappa bench planar: give meshes and/or --large FACES");
    Session s;
    s.load(g.plugin_dirs);
    const std::string metric = "planarity_max";
    std::printf("kappa bench planar: %s, %d hardware threads, %s\n\n", cpu_model().c_str(),
                static_cast<int>(std::thread::hardware_concurrency()), "class planar defaults");
    std::vector<BenchResult> results;
    auto run = [&](const std::string& name, const nlohmann::json& recipe) {
      results.push_back(bench_job(name, recipe, s.registry, metric, {1e-3, 1e-4}, a->verbose || g.verbose));
    };
    for (const auto& m : a->meshes) run(m, {{"mesh", {{"file", m}}}, {"class", "planar"}});
    if (a->large > 0) {
      const int n = static_cast<int>(std::lround(std::sqrt(static_cast<double>(a->large)))) + 1;
      const double spacing = 1.0 / (n - 1);
      nlohmann::json r = {{"mesh", {{"generate", "saddle"}, {"n", n}, {"size", 1.0}, {"a", 0.5}, {"quad", true},
                                    {"perturb", 0.2 * spacing}, {"seed", 1}}},
                          {"class", "planar"},
                          {"stop", {{"max_iterations", a->large_iterations}}}};
      run(fmt::format("saddle {}x{} quads, perturbed", n - 1, n - 1), r);
    }
    std::printf("\n");
    print_table(results, metric);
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


void add_bench(CLI::App& app, GlobalOptions& g) {
  auto* bench = app.add_subcommand("bench", "benchmarks: timed runs of a class (see `kappa bench --help`)");
  bench->require_subcommand(1);
  add_bench_minimal(*bench, g);
  add_bench_planar(*bench, g);
}

}  // namespace kappa::cli
