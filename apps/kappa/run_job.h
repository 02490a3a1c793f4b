#pragma once
// Running a job (run_job.cpp), shared by optimize, run and demo.
#include <stdexcept>
#include <string>
#include <vector>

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
  kExitNoImprovement = 8,   // not converged, and the target (TargetCheck) no better than the input's
  kExitRunaway = 9,         // the result's bounding box grew more than kRunawayGrowth times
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

// An output a command will write, and what it must be.
struct OutputPath {
  enum Kind { mesh, fields, json, folder, png };
  std::string path;
  Kind kind;
  std::string option;  // how the user named it: "-o", "--history", "output.fields", ...
};

// Every output checked before any work (issue 13): a format the kind can be written in
// (a mesh format for meshes, .ply for fields, .json, .png; a folder for a report), an
// existing, writable folder to write in, not a folder itself (but a report), no two
// outputs the same file, and no output one of `inputs`. Throws InputError naming the
// option and the path; nothing is written either way.
void check_outputs(const std::vector<OutputPath>& outputs, const std::vector<std::string>& inputs);

// The outputs of a resolved recipe's "output" section (labelled "output.mesh", ...), or
// with `cli` by the flags of kappa optimize (-o, --fields, --history, --report).
std::vector<OutputPath> recipe_outputs(const std::string& mesh, const std::string& fields, const std::string& history,
                                       const std::string& report, bool cli);

// Runs a job: progress, outputs (atomically), final statement. Returns the exit status
// (0, 3 or 130) or throws RunFailure with one of the others.
int run_job(Job& job, const RunSettings& settings);

}  // namespace kappa::cli
