// Exit statuses of runs (README, "Exit status"; apps/kappa/run_job.h), interrupts that
// keep the best iterate, and progress when stderr is not a terminal.
#include <doctest/doctest.h>

#include <kappa/mesh_io.h>

#include <nlohmann/json.hpp>

#include "cli.h"

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <string>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace kappa;
using test::TempDir;
using test::count_lines;

namespace {

// A run that is no success: exit `status`, one line on stderr containing `phrase`, every
// file of `kept` still holding "precious\n" and none of `absent` written.
void check_refused(const test::CommandResult& r, int status, const std::string& phrase, const TempDir& d,
                   std::initializer_list<const char*> kept, std::initializer_list<const char*> absent) {
  CAPTURE(r.err);
  CAPTURE(r.out);
  CHECK(r.status == status);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.find(phrase) != std::string::npos);
  for (const char* k : kept) CHECK(test::read_text(d / k) == "precious\n");
  for (const char* a : absent) CHECK(!std::filesystem::exists(d / a));
}

}  // namespace

namespace {

// `kappa ARGS...` started in `dir` with stdout and stderr to files; the child's pid.
pid_t spawn_kappa(const TempDir& dir, const std::vector<std::string>& args) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  if (::chdir(dir.path.c_str()) != 0) ::_exit(127);
  const int out = ::open(".stdout", O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int err = ::open(".stderr", O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int in = ::open("/dev/null", O_RDONLY);
  if (out < 0 || err < 0 || in < 0) ::_exit(127);
  ::dup2(in, 0);
  ::dup2(out, 1);
  ::dup2(err, 2);
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(KAPPA_EXECUTABLE));
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  ::execv(KAPPA_EXECUTABLE, argv.data());
  ::_exit(127);
}

// Waits for the child at most `seconds`; -1 when it is still running (then killed) or did
// not exit normally.
int wait_exit(pid_t pid, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  int st = 0;
  while (std::chrono::steady_clock::now() < end) {
    const pid_t r = ::waitpid(pid, &st, WNOHANG);
    if (r == pid) return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ::kill(pid, SIGKILL);
  ::waitpid(pid, &st, 0);
  return -1;
}

void interrupt_mid_run(int sig, const std::string& command) {
  TempDir d;
  // 80 x 41 vertices, willmore and no tolerance: dozens of iterations after the first.
  REQUIRE(test::kappa("gen cylinder --radius 1 --height 1 --segments 80 --rings 41 --perturb 0.05 --seed 2 -o c.obj", d)
              .status == 0);
  std::vector<std::string> args;
  if (command == "run") {
    std::ofstream(d / "r.json") << R"({"mesh": "c.obj", "class": "willmore",
      "stop": {"max_iterations": 100000, "energy_rtol": 0, "step_tol": 0},
      "output": {"mesh": "out.obj", "fields": "f.ply", "history": "h.json"}})";
    args = {"run", "r.json"};
  } else {
    args = {"optimize", "c.obj", "--class", "willmore", "-o", "out.obj", "--fields", "f.ply", "--history",
            "h.json", "--iterations", "100000", "--set", "stop.energy_rtol=0", "--set", "stop.step_tol=0"};
  }
  const pid_t pid = spawn_kappa(d, args);
  REQUIRE(pid > 0);
  // The first iteration line means the loop runs (and the handlers are installed).
  bool running = false;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(300);
  while (std::chrono::steady_clock::now() < end) {
    if (test::read_text(d / ".stderr").find("iter ") != std::string::npos) {
      running = true;
      break;
    }
    int st = 0;
    if (::waitpid(pid, &st, WNOHANG) == pid) break;  // ended before its first iteration
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  CAPTURE(test::read_text(d / ".stderr"));
  REQUIRE(running);
  REQUIRE(::kill(pid, sig) == 0);
  const int status = wait_exit(pid, 300);
  const std::string err = test::read_text(d / ".stderr");
  CAPTURE(err);
  CAPTURE(test::read_text(d / ".stdout"));
  CHECK(status == 130);
  CHECK(err.find("interrupted") != std::string::npos);
  const auto h = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK(h["termination"] == "interrupted");
  CHECK(h["converged"] == false);
  CHECK(h["iterations"].size() >= 1);
  const auto out = read_mesh(d / "out.obj");
  const auto f = read_mesh(d / "f.ply");
  CHECK(out.mesh.num_vertices() == 80 * 41);
  CHECK(f.fields.find_vertex("displacement") != nullptr);
  // Atomic writes: no temporary file is left beside the outputs.
  for (const auto& e : std::filesystem::directory_iterator(d.path))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}

}  // namespace

