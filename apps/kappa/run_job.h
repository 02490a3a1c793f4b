#pragma once
// Running a job (run_job.cpp), shared by optimize, run and demo.
#include <stdexcept>
#include <string>

namespace kappa {
struct Job;
}

namespace kappa::cli {

// Exit statuses of the commands that run an optimisation (README, "Exit status").
enum ExitStatus : int {
  kExitSuccess = 0,
  kExitBadInput = 2,        // unreadable or invalid input, recipe or option (kappa::Error)
  kExitNotConverged = 3,    // --strict and the run did not converge
  kExitEmptyMesh = 4,       // the mesh has no faces (an empty or non-mesh file)
  kExitSolverFailure = 5,   // the linear solver could not factorise or solve
  kExitNonFinite = 6,       // non-finite coordinates, energies or fields in the result
  kExitNoProgress = 7,      // no step was accepted: the result would be the input
  kExitInterrupted = 130,   // SIGINT or SIGTERM: the best iterate so far was written
};

// A run that failed after its input was accepted: main() prints the message as one line
// ("kappa: error: ...") and exits with the status.
struct RunFailure : std::runtime_error {
  RunFailure(int exit_status, const std::string& message) : std::runtime_error(message), status(exit_status) {}
  int status;
};

struct RunSettings {
  bool verbose = false;  // a line per iteration on stderr, also on a terminal
  bool strict = false;   // exit 3 when the run did not converge
  bool quiet = false;    // no progress on stderr (warnings and errors still)
};

// Progress on stderr: on a terminal one line kept up to date; otherwise (a log file, a
// pipe, a batch job) one line per set-up phase and per iteration, at most one every 10 s.
void progress_phase(const RunSettings& settings, const std::string& text);

// Runs a job: progress, outputs (atomically), final statement. Returns the exit status
// (0, 3 or 130) or throws RunFailure with one of the others.
int run_job(Job& job, const RunSettings& settings);

}  // namespace kappa::cli
