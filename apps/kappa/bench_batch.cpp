// kappa bench batch: the throughput of `kappa batch` over folders of test meshes (jobs
// per hour at each --jobs) and its overhead per job; docs/batch.md, "Measured".
//
//   kappa bench batch --data DIR [--out DIR] [--iterations N] [--jobs 1,2] [--max-vertices V]
//
// DIR/quad/* run class planar, DIR/open/* minimal, DIR/features/* denoise; each batch is a
// child `kappa batch` of this executable, timed from start to end.
#include "batch.h"
#include "commands.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace kappa::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct TimedBatch {
  int jobs = 0;
  double wall = 0;          // s, the batch process from start to end
  double job_seconds = 0;   // sum of the jobs' `time` (their processes)
  double optimisation = 0;  // sum of their histories' `seconds`
  json counts;
};

json read_json(const fs::path& p) {
  std::ifstream in(p);
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) throw InputError("'" + p.string() + "' is not valid JSON");
  return j;
}

// Runs `kappa [--plugin-dir ...] ARGS` with its output to LOG, timed; reads OUT/batch.json.
TimedBatch run_timed(const GlobalOptions& g, const std::string& args, const fs::path& out, const fs::path& log) {
  std::string cmd = batch::shell_quote(batch::self_executable());
  for (const auto& d : g.plugin_dirs) cmd += " --plugin-dir " + batch::shell_quote(fs::absolute(d).string());
  cmd += " " + args + " >" + batch::shell_quote(log.string()) + " 2>&1";
  std::error_code ec;
  fs::remove_all(out, ec);
  const auto start = std::chrono::steady_clock::now();
  const int status = std::system(cmd.c_str());
  TimedBatch t;
  t.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (!fs::exists(out / "batch.json"))
    throw InputError(fmt::format("kappa batch wrote no summary (status {}); its output is in {}", status, log.string()));
  const json doc = read_json(out / "batch.json");
  for (const auto& j : doc["jobs"]) {
    ++t.jobs;
    t.job_seconds += j.value("time", 0.0);
    const json outs = j.value("outputs", json::object());
    if (outs.contains("history")) t.optimisation += read_json(out / outs["history"].get<std::string>()).value("seconds", 0.0);
  }
  t.counts = doc.value("counts", json::object());
  return t;
}

std::string counts_text(const json& counts) {
  std::string s;
  for (const auto& [k, v] : counts.items()) s += (s.empty() ? "" : ", ") + fmt::format("{} {}", v.get<int>(), k);
  return s;
}

}  // namespace

