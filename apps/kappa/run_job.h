#pragma once
// Running a job (run_job.cpp), shared by optimize, run and demo.
namespace kappa {
struct Job;
}

namespace kappa::cli {

struct RunSettings {
  bool verbose = false;
  bool strict = false;  // exit 3 when the run did not converge
};

// Runs a job: progress, outputs (atomically), final statement. Returns the exit code.
int run_job(Job& job, const RunSettings& settings);

}  // namespace kappa::cli
