// kappa batch: many meshes, one job each, run as child processes of this executable
// (`kappa run` on a recipe written into the job's staging folder, so a job runs exactly
// the code of a single run: run_job.cpp). docs/batch.md has the usage and the format.
//
//   kappa batch MANIFEST.jsonl -o OUTDIR [options]
//   kappa batch --class C [--param K=V ...] -o OUTDIR MESH_OR_DIR... [options]
//   kappa batch --collect OUTDIR
//
// Nothing partial is ever visible under OUTDIR/<name>/: a child writes into
// OUTDIR/.staging/<name>@<host>.<pid>/, and when it has ended the batch writes the record
// (done.json or failed.json) there and renames the folder onto OUTDIR/<name>.
#include "batch.h"
#include "commands.h"
#include "session.h"

#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/optimizer.h>
#include <kappa/recipe.h>
#include <kappa/version.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <malloc.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace fs = std::filesystem;
using nlohmann::json;

namespace kappa::cli {

namespace {
constexpr double kMiB = 1024.0 * 1024.0;
}  // namespace

namespace batch {

bool is_mesh_file(const fs::path& p) {
  std::string e = p.extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e == ".obj" || e == ".off" || e == ".ply";
}

std::string self_executable() {
  std::vector<char> buf(4096);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) throw InputError("cannot find the kappa executable (/proc/self/exe)");
  return std::string(buf.data(), static_cast<size_t>(n));
}

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

// Resident set of a process, bytes (0 when unknown): the second field of /proc/PID/statm.
double resident_bytes(int pid) {
  std::ifstream in(pid > 0 ? fmt::format("/proc/{}/statm", pid) : std::string("/proc/self/statm"));
  double pages = 0, resident = 0;
  if (!(in >> pages >> resident)) return 0;
  return resident * static_cast<double>(::sysconf(_SC_PAGESIZE));
}

namespace {
// Bytes malloc has handed out and not taken back (its arenas and its mmap'd blocks).
double heap_in_use() {
  const struct mallinfo2 m = ::mallinfo2();
  return static_cast<double>(m.uordblks) + static_cast<double>(m.hblkhd);
}
}  // namespace

json estimate_peak_memory(const json& recipe, const Registry& registry, const std::string& base_dir) {
  const double process_bytes = resident_bytes(0);
  const double heap_before = heap_in_use();
  double problem_bytes = 0, factor_bytes = 0;
  std::string solver;
  {
    Job job = make_job(recipe, registry, base_dir);
    job.options.max_iterations = 0;
    const RunReport report = optimize(*job.problem, job.options);
    problem_bytes = std::max(0.0, heap_in_use() - heap_before);
    solver = report.solver_name;
    if (solver == "cholmod" || solver == "ldlt") factor_bytes = report.factor_estimate_mib * kMiB;
  }
  return {{"memory_estimate", process_bytes + 2.5 * problem_bytes + factor_bytes},
          {"process_bytes", process_bytes},
          {"problem_bytes", problem_bytes},
          {"factor_bytes", factor_bytes},
          {"solver", solver}};
}

}  // namespace batch