TEST_CASE("SIGINT mid-run: the best iterate, its fields and history are written, exit 130") {
  interrupt_mid_run(SIGINT, "optimize");
}

TEST_CASE("SIGTERM during kappa run: the same") { interrupt_mid_run(SIGTERM, "run"); }

TEST_CASE("an empty mesh is no success: exit 4, one line, nothing written") {
  TempDir d;
  std::ofstream(d / "empty.obj") << "";
  std::ofstream(d / "comments.obj") << "# nothing here\n# at all\n";
  std::ofstream(d / "keep.obj") << "precious\n";
  for (const char* in : {"empty.obj", "comments.obj"}) {
    CAPTURE(in);
    const auto r = test::kappa(std::string("optimize ") + in + " --class minimal -o keep.obj --history h.json", d);
    CAPTURE(r.err);
    CHECK(r.status == 4);
    CHECK(r.err.find("kappa: error: ") != std::string::npos);
    CHECK(r.err.find("no faces") != std::string::npos);
    CHECK(r.err.find(in) != std::string::npos);
    CHECK(test::read_text(d / "keep.obj") == "precious\n");
    CHECK(!std::filesystem::exists(d / "h.json"));
    const auto q = test::kappa(std::string("optimize ") + in + " --class minimal -o keep.obj --quiet", d);
    CHECK(q.status == 4);
    CHECK(count_lines(q.err) == 1);
  }
}

TEST_CASE("a result that is not finite is no success: exit 6, nothing written") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 12 --rings 7 --perturb 0.05 --seed 1 -o c.obj", d).status == 0);
  std::ofstream(d / "keep.ply") << "precious\n";
  const auto r = test::kappa(
      "optimize c.obj --class minimal --set 'weights.target=1e300' -o out.obj --fields keep.ply --history h.json "
      "--quiet",
      d);
  check_refused(r, 6, "not finite", d, {"keep.ply"}, {"out.obj", "h.json"});
}

TEST_CASE("a linear solver failure is no success: exit 5, one line, nothing written") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 8 --rings 4 -o c.obj", d).status == 0);
  std::ofstream(d / "keep.obj") << "precious\n";
  // The target weight jumps from 1 to 1e300 after the first iteration: the input and the
  // first iterate have finite energies, the next system has entries beyond a double.
  const auto r = test::kappa(
      "optimize c.obj --class minimal --set 'weights.target={\"piecewise\": [[0, 1], [2, 1e300]]}' -o keep.obj "
      "--history h.json --quiet",
      d);
  check_refused(r, 5, "linear solver failed", d, {"keep.obj"}, {"h.json"});
}

TEST_CASE("a run whose every step was rejected is no success: exit 7, nothing written") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 12 --rings 7 --perturb 0.05 --seed 1 -o c.obj", d).status == 0);
  // Under scheduled damping a step is accepted only if the energy does not grow above
  // reject_factor times the current one: a factor of zero rejects every step.
  const auto r = test::kappa(
      "optimize c.obj --class minimal --set solver.damping=schedule --set stop.reject_factor=0 "
      "--set stop.max_retries=1 -o out.obj --quiet",
      d);
  check_refused(r, 7, "no step improved the input", d, {}, {"out.obj"});
  // Zero iterations asked for is not this: the input is what was asked for.
  CHECK(test::kappa("optimize c.obj --class minimal --iterations 0 -o zero.obj --quiet", d).status == 0);
}

