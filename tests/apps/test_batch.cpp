// kappa batch: outputs per job, the summary, failures recorded, resumption (also after
// SIGKILL), signals, timeouts, shares and their collection (docs/batch.md).
#include <doctest/doctest.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "cli.h"

#include <chrono>
#include <csignal>
#include <map>
#include <set>
#include <thread>

#include <sys/wait.h>
#include <unistd.h>

using namespace kappa;
using nlohmann::json;
using test::TempDir;
namespace fs = std::filesystem;

namespace {

// Small cylinders (a few tenths of a second each) into DIR/c<k>.obj.
void make_meshes(const TempDir& d, const std::string& dir, int n, int first_seed = 1) {
  fs::create_directories(d.path / dir);
  for (int k = 0; k < n; ++k) {
    const auto r = test::kappa(fmt::format("gen cylinder --radius 1 --height 1 --segments 16 --rings 9 --perturb 0.02 "
                                           "--seed {} -o {}/c{}.obj",
                                           first_seed + k, dir, k),
                               d);
    REQUIRE(r.status == 0);
  }
}

json read_json(const fs::path& p) { return json::parse(test::read_text(p)); }

std::map<std::string, json> rows_by_name(const fs::path& batch_json) {
  std::map<std::string, json> m;
  const json doc = read_json(batch_json);
  for (const auto& r : doc["jobs"]) m[r["name"].get<std::string>()] = r;
  return m;
}

// Starts `kappa ARGS...` in DIR without waiting; stdout and stderr to DIR/.bg.
pid_t start_kappa(const TempDir& d, const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    if (chdir(d.path.c_str()) != 0) _exit(127);
    const std::string log = (d.path / ".bg").string();
    if (!freopen(log.c_str(), "w", stdout) || !freopen(log.c_str(), "a", stderr)) _exit(127);
    std::vector<char*> argv;
    std::string exe = KAPPA_EXECUTABLE;
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

int count_done(const fs::path& out) {
  int n = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(out, ec))
    if (fs::exists(e.path() / "done.json")) ++n;
  return n;
}

// Every job folder is complete: a record, and for a finished job all of its outputs.
void check_no_partial_output(const fs::path& out) {
  for (const auto& e : fs::directory_iterator(out)) {
    if (!e.is_directory() || e.path().filename().string()[0] == '.') continue;
    INFO(e.path().string());
    REQUIRE(fs::exists(e.path() / "done.json"));
    const auto rec = read_json(e.path() / "done.json");
    CHECK(rec["status"] == "converged");
    for (const char* f : {"result.obj", "fields.ply", "history.json", "thumbnail.png", "recipe.json", "log.txt"})
      CHECK(fs::exists(e.path() / f));
    CHECK(read_json(e.path() / "history.json").contains("iterations"));
  }
}

}  // namespace