void add_bench_batch(CLI::App& bench, GlobalOptions& g) {
  struct Args {
    std::string data, out = "bench-batch", json_out;
    std::vector<int> jobs{1, 2};
    int iterations = 5, max_vertices = 30000, overhead_jobs = 10;
  };
  auto a = std::make_shared<Args>();
  auto* c = bench.add_subcommand(
      "batch", "kappa batch over folders of test meshes: jobs per hour at each --jobs, and the overhead per job");
  c->add_option("--data", a->data, "folder with quad/ (class planar), open/ (minimal), features/ (denoise)")
      ->required()
      ->type_name("DIR");
  c->add_option("--out", a->out, "scratch folder for the batches (default bench-batch)")->type_name("DIR");
  c->add_option("--iterations", a->iterations, "iteration cap per job (default 5)");
  c->add_option("--jobs", a->jobs, "the --jobs values to time (default 1,2)")->delimiter(',');
  c->add_option("--max-vertices", a->max_vertices, "skip meshes with more vertices (default 30000)");
  c->add_option("--overhead-jobs", a->overhead_jobs, "trivial jobs timed for the overhead per job (default 10)");
  c->add_option("--json", a->json_out, "also write the results as JSON");
  c->final_callback([a, &g] {
    std::error_code ec;
    if (!fs::is_directory(a->data, ec)) throw InputError("--data '" + a->data + "': not a folder");
    if (a->iterations < 0) throw InputError("--iterations must be >= 0");
    if (a->overhead_jobs < 1) throw InputError("--overhead-jobs must be >= 1");
    for (int j : a->jobs)
      if (j < 1) throw InputError(fmt::format("--jobs {}: must be >= 1", j));
    // The manifest: every mesh of the three folders up to --max-vertices.
    std::string manifest, skipped;
    int count = 0;
    for (const auto& [folder, cls] : {std::pair{"quad", "planar"}, std::pair{"open", "minimal"},
                                      std::pair{"features", "denoise"}}) {
      const fs::path dir = fs::path(a->data) / folder;
      if (!fs::is_directory(dir, ec)) continue;
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file() && batch::is_mesh_file(e.path())) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      for (const auto& f : files) {
        long vertices = -1;  // unreadable: still a job (it fails at set-up, as in any batch)
        try {
          vertices = static_cast<long>(read_polygon_soup(f.string()).points.size());
        } catch (const std::exception&) {
        }
        if (vertices > a->max_vertices) {
          skipped += fmt::format("{}{}/{} ({} vertices)", skipped.empty() ? "" : ", ", folder, f.filename().string(),
                                 vertices);
          continue;
        }
        manifest += json{{"mesh", fs::absolute(f).string()}, {"class", cls},
                         {"name", std::string(folder) + "-" + f.stem().string()}}.dump() + "\n";
        ++count;
      }
    }
    if (count == 0)
      throw InputError("--data '" + a->data + "': no .obj, .off or .ply meshes in quad/, open/ or features/");
    const fs::path out = fs::absolute(a->out);
    fs::create_directories(out, ec);
    if (ec) throw InputError("cannot create folder '" + out.string() + "': " + ec.message());
    write_file_atomically((out / "manifest.jsonl").string(), manifest);
    std::printf("kappa bench batch: %d jobs (quad/: planar, open/: minimal, features/: denoise), at most %d iterations "
                "each; skipped (over %d vertices): %s\n",
                count, a->iterations, a->max_vertices, skipped.empty() ? "none" : skipped.c_str());
    std::fflush(stdout);
    json results = {{"jobs", count}, {"iterations", a->iterations}, {"skipped", skipped}, {"runs", json::array()}};
    for (int j : a->jobs) {
      const fs::path o = out / fmt::format("jobs{}", j);
      const TimedBatch t = run_timed(
          g,
          fmt::format("batch {} -o {} --iterations {} --jobs {}", batch::shell_quote((out / "manifest.jsonl").string()),
                      batch::shell_quote(o.string()), a->iterations, j),
          o, out / fmt::format("jobs{}.log", j));
      std::printf("--jobs %d: %d jobs in %.1f s = %.0f jobs/hour (%s; sum of the jobs' times %.1f s)\n", j, t.jobs,
                  t.wall, 3600.0 * t.jobs / t.wall, counts_text(t.counts).c_str(), t.job_seconds);
      std::fflush(stdout);
      results["runs"].push_back({{"jobs_at_a_time", j}, {"wall", t.wall}, {"jobs_per_hour", 3600.0 * t.jobs / t.wall},
                                 {"job_seconds", t.job_seconds}, {"counts", t.counts}});
    }
    // Overhead: trivial jobs (one iteration on a 72-vertex cylinder), one at a time, with
    // and without the memory pre-pass.
    const fs::path tiny = out / "tiny";
    fs::remove_all(tiny, ec);
    fs::create_directories(tiny / "meshes", ec);
    const std::string gen = batch::shell_quote(batch::self_executable()) +
                            " gen cylinder --radius 1 --height 1 --segments 12 --rings 6 --perturb 0.02 --seed 1 -o " +
                            batch::shell_quote((tiny / "meshes/t0.obj").string()) + " >/dev/null 2>&1";
    if (std::system(gen.c_str()) != 0) throw InputError("kappa gen failed for the overhead's mesh");
    for (int k = 1; k < a->overhead_jobs; ++k)
      fs::copy_file(tiny / "meshes/t0.obj", tiny / fmt::format("meshes/t{}.obj", k), ec);
    for (const bool gate : {true, false}) {
      const fs::path o = tiny / (gate ? "gate-on" : "gate-off");
      const TimedBatch t = run_timed(
          g,
          fmt::format("batch --class minimal --iterations 1 --jobs 1 -o {} {}{}", batch::shell_quote(o.string()),
                      batch::shell_quote((tiny / "meshes").string()), gate ? "" : " --memory-budget off"),
          o, tiny / (gate ? "gate-on.log" : "gate-off.log"));
      const double n = std::max(1, t.jobs);
      std::printf("overhead (memory gate %s): %d one-iteration jobs of 72 vertices in %.2f s: %.3f s per job, of which "
                  "the child process %.3f s and its optimisation %.4f s\n",
                  gate ? "on" : "off", t.jobs, t.wall, t.wall / n, t.job_seconds / n, t.optimisation / n);
      std::fflush(stdout);
      results[gate ? "overhead_gate_on" : "overhead_gate_off"] = {
          {"jobs", t.jobs}, {"per_job", t.wall / n}, {"child", t.job_seconds / n}, {"optimisation", t.optimisation / n}};
    }
    if (!a->json_out.empty()) write_file_atomically(a->json_out, results.dump(1) + "\n");
  });
}

}  // namespace kappa::cli