TEST_CASE("a run that neither converges nor improves its target: exit 8, nothing written") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 12 --rings 5 -o c.obj", d).status == 0);
  std::ofstream(d / "keep.obj") << "precious\n";
  // Two minimal steps head for the catenoid (K < 0): measured by |K| (about zero on the
  // cylinder), the target got worse.
  const auto r = test::kappa(
      "optimize c.obj --class minimal --iterations 2 --set estimate.quantity=K -o keep.obj --history h.json --quiet",
      d);
  check_refused(r, 8, "the target did not improve: K estimated by", d, {"keep.obj"}, {"h.json"});
  CHECK(r.err.find("nothing was written") != std::string::npos);
  // By |H|, the class's own target, the same two steps improve it: exit 0, the check in the history.
  const auto h = test::kappa("optimize c.obj --class minimal --iterations 2 -o out.obj --history h.json --quiet", d);
  CAPTURE(h.err);
  REQUIRE(h.status == 0);
  const auto hist = nlohmann::json::parse(test::read_text(d / "h.json"));
  CHECK(hist["converged"] == false);
  CHECK(hist["target_check"]["source"] == "estimate");
  CHECK(hist["target_check"]["name"] == "H");
  CHECK(hist["target_check"]["improved"] == true);
  CHECK(hist["target_check"]["result"].get<double>() < hist["target_check"]["initial"].get<double>());
  CHECK(h.out.find("  target check (estimate): H area-weighted mean ") != std::string::npos);
}

TEST_CASE("a surface that runs away is no result: exit 9, one line, nothing written") {
  // cmc with H = 0.5 on a disc of radius 5: a spherical cap on that circle has H <= 0.2,
  // so the energy has no minimum and the surface balloons (area 78 -> 7e6 in 6 iterations),
  // while the target estimate |H - c| still falls a little (0.500 -> 0.4985): without this
  // rule the run exited 0 with the balloon.
  TempDir d;
  REQUIRE(test::kappa("gen disc --radius 5 -o disc.obj", d).status == 0);
  std::ofstream(d / "out.obj") << "precious\n";
  const auto r = test::kappa("optimize disc.obj --class cmc --param H=0.5 -o out.obj --history h.json --quiet", d);
  check_refused(r, 9, "ran away", d, {"out.obj"}, {"h.json"});
  // The same class on a disc that a cap spans (radius 1, H = 0.5 < 1) is no runaway.
  REQUIRE(test::kappa("gen disc --radius 1 -o unit.obj", d).status == 0);
  const auto ok = test::kappa("optimize unit.obj --class cmc --param H=0.5 -o cap.obj --quiet", d);
  CAPTURE(ok.err);
  CHECK(ok.status == 0);
}

TEST_CASE("without a terminal a run prints progress lines on stderr; --quiet silences them") {
  TempDir d;
  REQUIRE(test::kappa("gen cylinder --segments 16 --rings 9 --perturb 0.02 --seed 3 -o c.obj", d).status == 0);
  const auto r = test::kappa("optimize c.obj --class minimal -o out.obj", d);
  REQUIRE(r.status == 0);
  CAPTURE(r.err);
  CHECK(r.err.find("kappa: setting up minimal on c.obj\n") != std::string::npos);
  CHECK(r.err.find("kappa: optimising: |V| 144") != std::string::npos);
  CHECK(r.err.find("iter    1/") != std::string::npos);  // the first iteration always
  CHECK(r.err.find('\r') == std::string::npos);          // lines, not a live line
  const auto q = test::kappa("optimize c.obj --class minimal -o out.obj --quiet", d);
  CHECK(q.status == 0);
  CHECK(q.err.empty());
  const auto g = test::kappa("--quiet optimize c.obj --class minimal -o out.obj", d);
  CHECK(g.status == 0);
  CHECK(g.err.empty());
  const auto v = test::kappa("optimize c.obj --class minimal -o out.obj --verbose", d);
  CHECK(v.status == 0);
  const auto h = test::kappa("optimize c.obj --class minimal -o out.obj --history h.json --quiet", d);
  const auto hist = nlohmann::json::parse(test::read_text(d / "h.json"));
  // --verbose: one line per iteration.
  int iter_lines = 0;
  for (size_t p = v.err.find("iter "); p != std::string::npos; p = v.err.find("iter ", p + 1)) ++iter_lines;
  CHECK(iter_lines == static_cast<int>(hist["iterations"].size()));
  std::ofstream(d / "r.json") << R"({"mesh": "c.obj", "class": "minimal", "output": {"mesh": "out.obj"}})";
  const auto run = test::kappa("run r.json", d);
  CHECK(run.status == 0);
  CHECK(run.err.find("kappa: setting up minimal from r.json\n") != std::string::npos);
  CHECK(test::kappa("run r.json --quiet", d).err.empty());
}
