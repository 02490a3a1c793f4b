// kappa bench minimal: the minimal class on cylinders of increasing size with each
// linear solver; per-phase time per iteration, nnz(L), and cholmod's speed-up over cg
// to the same final energy, measured in one run.
#include "commands.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace kappa::cli {

namespace {

long peak_rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

struct BenchRow {
  std::string size, solver;
  int vertices = 0, iterations = 0;
  std::int64_t unknowns = 0, hessian_nnz = 0, factor_nnz = 0;
  double energy = 0, seconds = 0;
  PhaseTimes per_iteration;
  bool converged = false;
};

BenchRow bench_one(Registry& reg, int segments, int rings, const std::string& solver, int max_iterations) {
  nlohmann::json r = {{"mesh", {{"generate", "cylinder"}, {"radius", 1.0}, {"height", 1.0},
                                {"segments", segments}, {"rings", rings}}},
                      {"class", "minimal"},
                      {"solver", {{"name", solver}}},
                      {"stop", {{"max_iterations", max_iterations}}}};
  Job job = make_job(r, reg, ".");
  const auto t0 = std::chrono::steady_clock::now();
  RunReport rep = optimize(*job.problem, job.options);
  BenchRow b;
  b.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  b.size = fmt::format("{}x{}", segments, rings);
  b.solver = solver;
  b.vertices = job.problem->mesh().num_vertices();
  b.iterations = static_cast<int>(rep.iterations.size());
  b.unknowns = rep.free_unknowns;
  b.hessian_nnz = rep.hessian_nnz;
  b.factor_nnz = rep.solver.factor_nnz;
  b.energy = rep.best.total;
  b.converged = rep.converged;
  for (const auto& it : rep.iterations) {
    b.per_iteration.evaluate += it.time.evaluate;
    b.per_iteration.assemble += it.time.assemble;
    b.per_iteration.factorize += it.time.factorize;
    b.per_iteration.solve += it.time.solve;
    b.per_iteration.total += it.time.total;
  }
  if (b.iterations > 0) {
    for (double* p : {&b.per_iteration.evaluate, &b.per_iteration.assemble, &b.per_iteration.factorize,
                      &b.per_iteration.solve, &b.per_iteration.total})
      *p /= b.iterations;
  }
  return b;
}

}  // namespace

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
      std::map<std::string, BenchRow> by_solver;
      for (const auto& solver : a->solvers) {
        const int v = seg * rings;
        if ((solver == "cg" && v > a->cg_max_vertices) || (solver == "ldlt" && v > a->ldlt_max_vertices)) continue;
        const BenchRow b = bench_one(s.registry, seg, rings, solver, a->iterations);
        by_solver[solver] = b;
        const auto& t = b.per_iteration;
        std::printf("%-9s %7d %9lld %10lld %11lld %-8s %4d %10.3e %8.4fs %8.4fs %8.4fs %8.4fs %8.4fs %7.2fs\n",
                    b.size.c_str(), b.vertices, (long long)b.unknowns, (long long)b.hessian_nnz,
                    (long long)b.factor_nnz, b.solver.c_str(), b.iterations, b.energy, t.evaluate, t.assemble,
                    t.factorize, t.solve, t.total, b.seconds);
        std::fflush(stdout);
        rows.push_back({{"size", b.size}, {"vertices", b.vertices}, {"unknowns", b.unknowns},
                        {"hessian_nnz", b.hessian_nnz}, {"factor_nnz", b.factor_nnz}, {"solver", b.solver},
                        {"iterations", b.iterations}, {"converged", b.converged}, {"energy", b.energy},
                        {"seconds", b.seconds},
                        {"per_iteration", {{"evaluate", t.evaluate}, {"assemble", t.assemble},
                                           {"factorize", t.factorize}, {"solve", t.solve}, {"total", t.total}}}});
      }
      if (by_solver.count("cholmod") && by_solver.count("cg")) {
        const auto& ch = by_solver["cholmod"];
        const auto& cg = by_solver["cg"];
        std::printf("          cholmod vs cg on %s: %.1fx faster in total, final energies %.3e vs %.3e\n",
                    size.c_str(), cg.seconds / ch.seconds, ch.energy, cg.energy);
      }
      if (by_solver.count("cholmod")) {
        const auto& t = by_solver["cholmod"].per_iteration;
        std::printf("          cholmod %s: evaluation + assembly %.1f%% of an iteration\n", size.c_str(),
                    100.0 * (t.evaluate + t.assemble) / t.total);
      }
    }
    std::printf("peak memory %.1f MiB\n", peak_rss_kib() / 1024.0);
    if (!a->json_out.empty()) write_file_atomically(a->json_out, rows.dump(1) + "\n");
  });
}

}  // namespace kappa::cli
