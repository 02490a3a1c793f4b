#pragma once
// A run's report folder (docs/architecture.md, Data flow of one run, thesis chapter 5): index.html with the results
// table (initial vs result), pictures of the initial mesh, a few intermediate iterations
// and the result coloured by per-vertex target energy, the convergence plot of the
// energies per class (SVG, and PNG for places that cannot show SVG), the history as CSV
// and JSON, and the result as a PLY with its fields.
//
// Use: construct with the problem before optimize(), capture_initial(), pass
// on_iteration() from the optimizer's IterationCallback, capture_result() after
// optimize() returned (x holds the best iterate), then write().
//
// The folder: created if missing (its parent must exist). kappa writes only the files
// it owns (index.html, convergence.svg, convergence.png, history.csv, history.json,
// result.ply, initial.png, iteration_NNNN.png, result.png, result_displacement.png),
// each atomically; other files in the folder are left alone. index.html links only to
// files inside the folder, loads nothing from elsewhere (inline CSS, no scripts) and so
// works offline from disk. Every number of the table carries its full-precision value in
// a data-value attribute ("%.17g"), and the table rows carry data-key attributes
// (total, hard, fairness, target, max_target, seconds, iterations, vertices, edges,
// faces, metric:NAME, extra:LABEL).
#include <kappa/export.h>
#include <kappa/fields.h>
#include <kappa/mesh.h>
#include <kappa/optimizer.h>
#include <kappa/problem.h>

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace kappa {

// A row of the results table the caller computes (e.g. the osculating-paraboloid
// estimate of the target quantity); an absent value is shown as "n/a".
struct KAPPA_API ReportRow {
  std::string label;
  std::optional<double> initial, result;
};

// The state of the mesh at one iteration (0: initial).
struct KAPPA_API ReportSnapshot {
  int iteration = 0;
  std::vector<Vec3> positions;       // model units
  std::vector<double> target_energy; // weighted per-vertex target energy (Problem::vertex_energy)
};

struct KAPPA_API ReportInputs {
  std::string title;        // e.g. "minimal on cylinder.obj"
  std::string description;  // free text under the title (may be empty)
  nlohmann::json history;   // the history document (history_json plus anything the caller adds)
  std::vector<ReportRow> extra_rows;
  Fields result_fields;     // written into result.ply; "displacement" is also pictured
  int image_width = 480, image_height = 360;
  std::string view = "iso";
};

class KAPPA_API ReportBuilder {
 public:
  // Intermediate iterations are captured at 1, 2, 4, 8, ... and up to three are
  // pictured, chosen after the run (see pick_intermediate).
  ReportBuilder(const Problem& problem, const OptimizerOptions& options);

  // The initial state: refreshes and evaluates the problem at iteration 0 (which
  // optimize() does again, so this changes nothing).
  void capture_initial(Problem& problem);
  // To be called from the IterationCallback after each accepted step.
  void on_iteration(const IterationRecord& record, const Problem& problem);
  // The returned state (the best iterate) with the weights of the last iteration.
  void capture_result(const Problem& problem, const RunReport& report);

  const std::vector<ReportSnapshot>& candidates() const { return candidates_; }

  // Writes the folder and returns the paths written (index.html first).
  // Throws InputError if the folder cannot be created or a file cannot be written.
  std::vector<std::string> write(const std::string& folder, const RunReport& report, const Mesh& mesh,
                                 const ReportInputs& inputs) const;

 private:
  std::vector<double> weights(int iteration) const;
  ReportSnapshot snapshot(const Problem& problem, int iteration, int weight_iteration) const;

  const Problem* problem_;
  const OptimizerOptions* options_;
  ReportSnapshot initial_, result_;
  std::vector<ReportSnapshot> candidates_;
  bool have_initial_ = false, have_result_ = false;
};

// Up to three of `captured` (ascending iterations) to picture for a run of
// `iterations` iterations: those nearest to 25%, 50% and 75% of the run, never the
// last iteration (the result is pictured anyway), without repeats, ascending.
KAPPA_API std::vector<int> pick_intermediate(const std::vector<int>& captured, int iterations);

// The convergence plot of a run: total, hard, fairness and target energy per iteration
// (iteration 0 is the initial state), log y.
KAPPA_API std::string convergence_svg(const RunReport& report);

}  // namespace kappa