TEST_CASE("batch short form: a folder of meshes, outputs and summary, a bad mesh recorded, reruns") {
  TempDir d;
  make_meshes(d, "meshes", 3);
  {
    std::ofstream bad(d / "meshes/broken.obj");
    bad << "v 0 0 0\nf 1 2 3\n";
  }
  auto r = test::kappa("batch --class minimal -o out meshes --jobs 2", d);
  INFO(r.out, r.err);
  CHECK(r.status == 1);  // one job failed, the others finished
  for (const char* n : {"c0", "c1", "c2"}) {
    const fs::path job = d.path / "out" / n;
    for (const char* f : {"result.obj", "fields.ply", "history.json", "done.json", "thumbnail.png"})
      CHECK(fs::exists(job / f));
    const auto rec = read_json(job / "done.json");
    CHECK(rec["status"] == "converged");
    CHECK(rec["iterations"].get<int>() >= 1);
    CHECK(rec["metrics_after"].is_object());
  }
  const auto bad = read_json(d.path / "out/broken/failed.json");
  CHECK(bad["status"] == "failed");
  CHECK(bad["exit_status"] == 2);
  CHECK(!bad["reason"].get<std::string>().empty());
  CHECK(!fs::exists(d.path / "out/broken/done.json"));

  auto rows = rows_by_name(d.path / "out/batch.json");
  REQUIRE(rows.size() == 4);
  for (const char* k : {"status", "reason", "iterations", "time", "peak_memory", "metrics_before", "metrics_after", "outputs"})
    CHECK(rows["c1"].contains(k));
  CHECK(rows["c1"]["outputs"]["result"] == "c1/result.obj");
  CHECK(rows["c1"]["peak_memory"].get<double>() > 0);
  const std::string csv = test::read_text(d / "out/batch.csv");
  CHECK(csv.rfind("name,status,reason,exit_status,iterations,time,peak_memory,", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 5);
  const std::string html = test::read_text(d / "out/index.html");
  CHECK(html.find("<img src=\"c0/thumbnail.png\"") != std::string::npos);
  CHECK(html.find("broken") != std::string::npos);

  // Rerun: the finished jobs are skipped (their records untouched), the failed one is retried.
  const std::string c0_record = test::read_text(d / "out/c0/done.json");
  r = test::kappa("batch --class minimal -o out meshes --jobs 2", d);
  CHECK(r.status == 1);
  CHECK(r.out.find("3 finished before, 1 to run") != std::string::npos);
  CHECK(test::read_text(d / "out/c0/done.json") == c0_record);
  rows = rows_by_name(d.path / "out/batch.json");
  CHECK(rows["c0"]["run"] == "skipped");
  CHECK(rows["broken"]["run"] == "ran");

  // A changed mesh is redone, alone; --force redoes everything.
  fs::remove(d.path / "meshes/broken.obj");
  REQUIRE(test::kappa("gen cylinder --radius 1 --height 1 --segments 16 --rings 9 --perturb 0.03 --seed 9 -o meshes/c2.obj", d).status == 0);
  r = test::kappa("batch --class minimal -o out meshes", d);
  CHECK(r.status == 0);
  rows = rows_by_name(d.path / "out/batch.json");
  CHECK(rows.size() == 3);
  CHECK(rows["c0"]["run"] == "skipped");
  CHECK(rows["c1"]["run"] == "skipped");
  CHECK(rows["c2"]["run"] == "ran");
  r = test::kappa("batch --class minimal -o out meshes --force", d);
  CHECK(r.status == 0);
  rows = rows_by_name(d.path / "out/batch.json");
  for (const auto& [n, row] : rows) CHECK(row["run"] == "ran");
  CHECK(test::read_text(d / "out/c0/done.json") != c0_record);
  // A different recipe (here: a parameter) is a different job.
  r = test::kappa("batch --class minimal --iterations 3 -o out meshes", d);
  CHECK(r.out.find("0 finished before") != std::string::npos);
}

TEST_CASE("batch manifest: classes, params, recipes, names, a report, a bad class recorded") {
  TempDir d;
  make_meshes(d, "m", 2);
  {
    std::ofstream recipe(d / "m/recipe.json");
    recipe << R"({"class": "minimal", "mesh": "c1.obj", "stop": {"max_iterations": 4}})";
    std::ofstream man(d / "m/jobs.jsonl");
    man << R"({"mesh": "c0.obj", "class": "minimal", "name": "first"})" "\n"
        << "\n"
        << R"({"recipe": "recipe.json", "name": "from-recipe"})" "\n"
        << R"({"mesh": "c0.obj", "class": "cmc", "params": {"H": 0.1}, "name": "cmc"})" "\n"
        << R"({"mesh": "c1.obj", "class": "no-such-class"})" "\n";
  }
  auto r = test::kappa("batch m/jobs.jsonl -o out --report --jobs 2", d);
  INFO(r.out, r.err);
  CHECK(r.status == 1);
  auto rows = rows_by_name(d.path / "out/batch.json");
  REQUIRE(rows.size() == 4);
  CHECK(rows["first"]["status"] == "converged");
  CHECK(fs::exists(d.path / "out/first/report/index.html"));
  CHECK(rows["first"]["outputs"]["report"] == "first/report");
  CHECK(rows["from-recipe"]["iterations"].get<int>() <= 4);
  CHECK(rows["from-recipe"]["class"] == "minimal");
  CHECK(read_json(d.path / "out/cmc/recipe.json")["params"]["H"] == 0.1);
  CHECK(rows["cmc"]["status"] != "failed");
  CHECK(rows["c1"]["status"] == "failed");
  CHECK(rows["c1"]["reason"].get<std::string>().find("no-such-class") != std::string::npos);

  // Manifest errors stop the batch before it starts: one line, status 2.
  {
    std::ofstream man(d / "bad.jsonl");
    man << R"({"mesh": "m/c0.obj", "class": "minimal", "colour": "red"})" "\n";
  }
  r = test::kappa("batch bad.jsonl -o out2", d);
  CHECK(r.status == 2);
  CHECK(r.err.find("unknown key 'colour'") != std::string::npos);
}

TEST_CASE("batch after SIGKILL: finished jobs are kept and not redone, nothing partial") {
  TempDir d;
  make_meshes(d, "meshes", 8);
  const pid_t pid = start_kappa(d, {"batch", "--class", "minimal", "-o", "out", "meshes", "--jobs", "1"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (count_done(d.path / "out") < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  int st = 0;
  waitpid(pid, &st, 0);
  CHECK(WIFSIGNALED(st));
  const int finished = count_done(d.path / "out");
  INFO(test::read_text(d.path / ".bg"));
  CHECK(finished >= 2);
  CHECK(finished < 8);  // killed mid-run
  // The running job died with the batch (it was killed with it): wait until its process is gone.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  check_no_partial_output(d.path / "out");
  std::map<std::string, std::string> records;
  for (const auto& e : fs::directory_iterator(d.path / "out"))
    if (fs::exists(e.path() / "done.json")) records[e.path().filename().string()] = test::read_text(e.path() / "done.json");

  const auto r = test::kappa("batch --class minimal -o out meshes --jobs 1", d);
  INFO(r.out, r.err);
  CHECK(r.status == 0);
  CHECK(r.out.find(fmt::format("{} finished before, {} to run", finished, 8 - finished)) != std::string::npos);
  CHECK(count_done(d.path / "out") == 8);
  check_no_partial_output(d.path / "out");
  for (const auto& [name, text] : records) CHECK(test::read_text(d.path / "out" / name / "done.json") == text);
  const auto rows = rows_by_name(d.path / "out/batch.json");
  CHECK(rows.size() == 8);
  for (const auto& [name, row] : rows) CHECK(row["run"] == (records.count(name) ? "skipped" : "ran"));
  CHECK(fs::is_empty(d.path / "out/.staging"));
}

TEST_CASE("batch: SIGTERM stops the batch with a non-zero status; --timeout stops a job") {
  TempDir d;
  make_meshes(d, "meshes", 4);
  const pid_t pid = start_kappa(d, {"batch", "--class", "minimal", "-o", "out", "meshes", "--jobs", "1"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (count_done(d.path / "out") < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGTERM);
  int st = 0;
  waitpid(pid, &st, 0);
  INFO(test::read_text(d.path / ".bg"));
  REQUIRE(WIFEXITED(st));
  CHECK(WEXITSTATUS(st) == 130);
  CHECK(count_done(d.path / "out") < 4);
  const auto rows = rows_by_name(d.path / "out/batch.json");
  CHECK(rows.size() == 4);
  int stopped = 0;
  for (const auto& [n, row] : rows) stopped += row["status"] == "interrupted";
  CHECK(stopped >= 1);
  CHECK(test::kappa("batch --class minimal -o out meshes", d).status == 0);  // the rest, afterwards

  const auto r = test::kappa("batch --class minimal -o out2 meshes --timeout 0.001 --jobs 2", d);
  CHECK(r.status == 1);
  for (const auto& [n, row] : rows_by_name(d.path / "out2/batch.json")) {
    CHECK(row["status"] == "timeout");
    CHECK(!fs::exists(d.path / "out2" / n / "done.json"));
  }
}

TEST_CASE("batch shares: --shard I/N and a Slurm array's variables, --collect, --slurm script") {
  TempDir d;
  make_meshes(d, "meshes", 5);
  auto r = test::kappa("batch --class minimal -o out meshes --shard 0/2", d);
  INFO(r.out, r.err);
  CHECK(r.status == 0);
  CHECK(fs::exists(d.path / "out/batch.shard-0-of-2.json"));
  CHECK(!fs::exists(d.path / "out/batch.csv"));  // shares never write the same file
  CHECK(read_json(d.path / "out/batch.shard-0-of-2.json")["jobs"].size() == 3);
  setenv("SLURM_ARRAY_TASK_ID", "1", 1);
  setenv("SLURM_ARRAY_TASK_COUNT", "2", 1);
  r = test::kappa("batch --class minimal -o out meshes", d);
  unsetenv("SLURM_ARRAY_TASK_ID");
  unsetenv("SLURM_ARRAY_TASK_COUNT");
  CHECK(r.status == 0);
  CHECK(r.out.find("share 1/2") != std::string::npos);
  CHECK(read_json(d.path / "out/batch.shard-1-of-2.json")["jobs"].size() == 2);
  r = test::kappa("batch --collect out", d);
  CHECK(r.status == 0);
  const auto rows = rows_by_name(d.path / "out/batch.json");
  CHECK(rows.size() == 5);
  for (const auto& [n, row] : rows) CHECK(row["status"] == "converged");
  const std::string csv = test::read_text(d / "out/batch.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 6);

  r = test::kappa("batch --class minimal -o sl meshes --slurm --array-size 3 --partition debug --time 0:10:00 --mem 1G", d);
  CHECK(r.status == 0);
  const std::string script = test::read_text(d / "sl/batch.sbatch");
  CHECK(script.find("#SBATCH --array=0-2") != std::string::npos);
  CHECK(script.find("#SBATCH --partition=debug") != std::string::npos);
  CHECK(script.find("#SBATCH --mem=1G") != std::string::npos);
  CHECK(script.find("batch-manifest.jsonl") != std::string::npos);
  CHECK(fs::exists(d.path / "sl/batch-manifest.jsonl"));
  // --collect before any task ran: every job missing.
  r = test::kappa("batch --collect sl", d);
  CHECK(r.status == 1);
  CHECK(read_json(d.path / "sl/batch.json")["counts"]["missing"] == 5);
}

TEST_CASE("batch memory gate: jobs start only while their estimated peaks fit the budget; a job over it fails") {
  TempDir d;
  make_meshes(d, "meshes", 3);
  // Unbounded: every job gets an estimate and the start and end of its run.
  auto r = test::kappa("batch --class minimal -o out meshes --jobs 3 --memory-budget 100G", d);
  INFO(r.out, r.err);
  REQUIRE(r.status == 0);
  double largest = 0;
  for (const auto& [n, row] : rows_by_name(d.path / "out/batch.json")) {
    CHECK(row["memory_estimate"].get<double>() > 1e6);
    CHECK(row["end_time"].get<double>() > row["start_time"].get<double>());
    largest = std::max(largest, row["memory_estimate"].get<double>());
  }
  CHECK(test::read_text(d / "out/batch.csv").find(",memory_estimate,") != std::string::npos);

  // A budget that holds one job but not two: three slots, yet one job at a time.
  r = test::kappa(fmt::format("batch --class minimal -o out meshes --jobs 3 --force --memory-budget {:.0f}", 1.5 * largest), d);
  REQUIRE(r.status == 0);
  std::vector<std::pair<double, double>> spans;
  for (const auto& [n, row] : rows_by_name(d.path / "out/batch.json")) {
    CHECK(row["status"] == "converged");
    spans.emplace_back(row["start_time"].get<double>(), row["end_time"].get<double>());
  }
  std::sort(spans.begin(), spans.end());
  REQUIRE(spans.size() == 3);
  for (size_t k = 1; k < spans.size(); ++k) CHECK(spans[k].first >= spans[k - 1].second);

  // A budget below every job's estimate: each is recorded as failed, with the reason, unstarted.
  r = test::kappa("batch --class minimal -o small meshes --jobs 3 --memory-budget 1M", d);
  CHECK(r.status == 1);
  for (const auto& [n, row] : rows_by_name(d.path / "small/batch.json")) {
    CHECK(row["status"] == "failed");
    CHECK(row["reason"].get<std::string>().find("over the batch's memory budget of 1 MiB") != std::string::npos);
    CHECK(row["exit_status"].is_null());
    CHECK(!fs::exists(d.path / "small" / n / "result.obj"));
    CHECK(fs::exists(d.path / "small" / n / "failed.json"));
  }
  // Bad budgets are one line and exit 2; --max-memory is the default budget.
  r = test::kappa("batch --class minimal -o bad meshes --memory-budget lots", d);
  CHECK(r.status == 2);
  CHECK(r.err.find("--memory-budget 'lots'") != std::string::npos);
  CHECK(!fs::exists(d.path / "bad"));
  r = test::kappa("batch --class minimal -o off meshes --memory-budget off --jobs 3", d);
  CHECK(r.status == 0);
  for (const auto& [n, row] : rows_by_name(d.path / "off/batch.json")) CHECK(row["memory_estimate"].is_null());
}

TEST_CASE("batch memory pre-pass: a child process, so a job whose set-up crashes is recorded and the batch goes on") {
  TempDir d;
  make_meshes(d, "meshes", 2);
  {
    std::ofstream crash(d / "meshes/crash.json");
    crash << R"({"mesh": "c0.obj", "terms": [{"term": "fixture_crash_setup"}]})";
    std::ofstream man(d / "meshes/jobs.jsonl");
    man << R"({"mesh": "c0.obj", "class": "minimal", "name": "before"})" "\n"
        << R"({"recipe": "crash.json", "name": "crash"})" "\n"
        << R"({"mesh": "c1.obj", "class": "minimal", "name": "after"})" "\n";
  }
  const std::string plugins = "--plugin-dir '" + std::string(KAPPA_FIXTURE_PLUGIN_DIR) + "/crash_setup' ";
  auto r = test::kappa(plugins + "batch meshes/jobs.jsonl -o out --jobs 1 --memory-budget 100G", d);
  INFO(r.out, r.err);
  CHECK(r.status == 1);  // one job failed; the batch itself ran to its end
  auto rows = rows_by_name(d.path / "out/batch.json");
  REQUIRE(rows.size() == 3);
  for (const char* ok : {"before", "after"}) {
    CAPTURE(ok);
    CHECK(rows[ok]["status"] == "converged");
    CHECK(rows[ok]["memory_estimate"].get<double>() > 1e6);
  }
  CHECK(rows["crash"]["status"] == "failed");
  CHECK(rows["crash"]["memory_estimate"].is_null());  // its pre-pass crashed too: no estimate
  CHECK(rows["crash"]["reason"].get<std::string>().find("signal 6") != std::string::npos);
  // The pre-passes leave nothing behind.
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(d.path / "out/.staging", ec))
    CHECK(e.path().filename().string().find(".estimate") == std::string::npos);

  // What the batch's children run: kappa run RECIPE --estimate-memory E.json.
  {
    std::ofstream recipe(d / "meshes/r.json");
    recipe << R"({"class": "minimal", "mesh": "c0.obj", "output": {"mesh": "never.obj"}})";
  }
  r = test::kappa("run meshes/r.json --estimate-memory e.json --quiet", d);
  CHECK(r.status == 0);
  const json e = read_json(d.path / "e.json");
  CHECK(e["memory_estimate"].get<double>() > 1e6);
  CHECK(e["memory_estimate"].get<double>() >= e["process_bytes"].get<double>() + e["factor_bytes"].get<double>());
  CHECK(e["solver"] == "cholmod");
  CHECK(!fs::exists(d.path / "never.obj"));  // set up only: the recipe's outputs are not written
  r = test::kappa("run meshes/r.json --estimate-memory meshes --quiet", d);  // a folder
  CHECK(r.status == 2);
  CHECK(test::count_lines(r.err) == 1);
}

TEST_CASE("batch file parameters: from the recipe's folder, the manifest's or the working folder; their bytes in the key") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 10 --rings 5 --quad --perturb 0.05 -o q.obj", d).status == 0);
  REQUIRE(test::kappa("gen cylinder --segments 10 --rings 5 --quad --radius 1.2 -o ref.obj", d).status == 0);
  fs::create_directories(d.path / "sub");
  {
    std::ofstream recipe(d / "sub/r.json");
    recipe << R"({"class": "planar", "mesh": "../q.obj", "params": {"reference": "../ref.obj"},
                  "stop": {"max_iterations": 3}, "output": {"mesh": "run.obj"}})";
    std::ofstream man(d / "sub/jobs.jsonl");
    man << R"({"recipe": "r.json", "name": "from-recipe"})" "\n"
        << R"({"mesh": "../q.obj", "class": "planar", "params": {"reference": "../ref.obj"}, "name": "from-line"})" "\n";
  }
  auto r = test::kappa("batch sub/jobs.jsonl -o out --iterations 3", d);
  INFO(r.out, r.err);
  REQUIRE(r.status == 0);
  const std::string ref = fs::absolute(d.path / "ref.obj").lexically_normal().string();
  for (const char* job : {"from-recipe", "from-line"}) {
    CAPTURE(job);
    const json recipe = read_json(d.path / "out" / job / "recipe.json");
    CHECK(recipe["params"]["reference"] == ref);
  }
  // The batch job reads what kappa run reads: the same result.
  REQUIRE(test::kappa("run sub/r.json --quiet", d).status == 0);
  CHECK(test::read_text(d / "out/from-recipe/result.obj") == test::read_text(d / "run.obj"));
  // --param's paths are relative to the working folder.
  r = test::kappa("batch --class planar --param reference=ref.obj -o out2 q.obj --iterations 3", d);
  CHECK(r.status == 0);
  // A changed reference surface changes the jobs' key: both are redone.
  std::ofstream(d / "ref.obj", std::ios::app) << "# changed\n";
  r = test::kappa("batch sub/jobs.jsonl -o out --iterations 3", d);
  CHECK(r.status == 0);
  CHECK(r.out.find("0 finished before, 2 to run") != std::string::npos);
}

TEST_CASE("batch resume key: a changed plugin library redoes the jobs that use it, and only those") {
  TempDir d;
  make_meshes(d, "meshes", 2);
  const fs::path plugins = fs::path(KAPPA_EXECUTABLE).parent_path().parent_path() / "lib/kappa/plugins";
  REQUIRE(fs::is_directory(plugins));
  fs::copy(plugins, d.path / "plugins");
  const std::string cmd = "--plugin-dir plugins batch --class minimal -o out meshes";
  auto r = test::kappa(cmd, d);
  INFO(r.out, r.err);
  REQUIRE(r.status == 0);
  const auto rec = read_json(d.path / "out/c0/done.json");
  std::set<std::string> used;
  for (const auto& p : rec["plugins"]) {
    used.insert(p["name"].get<std::string>());
    CHECK(p["hash"].get<std::string>().size() == 16);
    CHECK(!p["version"].get<std::string>().empty());
  }
  CHECK(used.count("minimal") == 1);
  CHECK(used.count("planar") == 0);
  auto append_byte = [&](const char* file) {
    std::ofstream f(d.path / "plugins" / file, std::ios::binary | std::ios::app);
    f << '\0';
  };
  append_byte("libkappa_planar.so");  // a plugin these jobs do not use
  r = test::kappa(cmd, d);
  CHECK(r.status == 0);
  CHECK(r.out.find("2 finished before, 0 to run") != std::string::npos);
  append_byte("libkappa_minimal.so");  // rebuilt: another library file
  r = test::kappa(cmd, d);
  CHECK(r.status == 0);
  CHECK(r.out.find("0 finished before, 2 to run") != std::string::npos);
  CHECK(read_json(d.path / "out/c0/done.json")["key"] != rec["key"]);
}

TEST_CASE("batch memory budget: --max-memory, else a Slurm job's allocation; --slurm passes --memory-budget on") {
  TempDir d;
  make_meshes(d, "meshes", 1);
  auto refused = [&](const std::string& out) {
    const auto rec = read_json(d.path / out / "c0/failed.json");
    return rec["reason"].get<std::string>().find("over the batch's memory budget of 1 MiB") != std::string::npos;
  };
  auto r = test::kappa("batch --class minimal -o max meshes --max-memory 1M", d);
  INFO(r.out, r.err);
  CHECK(r.status == 1);
  CHECK(refused("max"));
  setenv("SLURM_MEM_PER_NODE", "1", 1);
  r = test::kappa("batch --class minimal -o node meshes", d);
  unsetenv("SLURM_MEM_PER_NODE");
  CHECK(r.status == 1);
  CHECK(refused("node"));
  setenv("SLURM_MEM_PER_CPU", "1", 1);
  r = test::kappa("batch --class minimal -o cpu meshes --jobs 1", d);
  unsetenv("SLURM_MEM_PER_CPU");
  CHECK(r.status == 1);
  CHECK(read_json(d.path / "cpu/c0/failed.json")["reason"].get<std::string>().find("over the batch's memory budget") !=
        std::string::npos);
  r = test::kappa("batch --class minimal -o sl meshes --slurm --memory-budget 3G", d);
  CHECK(r.status == 0);
  CHECK(test::read_text(d / "sl/batch.sbatch").find("--memory-budget '3G'") != std::string::npos);
}

TEST_CASE("kappa bench batch: jobs per hour per --jobs over quad/, open/, features/; the overhead; bad input") {
  TempDir d;
  const std::string small = "gen cylinder --radius 1 --height 1 --segments 8 --rings 5 --perturb 0.02";
  for (const auto& [dir, extra] : {std::pair{"quad", " --quad"}, std::pair{"open", ""}, std::pair{"features", ""}}) {
    fs::create_directories(d.path / "data" / dir);
    REQUIRE(test::kappa(fmt::format("{}{} -o data/{}/m.obj", small, extra, dir), d).status == 0);
  }
  REQUIRE(test::kappa("gen cylinder --radius 1 --height 1 --segments 30 --rings 10 -o data/open/big.obj", d).status == 0);
  auto r = test::kappa("bench batch --data data --out b --iterations 1 --jobs 1,2 --max-vertices 200 --overhead-jobs 2 "
                       "--json r.json", d);
  INFO(r.out, r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("3 jobs (quad/: planar, open/: minimal, features/: denoise)") != std::string::npos);
  CHECK(r.out.find("skipped (over 200 vertices): open/big.obj (300 vertices)") != std::string::npos);
  CHECK(r.out.find("--jobs 1: 3 jobs in ") != std::string::npos);
  CHECK(r.out.find("--jobs 2: 3 jobs in ") != std::string::npos);
  CHECK(r.out.find("overhead (memory gate off): 2 one-iteration jobs") != std::string::npos);
  const json res = read_json(d.path / "r.json");
  REQUIRE(res["runs"].size() == 2);
  for (const auto& run : res["runs"]) CHECK(run["jobs_per_hour"].get<double>() > 0);
  CHECK(res["overhead_gate_on"]["per_job"].get<double>() > res["overhead_gate_on"]["optimisation"].get<double>());
  const auto rows = rows_by_name(d.path / "b/jobs2/batch.json");
  CHECK(rows.at("quad-m")["class"] == "planar");
  CHECK(rows.at("features-m")["class"] == "denoise");

  r = test::kappa("bench batch --data nothere", d);
  CHECK(r.status == 2);
  CHECK(r.err.find("--data 'nothere': not a folder") != std::string::npos);
  fs::create_directories(d.path / "empty");
  r = test::kappa("bench batch --data empty --out e", d);
  CHECK(r.status == 2);
  CHECK(!fs::exists(d.path / "e"));
}