namespace {

using batch::is_mesh_file;
using batch::resident_bytes;
using batch::self_executable;

using Clock = std::chrono::steady_clock;

struct BatchArgs {
  std::vector<std::string> inputs, params;
  std::string outdir, class_name, solver, shard, collect, max_memory, memory_budget;
  std::string partition, time_limit, mem, slurm_script;
  int iterations = -1, jobs = 0, array_size = 0;
  double timeout = 0;
  bool report = false, force = false, slurm = false, submit = false;
};

// One job of the batch, as the manifest (or the short form) gives it.
struct BatchJob {
  int index = 0;
  std::string name;
  json line;       // the normalised manifest line (absolute paths)
  json recipe;     // the recipe the child runs (mesh absolute, outputs in its folder)
  std::string cls; // class name, if known
  std::string mesh; // the mesh file (absolute), empty if the recipe generates it
  std::string key;  // hash of the input bytes, the resolved recipe, the plugins and the kappa version
  json plugins;     // the plugins the job uses: [{name, version, hash}] (part of the key)
  std::string error;  // why the job cannot be set up (recorded as failed)
  bool estimated = false;      // the memory pre-pass has run
  double memory_estimate = -1; // estimated peak memory, bytes (< 0: unknown)
  pid_t estimate_pid = -1;     // the pre-pass's child process while it runs
  fs::path estimate_dir;       // its folder (recipe.json, estimate.json, log.txt)
  std::chrono::steady_clock::time_point estimate_start;
};

volatile std::sig_atomic_t g_signals = 0;
volatile std::sig_atomic_t g_last_signal = 0;
extern "C" void on_stop_signal(int sig) {
  g_signals = g_signals + 1;
  g_last_signal = sig;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError("cannot read '" + p.string() + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// FNV-1a, 64 bits: a change detector for resumption, not a cryptographic hash.
struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const std::string& s) {
    for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
    h = (h ^ 0xffu) * 1099511628211ull;  // separator, so ("ab","c") != ("a","bc")
  }
  std::string hex() const { return fmt::format("{:016x}", h); }
};

std::string absolute(const fs::path& p, const fs::path& base) {
  return (p.is_absolute() ? p : fs::absolute(base / p)).lexically_normal().string();
}

// Names of the file parameters (ParamSpec::file) the loaded terms declare: a recipe's
// top-level "params" forward to the terms by name, so these keys hold paths there too.
std::set<std::string> file_param_names(const Registry& registry) {
  std::set<std::string> names;
  for (const auto& [name, info] : registry.terms())
    for (const auto& spec : info.params)
      if (spec.file) names.insert(spec.name);
  return names;
}

// The relative file parameters of a params object made absolute from base: a manifest
// line's from the manifest's folder, --param's from the working folder, a recipe file's
// from the recipe's folder (as `kappa run` reads them).
void absolute_file_params(json& params, const std::set<std::string>& names, const fs::path& base) {
  if (!params.is_object()) return;
  for (auto it = params.begin(); it != params.end(); ++it)
    if (names.count(it.key()) && it->is_string() && !it->get<std::string>().empty())
      *it = absolute(it->get<std::string>(), base);
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void check_name(const std::string& name, const std::string& where) {
  const bool ok = !name.empty() && name[0] != '.' &&
                  std::all_of(name.begin(), name.end(), [](char c) {
                    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '+';
                  });
  if (!ok)
    throw InputError(fmt::format("{}: job name '{}' must be letters, digits, '_', '-', '.', '+' and not start with '.'",
                                 where, name));
}

std::string host_name() {
  char h[256] = {0};
  if (gethostname(h, sizeof h - 1) != 0) return "host";
  return h;
}

// The cores this batch may use: inside a Slurm job its allocation (--cpus-per-task, else the
// CPUs allocated on this node: an array task without --cpus-per-task has one, and a
// cluster with task/none does not narrow the affinity mask to it), else the affinity mask.
int available_cores() {
  int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) cores = std::max(1, CPU_COUNT(&set));
  for (const char* v : {"SLURM_CPUS_PER_TASK", "SLURM_CPUS_ON_NODE"})
    if (const char* c = std::getenv(v); c && std::atoi(c) > 0) return std::min(cores, std::atoi(c));
  return cores;
}

// "512M", "2G", "1.5GiB", "1000000" (bytes) -> bytes.
std::uint64_t parse_memory(const std::string& s, const std::string& option = "--max-memory") {
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  std::string unit = lower(std::string(end));
  if (!unit.empty() && unit.back() == 'b') unit.pop_back();
  if (!unit.empty() && unit.back() == 'i') unit.pop_back();
  double f = 1;
  if (unit == "k") f = 1024.0;
  else if (unit == "m") f = 1048576.0;
  else if (unit == "g") f = 1073741824.0;
  else if (unit == "t") f = 1099511627776.0;
  else if (!unit.empty()) f = -1;
  if (end == s.c_str() || !(v > 0) || f < 0)
    throw InputError(option + " '" + s + "': expected a size such as 512M or 2G");
  return static_cast<std::uint64_t>(v * f);
}

// I/N from --shard, else from a Slurm job array, else 0/1.
std::pair<int, int> shard_of(const std::string& spec) {
  if (!spec.empty()) {
    int i = -1, n = 0;
    char extra = 0;
    if (std::sscanf(spec.c_str(), "%d/%d%c", &i, &n, &extra) != 2 || n < 1 || i < 0 || i >= n)
      throw InputError("--shard '" + spec + "': expected I/N with 0 <= I < N");
    return {i, n};
  }
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (id && count) {
    const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
    const int i = std::atoi(id) - (min ? std::atoi(min) : 0), n = std::atoi(count);
    if (n >= 1 && i >= 0 && i < n) return {i, n};
    throw InputError(fmt::format("SLURM_ARRAY_TASK_ID {} / SLURM_ARRAY_TASK_COUNT {}: not a share I/N", id, count));
  }
  return {0, 1};
}

json parse_json_file(const fs::path& p) { return parse_recipe_text(read_bytes(p.string()), p.string()); }

// ---------------------------------------------------------------------------------
// The job list.

// Manifest lines (or short-form meshes) as normalised lines: mesh/recipe absolute,
// params merged with --param, a unique name.
std::vector<json> job_lines(const BatchArgs& a, const Registry& registry) {
  const std::set<std::string> files = file_param_names(registry);
  json global_params = json::object();
  for (const auto& p : a.params) {
    auto [k, v] = parse_param(p);
    global_params[k] = v;
  }
  absolute_file_params(global_params, files, ".");
  std::vector<json> lines;
  const bool manifest = a.class_name.empty() && a.inputs.size() == 1 && !is_mesh_file(a.inputs[0]) &&
                        !fs::is_directory(a.inputs[0]);
  if (manifest) {
    const fs::path file = a.inputs[0];
    const fs::path base = file.parent_path().empty() ? fs::path(".") : file.parent_path();
    std::istringstream in(read_bytes(file));
    std::string text;
    int no = 0;
    while (std::getline(in, text)) {
      ++no;
      if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
      const std::string where = fmt::format("{} line {}", file.string(), no);
      json l = json::parse(text, nullptr, false);
      if (l.is_discarded() || !l.is_object()) throw InputError(where + ": not a JSON object");
      for (const auto& [k, v] : l.items())
        if (k != "mesh" && k != "class" && k != "recipe" && k != "params" && k != "name")
          throw InputError(fmt::format("{}: unknown key '{}'; valid: mesh, class, recipe, params, name", where, k));
      if (l.contains("class") && l.contains("recipe")) throw InputError(where + ": give 'class' or 'recipe', not both");
      if (!l.contains("mesh") && !l.contains("recipe")) throw InputError(where + ": no 'mesh'");
      if (l.contains("mesh") && !l["mesh"].is_string()) throw InputError(where + ": 'mesh' must be a path");
      if (l.contains("recipe") && !l["recipe"].is_string()) throw InputError(where + ": 'recipe' must be a path");
      if (l.contains("params") && !l["params"].is_object()) throw InputError(where + ": 'params' must be an object");
      if (l.contains("name") && !l["name"].is_string()) throw InputError(where + ": 'name' must be a string");
      json n = json::object();
      if (l.contains("mesh")) n["mesh"] = absolute(l["mesh"].get<std::string>(), base);
      if (l.contains("recipe")) n["recipe"] = absolute(l["recipe"].get<std::string>(), base);
      if (l.contains("class")) n["class"] = l["class"];
      else if (!l.contains("recipe")) {
        if (a.class_name.empty()) throw InputError(where + ": no 'class' or 'recipe' (or give --class)");
        n["class"] = a.class_name;
      }
      json params = global_params;
      json line_params = l.value("params", json::object());
      absolute_file_params(line_params, files, base);
      for (const auto& [k, v] : line_params.items()) params[k] = v;
      if (!params.empty()) n["params"] = params;
      if (l.contains("name")) {
        check_name(l["name"].get<std::string>(), where);
        n["name"] = l["name"];
      }
      lines.push_back(n);
    }
    if (lines.empty()) throw InputError("manifest '" + file.string() + "' has no jobs");
  } else {
    if (a.class_name.empty())
      throw InputError("give a manifest (MANIFEST.jsonl) or --class with meshes or folders of meshes");
    for (const auto& in : a.inputs) {
      std::vector<fs::path> files;
      std::error_code ec;
      if (fs::is_directory(in, ec)) {
        for (const auto& e : fs::directory_iterator(in, ec))
          if (e.is_regular_file() && is_mesh_file(e.path())) files.push_back(e.path());
        std::sort(files.begin(), files.end());
        if (files.empty()) throw InputError("folder '" + in + "' has no .obj, .off or .ply files");
      } else {
        if (!fs::is_regular_file(in, ec)) throw InputError("cannot read '" + in + "'");
        files.push_back(in);
      }
      for (const auto& f : files) {
        json n = {{"mesh", absolute(f, ".")}, {"class", a.class_name}};
        if (!global_params.empty()) n["params"] = global_params;
        lines.push_back(n);
      }
    }
  }
  // Names: given, else the mesh's (or recipe's) stem; clashes get the extension, then a number.
  std::set<std::string> used;
  for (const auto& l : lines)
    if (l.contains("name") && !used.insert(l["name"].get<std::string>()).second)
      throw InputError("two jobs are named '" + l["name"].get<std::string>() + "'");
  for (auto& l : lines) {
    if (l.contains("name")) continue;
    const fs::path p = l.contains("mesh") ? l["mesh"].get<std::string>() : l["recipe"].get<std::string>();
    std::string stem = p.stem().string();
    for (auto& c : stem)
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.' || c == '+')) c = '_';
    if (stem.empty() || stem[0] == '.') stem = "job" + stem;
    std::string name = stem;
    if (used.count(name)) name = stem + "-" + lower(p.extension().string().substr(std::min<size_t>(1, p.extension().string().size())));
    for (int k = 2; used.count(name); ++k) name = fmt::format("{}-{}", stem, k);
    used.insert(name);
    l["name"] = name;
  }
  return lines;
}

// The plugins a resolved recipe uses (its class's and its terms'), by name, each with its
// version and a hash of its library file's bytes (`file_hashes` caches them by path), so
// that a rebuilt or replaced plugin changes the key of the jobs that use it.
json plugins_used(const json& resolved, const Session& s, std::map<std::string, std::string>& file_hashes) {
  std::set<std::string> names;
  if (resolved.contains("class") && resolved["class"].is_string())
    if (const auto* c = s.registry.find_class(resolved["class"].get<std::string>())) names.insert(c->plugin);
  for (const auto& t : resolved.value("terms", json::array()))
    if (t.contains("term") && t["term"].is_string())
      if (const auto* info = s.registry.find_term(t["term"].get<std::string>())) names.insert(info->plugin);
  json out = json::array();
  for (const auto& name : names)
    for (const auto& p : s.loader.plugins())
      if (p.name == name) {
        std::string& hash = file_hashes[p.path];
        if (hash.empty()) {
          Fnv h;
          h.add(read_bytes(p.path));
          hash = h.hex();
        }
        out.push_back({{"name", p.name}, {"version", p.version}, {"hash", hash}});
        break;
      }
  return out;
}

// The child's recipe and the key of a line; errors go into job.error.
BatchJob make_batch_job(const json& line, int index, const BatchArgs& a, const Session& session,
                        std::map<std::string, std::string>& plugin_hashes) {
  BatchJob j;
  j.index = index;
  j.line = line;
  j.name = line["name"].get<std::string>();
  try {
    json r = json::object();
    if (line.contains("recipe")) {
      const fs::path rf = line["recipe"].get<std::string>();
      r = parse_json_file(rf);
      if (!r.is_object()) throw RecipeError("'" + rf.string() + "' is not a JSON object");
      // The recipe's own mesh path is relative to the recipe's folder.
      const fs::path rbase = rf.parent_path();
      if (r.contains("mesh") && r["mesh"].is_string()) r["mesh"] = {{"file", absolute(r["mesh"].get<std::string>(), rbase)}};
      else if (r.contains("mesh") && r["mesh"].is_object() && r["mesh"].contains("file") && r["mesh"]["file"].is_string())
        r["mesh"]["file"] = absolute(r["mesh"]["file"].get<std::string>(), rbase);
      // So are its file parameters, top-level and per term.
      const std::set<std::string> files = file_param_names(session.registry);
      if (r.contains("params")) absolute_file_params(r["params"], files, rbase);
      if (r.contains("terms") && r["terms"].is_array())
        for (auto& t : r["terms"])
          if (t.is_object() && t.contains("params")) absolute_file_params(t["params"], files, rbase);
    }
    if (line.contains("mesh")) r["mesh"] = {{"file", line["mesh"]}};
    if (line.contains("class")) r["class"] = line["class"];
    const json params = line.value("params", json::object());
    for (const auto& [k, v] : params.items()) r["params"][k] = v;
    if (!a.solver.empty()) r["solver"]["name"] = a.solver;
    // The job's factorisation budget too (solver "auto" takes pcg rather than exceed it).
    if (!a.max_memory.empty()) r["solver"]["max_memory"] = a.max_memory;
    if (a.iterations >= 0) r["stop"]["max_iterations"] = a.iterations;
    r["output"] = {{"mesh", "result.obj"}, {"fields", "fields.ply"}, {"history", "history.json"}};
    if (a.report) r["output"]["report"] = "report";
    j.recipe = r;
    j.cls = r.value("class", std::string());
    const json resolved = resolve_recipe(r, session.registry);
    j.plugins = plugins_used(resolved, session, plugin_hashes);
    Fnv h;
    h.add(std::string("kappa ") + version());
    h.add(j.plugins.dump());
    json hashed = resolved;
    if (r.contains("mesh") && r["mesh"].is_object() && r["mesh"].contains("file")) {
      j.mesh = r["mesh"]["file"].get<std::string>();
      hashed.erase("mesh");  // the bytes count, not where they are
      h.add(read_bytes(j.mesh));
    }
    // The bytes of every file a term reads (a planar reference surface, ...) count too.
    map_recipe_files(hashed, session.registry, [&](const std::string& f) {
      h.add(read_bytes(f));
      return f;
    });
    h.add(hashed.dump());
    j.key = h.hex();
  } catch (const std::exception& e) {
    j.error = e.what();
  }
  return j;
}

// ---------------------------------------------------------------------------------
// Records and the commit of a job's folder.

json read_record(const fs::path& dir) {
  for (const char* f : {"done.json", "failed.json"}) {
    std::error_code ec;
    if (!fs::exists(dir / f, ec)) continue;
    json j = json::parse(read_bytes(dir / f), nullptr, false);
    if (j.is_object()) return j;
  }
  return json();
}

std::string now_iso() {
  const std::time_t t = std::time(nullptr);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&t));
  return b;
}

