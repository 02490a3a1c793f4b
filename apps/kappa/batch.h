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

}  // namespace kappa::cli::batch
