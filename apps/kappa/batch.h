#pragma once
// kappa batch (cmd_batch.cpp runs the jobs, batch_summary.cpp writes the summaries).
// docs/batch.md describes the command, the manifest, the records and resumption.
//
// A job's record is the JSON object that becomes its row of the summary:
//   name, index, mesh, class, status, reason, exit_status, iterations, time (s),
//   peak_memory (bytes), metrics_before {..}, metrics_after {..},
//   outputs {result, fields, history, report, thumbnail, log} (relative to OUTDIR),
//   key, kappa_version, plugins [{name, version, hash}], memory_estimate (bytes),
//   start_time and end_time (s since the epoch), finished, host, and "run" (ran | skipped)
//   in a run's summary.
// status: converged | not_converged (finished: OUTDIR/<name>/done.json),
//         failed | timeout | interrupted (OUTDIR/<name>/failed.json), missing (--collect).
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <vector>

namespace kappa {
class Registry;
}

namespace kappa::cli::batch {

// The mesh files taken from a folder: .obj, .off, .ply (any case).
bool is_mesh_file(const std::filesystem::path& p);

// This executable (/proc/self/exe), which runs the jobs and is named in the Slurm script.
std::string self_executable();

// `s` in single quotes for a POSIX shell.
std::string shell_quote(const std::string& s);

// True for the statuses of a finished job (its record is done.json).
bool is_finished(const std::string& status);

// Renders the result (fields PLY, coloured by displacement) as a small PNG; returns
// false (and leaves nothing) when the picture cannot be made.
bool write_thumbnail(const std::filesystem::path& fields_ply, const std::filesystem::path& png);

// OUTDIR/batch.json, OUTDIR/batch.csv, OUTDIR/index.html from the rows (one per job).
void write_summary(const std::filesystem::path& outdir, const std::vector<nlohmann::json>& rows);

// Resident set of a process (0: this one), bytes; 0 when unknown.
double resident_bytes(int pid);

// The estimated peak memory of a run of `recipe` (docs/batch.md, "Memory"), by a pre-pass
// in this process: the job is set up as its run would be and the optimizer runs no
// iteration, which is its symbolic analysis and the choice of solver against the job's
// own factorisation budget (solver "auto" takes pcg when the factor would not fit). The
// estimate is what this process holds before (a kappa process with the plugins loaded)
// plus 2.5 times the heap the problem took (the iterations' Hessian, right-hand sides and
// the trial iterate are of the problem's size) plus the predicted factor of a direct
// solver (RunReport::factor_estimate_mib). Returns {memory_estimate, process_bytes,
// problem_bytes, factor_bytes (bytes), solver}; throws what make_job throws.
// `kappa run RECIPE --estimate-memory OUT.json` writes it: the batch runs that as a child
// process, so that a job's set-up never runs (or crashes) in the batch's own process.
nlohmann::json estimate_peak_memory(const nlohmann::json& recipe, const Registry& registry,
                                    const std::string& base_dir);

}  // namespace kappa::cli::batch