// Makes `staging` the job's folder OUTDIR/<name>: one rename (an exchange when the folder
// exists, then the old contents are removed), so readers see the old folder or the new one.
void commit(const fs::path& staging, const fs::path& final_dir) {
  std::error_code ec;
  if (!fs::exists(final_dir, ec)) {
    if (::rename(staging.c_str(), final_dir.c_str()) != 0)
      throw InputError(fmt::format("cannot rename '{}' to '{}': {}", staging.string(), final_dir.string(), std::strerror(errno)));
    return;
  }
  if (::renameat2(AT_FDCWD, staging.c_str(), AT_FDCWD, final_dir.c_str(), RENAME_EXCHANGE) == 0) {
    fs::remove_all(staging, ec);
    return;
  }
  // File systems without the exchange (some network ones): move the old folder aside first.
  const fs::path old = staging.string() + ".old";
  if (::rename(final_dir.c_str(), old.c_str()) != 0 || ::rename(staging.c_str(), final_dir.c_str()) != 0)
    throw InputError(fmt::format("cannot replace '{}': {}", final_dir.string(), std::strerror(errno)));
  fs::remove_all(old, ec);
}

// The last "kappa: error: ..." line of a child's log, without the prefix; else its last
// line (e.g. the dynamic loader's, when a memory limit stops the start).
std::string error_line(const fs::path& log, bool or_last = true) {
  std::ifstream in(log);
  std::string line, found, last;
  while (std::getline(in, line)) {
    if (line.rfind("kappa: error: ", 0) == 0) found = line.substr(14);
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return found.empty() && or_last ? last : found;
}

json base_record(const BatchJob& j) {
  json r;
  r["name"] = j.name;
  r["index"] = j.index;
  r["mesh"] = j.mesh.empty() ? json() : json(j.mesh);
  r["class"] = j.cls.empty() ? json() : json(j.cls);
  r["key"] = j.key;
  r["kappa_version"] = version();
  r["plugins"] = j.plugins.is_array() ? j.plugins : json::array();
  r["memory_estimate"] = j.memory_estimate >= 0 ? json(j.memory_estimate) : json();
  r["host"] = host_name();
  return r;
}

// ---------------------------------------------------------------------------------
// Memory: the estimate that gates a job's start.

// Seconds since the epoch (the records' start_time and end_time).
double unix_time() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// The memory the running jobs may take together, bytes: --memory-budget, else --max-memory,
// else inside a Slurm job its allocation (SLURM_MEM_PER_NODE, or SLURM_MEM_PER_CPU times
// the CPUs, MiB), else the memory available when the batch starts; 0 for "off" (no gate).
double memory_budget(const BatchArgs& a, int cores) {
  if (a.memory_budget == "off") return 0;
  if (!a.memory_budget.empty()) return static_cast<double>(parse_memory(a.memory_budget, "--memory-budget"));
  if (!a.max_memory.empty()) return static_cast<double>(parse_memory(a.max_memory));
  double budget = available_memory_mib() * kMiB;
  if (const char* m = std::getenv("SLURM_MEM_PER_NODE"); m && std::atof(m) > 0)
    budget = std::min(budget, std::atof(m) * kMiB);
  else if (const char* c = std::getenv("SLURM_MEM_PER_CPU"); c && std::atof(c) > 0)
    budget = std::min(budget, std::atof(c) * cores * kMiB);
  return budget;
}

// ---------------------------------------------------------------------------------
// Child processes.

struct Running {
  BatchJob* job = nullptr;
  pid_t pid = -1;
  fs::path staging;
  Clock::time_point start;
  double start_time = 0;  // unix_time() at the start
  bool timed_out = false, interrupted = false, killed = false;
  Clock::time_point stop_sent;
};

struct ChildSpec {
  std::string exe;
  std::vector<std::string> plugin_dirs;
  int threads = 1;
  std::uint64_t max_memory = 0;
};

// Starts `kappa [--plugin-dir ...] COMMAND...` in `dir` (its output to dir/log.txt).
pid_t spawn(const ChildSpec& spec, const fs::path& dir, const std::vector<std::string>& command) {
  // Everything the child needs is prepared before fork: after it only system calls.
  std::vector<std::string> args = {spec.exe};
  for (const auto& d : spec.plugin_dirs) args.insert(args.end(), {"--plugin-dir", absolute(d, ".")});
  args.insert(args.end(), command.begin(), command.end());
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string s = *e;
    bool ours = false;
    for (const char* k : {"KAPPA_THREADS=", "OMP_NUM_THREADS=", "OPENBLAS_NUM_THREADS=", "MKL_NUM_THREADS="})
      ours = ours || s.rfind(k, 0) == 0;
    if (!ours) env.push_back(s);
  }
  env.push_back(fmt::format("KAPPA_THREADS={}", spec.threads));
  for (const char* k : {"OMP_NUM_THREADS=1", "OPENBLAS_NUM_THREADS=1", "MKL_NUM_THREADS=1"}) env.push_back(k);
  std::vector<char*> argv, envp;
  for (auto& s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  for (auto& s : env) envp.push_back(s.data());
  envp.push_back(nullptr);
  const std::string dir_s = fs::absolute(dir).string(), log = (fs::absolute(dir) / "log.txt").string();
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw InputError(std::string("cannot start a job: fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::setpgid(0, 0);                     // signals reach it only through the batch
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // the batch killed -> its jobs die too
    if (::getppid() != parent) ::_exit(127);
    if (::chdir(dir_s.c_str()) != 0) ::_exit(127);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int nul = ::open("/dev/null", O_RDONLY);
    if (fd < 0 || nul < 0) ::_exit(127);
    ::dup2(nul, 0), ::dup2(fd, 1), ::dup2(fd, 2);
    if (spec.max_memory > 0) {
      rlimit rl{static_cast<rlim_t>(spec.max_memory), static_cast<rlim_t>(spec.max_memory)};
      ::setrlimit(RLIMIT_AS, &rl);
    }
    ::execve(argv[0], argv.data(), envp.data());
    static const char msg[] = "kappa: error: cannot start the job: exec failed (is --max-memory too small?)\n";
    [[maybe_unused]] const ssize_t n = ::write(1, msg, sizeof msg - 1);
    ::_exit(127);
  }
  // The parent sets the group too, so that it exists when spawn returns: a signal to -pid
  // sent at once (a --timeout of milliseconds) then reaches the child, not ESRCH.
  ::setpgid(pid, pid);
  return pid;
}

// The record of a job whose child has ended; also writes the thumbnail.
json finish_record(const Running& r, int wait_status, const rusage& ru, const BatchArgs& a) {
  const BatchJob& j = *r.job;
  json rec = base_record(j);
  const double seconds = std::chrono::duration<double>(Clock::now() - r.start).count();
  int code = -1;
  std::string signal_text;
  if (WIFEXITED(wait_status)) code = WEXITSTATUS(wait_status);
  else if (WIFSIGNALED(wait_status)) {
    code = 128 + WTERMSIG(wait_status);
    signal_text = fmt::format("killed by signal {} ({})", WTERMSIG(wait_status), strsignal(WTERMSIG(wait_status)));
  }
  rec["exit_status"] = code;
  rec["time"] = seconds;
  rec["start_time"] = r.start_time;
  rec["end_time"] = unix_time();
  rec["peak_memory"] = static_cast<double>(ru.ru_maxrss) * 1024.0;
  std::error_code ec;
  json history;
  if (fs::exists(r.staging / "history.json", ec)) {
    history = json::parse(read_bytes(r.staging / "history.json"), nullptr, false);
    if (history.is_discarded()) history = json();
  }
  if (history.is_object()) {
    rec["iterations"] = history.value("iterations", json::array()).size();
    rec["converged"] = history.value("converged", false);
    rec["metrics_before"] = history.contains("initial") ? history["initial"].value("metrics", json::object()) : json::object();
    rec["metrics_after"] = history.contains("best") ? history["best"].value("metrics", json::object()) : json::object();
  }
  // A killed child's last line is any progress line: then the signal is the reason.
  const std::string err = error_line(r.staging / "log.txt", WIFEXITED(wait_status));
  std::string status, reason;
  if (r.timed_out) {
    status = "timeout";
    reason = fmt::format("timed out after {:g} s", a.timeout);
  } else if (r.interrupted && code != 0) {
    status = "interrupted";
    reason = history.is_object() ? "interrupted; best iterate written: " + history.value("reason", std::string())
                                 : "interrupted" + (signal_text.empty() ? std::string() : " (" + signal_text + ")");
  } else if ((code == 0 || code == 3) && history.is_object()) {
    status = history.value("converged", false) ? "converged" : "not_converged";
    reason = history.value("reason", std::string());
  } else {
    status = "failed";
    if (!err.empty()) reason = err;
    else if (!signal_text.empty())
      reason = signal_text + (a.max_memory.empty() ? std::string() : " (memory limit " + a.max_memory + "?)");
    else reason = fmt::format("exit status {}", code);
  }
  rec["status"] = status;
  rec["reason"] = reason;
  if (fs::exists(r.staging / "fields.ply", ec)) batch::write_thumbnail(r.staging / "fields.ply", r.staging / "thumbnail.png");
  json outs = json::object();
  for (const auto& [k, f] : std::vector<std::pair<std::string, std::string>>{
           {"result", "result.obj"}, {"fields", "fields.ply"}, {"history", "history.json"},
           {"report", "report"}, {"thumbnail", "thumbnail.png"}, {"log", "log.txt"}, {"recipe", "recipe.json"}})
    if (fs::exists(r.staging / f, ec)) outs[k] = j.name + "/" + f;
  rec["outputs"] = outs;
  rec["finished"] = now_iso();
  return rec;
}

// ---------------------------------------------------------------------------------

void write_slurm_script(const BatchArgs& a, const GlobalOptions& g, const std::vector<json>& lines,
                        const fs::path& outdir) {
  std::string manifest;
  for (const auto& l : lines) manifest += l.dump() + "\n";
  write_file_atomically((outdir / "batch-manifest.jsonl").string(), manifest);
  json names = json::array();
  for (const auto& l : lines) names.push_back(l["name"]);
  write_file_atomically((outdir / "batch-jobs.json").string(), json{{"jobs", names}}.dump(1) + "\n");
  const int n = a.array_size > 0 ? std::min<int>(a.array_size, static_cast<int>(lines.size())) : static_cast<int>(lines.size());
  const std::string out = fs::absolute(outdir).lexically_normal().string();
  auto* q = &batch::shell_quote;
  std::string s = "#!/bin/bash\n# Written by `kappa batch --slurm` (docs/batch.md): one array task per share of the jobs.\n";
  s += "#SBATCH --job-name=kappa-batch\n";
  s += fmt::format("#SBATCH --array=0-{}\n", n - 1);
  s += fmt::format("#SBATCH --output={}/slurm-%A_%a.out\n", out);
  if (!a.partition.empty()) s += "#SBATCH --partition=" + a.partition + "\n";
  if (!a.time_limit.empty()) s += "#SBATCH --time=" + a.time_limit + "\n";
  if (!a.mem.empty()) s += "#SBATCH --mem=" + a.mem + "\n";
  std::string cmd = q(self_executable());
  for (const auto& d : g.plugin_dirs) cmd += " --plugin-dir " + q(absolute(d, "."));
  cmd += " batch " + q(out + "/batch-manifest.jsonl") + " -o " + q(out);
  if (a.report) cmd += " --report";
  if (a.force) cmd += " --force";
  if (a.iterations >= 0) cmd += fmt::format(" --iterations {}", a.iterations);
  if (!a.solver.empty()) cmd += " --solver " + q(a.solver);
  if (a.timeout > 0) cmd += fmt::format(" --timeout {:g}", a.timeout);
  if (!a.max_memory.empty()) cmd += " --max-memory " + q(a.max_memory);
  if (!a.memory_budget.empty()) cmd += " --memory-budget " + q(a.memory_budget);
  if (a.jobs > 0) cmd += fmt::format(" --jobs {}", a.jobs);
  s += "# The share comes from SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT.\n";
  s += cmd + "\n";
  s += "# When every task has ended: kappa batch --collect " + q(out) + "\n";
  const fs::path script = outdir / "batch.sbatch";
  write_file_atomically(script.string(), s);
  fs::permissions(script, fs::perms::owner_exec | fs::perms::group_exec | fs::perms::others_exec, fs::perm_options::add);
  std::printf("kappa batch: wrote %s (%d array tasks over %zu jobs)\n", script.c_str(), n, lines.size());
  if (a.submit) {
    const std::string collect = q(self_executable()) + " batch --collect " + q(out);
    // --parsable prints "id" or "id;cluster"; the collecting job's id is printed too so
    // that scripts (tests/slurm/slurm_test.sh) can wait for it.
    const std::string c = fmt::format(
        "id=$(sbatch --parsable {}) && id=${{id%%;*}} && echo \"kappa batch: submitted array job $id\" && "
        "cid=$(sbatch --parsable --dependency=afterany:$id --job-name=kappa-collect --output={} --wrap {}) && "
        "echo \"kappa batch: submitted collecting job ${{cid%%;*}}; {}/batch.json follows when the array has ended\"",
        q(script.string()), q(out + "/slurm-collect-%j.out"), q(collect), out);
    std::fflush(stdout);  // the "wrote" line before sbatch's
    const int st = std::system(c.c_str());
    if (st != 0) throw InputError("sbatch failed (is Slurm available?)");
  }
}

// Rows of every job found under OUTDIR (the job list of --slurm or the shards' summaries
// names jobs that have no record yet: status missing).
int collect(const fs::path& outdir) {
  std::error_code ec;
  if (!fs::is_directory(outdir, ec)) throw InputError("--collect '" + outdir.string() + "': not a folder");
  std::vector<std::string> names;
  std::set<std::string> seen;
  auto add = [&](const std::string& n) {
    if (seen.insert(n).second) names.push_back(n);
  };
  std::map<std::string, json> shard_rows;
  if (fs::exists(outdir / "batch-jobs.json", ec))
    for (const auto& n : parse_json_file(outdir / "batch-jobs.json").value("jobs", json::array())) add(n.get<std::string>());
  std::vector<fs::path> shard_files;
  for (const auto& e : fs::directory_iterator(outdir, ec)) {
    const auto f = e.path().filename().string();
    if (f.rfind("batch.shard-", 0) == 0 && e.path().extension() == ".json") shard_files.push_back(e.path());
  }
  std::sort(shard_files.begin(), shard_files.end());
  std::vector<json> found;
  for (const auto& f : shard_files)
    for (const auto& r : parse_json_file(f).value("jobs", json::array())) {
      found.push_back(r);
      shard_rows[r.value("name", std::string())] = r;
    }
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(outdir, ec))
    if (e.is_directory() && e.path().filename().string()[0] != '.') dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const auto& d : dirs) {
    json r = read_record(d);
    if (r.is_object()) found.push_back(r);
  }
  std::stable_sort(found.begin(), found.end(),
                   [](const json& x, const json& y) { return x.value("index", 0) < y.value("index", 0); });
  for (const auto& r : found) add(r.value("name", std::string()));
  std::vector<json> rows;
  int unfinished = 0;
  for (const auto& n : names) {
    json r = read_record(outdir / n);
    if (!r.is_object()) r = shard_rows.count(n) ? shard_rows[n] : json{{"name", n}, {"status", "missing"}, {"reason", "no record"}};
    if (!batch::is_finished(r.value("status", std::string()))) ++unfinished;
    rows.push_back(r);
  }
  batch::write_summary(outdir, rows);
  std::printf("kappa batch: %zu jobs, %d not finished; wrote %s\n", rows.size(), unfinished,
              (outdir / "index.html").c_str());
  return unfinished ? 1 : 0;
}

int run_batch(const BatchArgs& a, const GlobalOptions& g) {
  if (!a.collect.empty()) return collect(a.collect);
  if (a.outdir.empty()) throw InputError("give the output folder with -o OUTDIR");
  if (a.inputs.empty()) throw InputError("give a manifest or meshes");
  if (a.timeout < 0) throw InputError("--timeout must be >= 0");
  const std::uint64_t max_memory = a.max_memory.empty() ? 0 : parse_memory(a.max_memory);
  if (!a.memory_budget.empty() && a.memory_budget != "off") parse_memory(a.memory_budget, "--memory-budget");
  Session s;
  s.load(g.plugin_dirs);
  const std::vector<json> lines = job_lines(a, s.registry);
  const fs::path outdir = a.outdir;
  std::error_code ec;
  fs::create_directories(outdir / ".staging", ec);
  if (ec) throw InputError("cannot create folder '" + outdir.string() + "': " + ec.message());
  if (a.slurm) {
    write_slurm_script(a, g, lines, outdir);
    return 0;
  }
  const auto [shard, shards] = shard_of(a.shard);

  std::vector<BatchJob> jobs;
  std::map<std::string, std::string> plugin_hashes;
  for (size_t i = 0; i < lines.size(); ++i)
    if (static_cast<int>(i % shards) == shard)
      jobs.push_back(make_batch_job(lines[i], static_cast<int>(i), a, s, plugin_hashes));

  // Leftovers of an earlier run of these jobs (killed before its commit) go.
  std::set<std::string> mine;
  for (const auto& j : jobs) mine.insert(j.name);
  for (const auto& e : fs::directory_iterator(outdir / ".staging", ec)) {
    const auto f = e.path().filename().string();
    if (mine.count(f.substr(0, f.find('@')))) fs::remove_all(e.path(), ec);
  }
  if (shards == 1) {
    json names = json::array();
    for (const auto& j : jobs) names.push_back(j.name);
    write_file_atomically((outdir / "batch-jobs.json").string(), json{{"jobs", names}}.dump(1) + "\n");
  }

  std::map<std::string, json> rows;
  std::vector<BatchJob*> todo;
  int skipped = 0;
  for (auto& j : jobs) {
    if (!a.force && !j.key.empty()) {
      json r = read_record(outdir / j.name);
      if (r.is_object() && batch::is_finished(r.value("status", std::string())) && r.value("key", std::string()) == j.key) {
        r["run"] = "skipped";
        rows[j.name] = r;
        ++skipped;
        continue;
      }
    }
    todo.push_back(&j);
  }
  const int cores = available_cores();
  const int n_jobs = std::max(1, a.jobs > 0 ? a.jobs : cores);
  ChildSpec spec{self_executable(), g.plugin_dirs, std::max(1, cores / n_jobs), max_memory};
  const double budget = memory_budget(a, cores);
  std::printf("kappa batch: %zu jobs%s, %d finished before, %zu to run, %d at a time (%d threads each)%s\n", jobs.size(),
              shards > 1 ? fmt::format(" (share {}/{})", shard, shards).c_str() : "", skipped, todo.size(), n_jobs,
              spec.threads,
              budget > 0 ? fmt::format(", within {:.0f} MiB by their estimated peaks", budget / kMiB).c_str() : "");
  std::fflush(stdout);

  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {}, old_term {};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  const std::string host = host_name();

  int done_count = 0, failures = 0;
  const size_t total = todo.size();
  auto record_done = [&](BatchJob& j, json rec, const fs::path& staging) {
    rec["run"] = "ran";
    const bool finished = batch::is_finished(rec["status"].get<std::string>());
    json stored = rec;
    stored.erase("run");
    write_file_atomically((staging / (finished ? "done.json" : "failed.json")).string(), stored.dump(1) + "\n");
    commit(staging, outdir / j.name);
    rows[j.name] = rec;
    if (!finished) ++failures;
    ++done_count;
    std::string extra;
    if (rec.contains("iterations")) extra = fmt::format(", {} iterations", rec["iterations"].dump());
    if (rec.contains("time")) extra += fmt::format(", {:.2f} s", rec["time"].get<double>());
    std::printf("kappa batch: [%d/%zu] %s: %s (%s%s)\n", done_count, total, j.name.c_str(),
                rec["status"].get<std::string>().c_str(), rec.value("reason", std::string()).c_str(), extra.c_str());
    std::fflush(stdout);
  };

  std::vector<Running> running;
  size_t next = 0;
  int forwarded = 0;
  const auto grace = std::chrono::seconds(10);
  // A job's memory estimate comes from a child `kappa run recipe.json --estimate-memory`
  // (batch::estimate_peak_memory), so that its set-up never blocks, or crashes, this
  // loop. True when the estimate is known (memory_estimate < 0: none; the job's own
  // child then reports why its set-up fails); false while the pre-pass runs.
  BatchJob* estimating = nullptr;  // at most one pre-pass at a time
  auto estimate = [&](BatchJob& j) {
    if (j.estimated) return true;
    if (budget <= 0 || !j.error.empty()) return j.estimated = true;
    if (j.estimate_pid < 0) {
      if (estimating) return false;
      j.estimate_dir = outdir / ".staging" / fmt::format("{}@{}.{}.estimate", j.name, host, ::getpid());
      fs::remove_all(j.estimate_dir, ec);
      fs::create_directories(j.estimate_dir, ec);
      write_file_atomically((j.estimate_dir / "recipe.json").string(), j.recipe.dump(2) + "\n");
      j.estimate_start = Clock::now();
      // Without the jobs' address-space limit: a job over --max-memory is to be told by
      // its estimate, not by a pre-pass that cannot start.
      ChildSpec unbounded = spec;
      unbounded.max_memory = 0;
      j.estimate_pid =
          spawn(unbounded, j.estimate_dir, {"run", "recipe.json", "--estimate-memory", "estimate.json", "--quiet"});
      estimating = &j;
      return false;
    }
    int st = 0;
    const pid_t p = ::waitpid(j.estimate_pid, &st, WNOHANG);
    if (p == 0) {
      // A set-up that outlives the job's --timeout gets no estimate: the job's own run times out.
      if (a.timeout > 0 && Clock::now() - j.estimate_start > std::chrono::duration<double>(a.timeout)) {
        ::kill(-j.estimate_pid, SIGKILL);
        ::waitpid(j.estimate_pid, &st, 0);
      } else {
        return false;
      }
    }
    j.estimate_pid = -1;
    estimating = nullptr;
    if (fs::exists(j.estimate_dir / "estimate.json", ec)) {
      const json e = json::parse(read_bytes(j.estimate_dir / "estimate.json"), nullptr, false);
      if (e.is_object() && e.contains("memory_estimate") && e["memory_estimate"].is_number())
        j.memory_estimate = e["memory_estimate"].get<double>();
    }
    fs::remove_all(j.estimate_dir, ec);
    return j.estimated = true;
  };
  auto stop_estimate = [&] {
    if (!estimating) return;
    int st = 0;
    ::kill(-estimating->estimate_pid, SIGKILL);
    ::waitpid(estimating->estimate_pid, &st, 0);
    fs::remove_all(estimating->estimate_dir, ec);
    estimating->estimate_pid = -1;
    estimating = nullptr;
  };
  // What the running jobs hold or may still take: each its estimate, or its resident set if larger.
  auto reserved = [&] {
    double sum = 0;
    for (const auto& r : running) sum += std::max(r.job->memory_estimate, resident_bytes(r.pid));
    return sum;
  };
  while (next < todo.size() || !running.empty()) {
    const bool stopping = g_signals > 0;
    while (!stopping && running.size() < static_cast<size_t>(n_jobs) && next < todo.size()) {
      BatchJob& j = *todo[next];
      if (!estimate(j)) break;
      std::string refused = j.error;
      json refused_status = 2;
      if (refused.empty() && budget > 0 && j.memory_estimate > budget) {
        refused = fmt::format("its estimated peak memory, {:.0f} MiB, is over the batch's memory budget of {:.0f} MiB "
                              "(--memory-budget, --max-memory); not started",
                              j.memory_estimate / kMiB, budget / kMiB);
        refused_status = json();
      }
      // Jobs start in manifest order, each when its estimate fits beside the running ones.
      if (refused.empty() && budget > 0 && !running.empty() && reserved() + std::max(0.0, j.memory_estimate) > budget)
        break;
      ++next;
      const fs::path staging = outdir / ".staging" / fmt::format("{}@{}.{}", j.name, host, ::getpid());
      fs::remove_all(staging, ec);
      fs::create_directories(staging, ec);
      if (!refused.empty()) {
        json rec = base_record(j);
        rec["status"] = "failed";
        rec["reason"] = refused;
        rec["exit_status"] = refused_status;
        rec["outputs"] = json::object();
        rec["finished"] = now_iso();
        record_done(j, rec, staging);
        continue;
      }
      write_file_atomically((staging / "recipe.json").string(), j.recipe.dump(2) + "\n");
      Running r;
      r.job = &j;
      r.staging = staging;
      r.start = Clock::now();
      r.start_time = unix_time();
      r.pid = spawn(spec, staging, {"run", "recipe.json"});
      running.push_back(r);
    }
    // The next job's pre-pass runs while the started ones run.
    if (!stopping && next < todo.size()) estimate(*todo[next]);
    // Signals: the first asks the jobs to stop with their best iterates, a second kills them.
    if (g_signals > forwarded) {
      stop_estimate();
      for (auto& r : running) {
        r.interrupted = true;
        ::kill(-r.pid, g_signals > 1 ? SIGKILL : SIGINT);
        if (r.stop_sent == Clock::time_point{}) r.stop_sent = Clock::now();
      }
      if (forwarded == 0)
        std::fprintf(stderr, "kappa batch: stopping: %zu running jobs finish with their best iterates (again to kill them)\n",
                     running.size());
      forwarded = g_signals;
    }
    for (auto it = running.begin(); it != running.end();) {
      int st = 0;
      rusage ru{};
      const pid_t p = ::wait4(it->pid, &st, WNOHANG, &ru);
      if (p == it->pid) {
        json rec = finish_record(*it, st, ru, a);
        record_done(*it->job, rec, it->staging);
        it = running.erase(it);
        continue;
      }
      const auto now = Clock::now();
      if (a.timeout > 0 && !it->timed_out && now - it->start > std::chrono::duration<double>(a.timeout)) {
        it->timed_out = true;
        it->stop_sent = now;
        ::kill(-it->pid, SIGINT);
      }
      if ((it->timed_out || it->interrupted) && !it->killed && now - it->stop_sent > grace) {
        it->killed = true;
        ::kill(-it->pid, SIGKILL);
      }
      ++it;
    }
    if (!running.empty() || estimating || (g_signals > 0 && next < todo.size())) {
      if (g_signals > 0 && running.empty()) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  stop_estimate();
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);

  std::vector<json> out;
  for (const auto& j : jobs) {
    if (rows.count(j.name)) out.push_back(rows[j.name]);
    else {
      json r = read_record(outdir / j.name);
      if (!r.is_object()) r = base_record(j), r["status"] = "interrupted", r["reason"] = "not started";
      out.push_back(r);
    }
  }
  if (shards == 1) {
    batch::write_summary(outdir, out);
  } else {
    write_file_atomically((outdir / fmt::format("batch.shard-{}-of-{}.json", shard, shards)).string(),
                          json{{"shard", shard}, {"shards", shards}, {"jobs", out}}.dump(1) + "\n");
  }
  std::printf("kappa batch: %d ran, %d skipped, %d not finished; %s\n", done_count, skipped, failures,
              shards == 1 ? (outdir / "index.html").c_str()
                          : fmt::format("share {}/{} (kappa batch --collect merges the shares)", shard, shards).c_str());
  if (g_signals > 0) return 130;
  return failures ? 1 : 0;
}

}  // namespace

void add_batch(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<BatchArgs>();
  auto* c = app.add_subcommand("batch", "optimise many meshes, one child process per job, resumable (docs/batch.md)");
  c->add_option("inputs", a->inputs, "MANIFEST.jsonl, or meshes and folders of meshes with --class")
      ->type_name("MANIFEST|MESH_OR_DIR");
  c->add_option("-o,--out", a->outdir, "output folder: OUTDIR/<name>/ per job, batch.csv, batch.json, index.html")
      ->type_name("OUTDIR");
  c->add_option("--class", a->class_name, "surface class of every job (short form; the manifest's default)");
  c->add_option("--param", a->params, "KEY=VALUE parameter of every job (repeatable; a manifest line's params win)");
  c->add_option("--iterations", a->iterations, "maximum number of iterations per job");
  c->add_option("--solver", a->solver, "linear solver of every job");
  c->add_flag("--report", a->report, "write each job's report folder");
  c->add_option("--jobs", a->jobs, "jobs at a time (default: the cores)");
  c->add_option("--timeout", a->timeout, "seconds a job may run before it is stopped (0: no limit)");
  c->add_option("--max-memory", a->max_memory,
                 "address-space limit of each job, e.g. 2G, and the default --memory-budget")
      ->type_name("SIZE");
  c->add_option("--memory-budget", a->memory_budget,
                "memory the running jobs may take together by their estimated peaks (default: --max-memory, else "
                "the available memory; off: no gate)")
      ->type_name("SIZE|off");
  c->add_flag("--force", a->force, "redo finished jobs too");
  c->add_option("--shard", a->shard, "run the I-th of N shares of the jobs (default in a Slurm array: its task)")
      ->type_name("I/N");
  c->add_option("--collect", a->collect, "merge the records under OUTDIR into one summary")->type_name("OUTDIR");
  c->add_flag("--slurm", a->slurm, "write OUTDIR/batch.sbatch, a Slurm array script, instead of running");
  c->add_option("--partition", a->partition, "--slurm: partition");
  c->add_option("--time", a->time_limit, "--slurm: time limit per array task, e.g. 1:00:00");
  c->add_option("--mem", a->mem, "--slurm: memory per array task, e.g. 4G");
  c->add_option("--array-size", a->array_size, "--slurm: array tasks (default: one per job)");
  c->add_flag("--submit", a->submit, "--slurm: submit the script with sbatch (and a collecting job after it)");
  c->final_callback([a, &g] {
    const int code = run_batch(*a, g);
    if (code != 0) throw CLI::RuntimeError(code);
  });
}

}  // namespace kappa::cli
