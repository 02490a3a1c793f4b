#pragma once
// A Problem owns the mesh, the unknowns x, the terms and their rows (DESIGN.md 3):
// set-up declares blocks and rows once; each iteration refreshes constants, evaluates
// all rows in parallel into fixed slots, and assembles J^T W^2 J + eps^2 I and
// -J^T W^2 r on the fixed pattern.
#include <kappa/geometry.h>
#include <kappa/linear_solver.h>
#include <kappa/mesh.h>
#include <kappa/schedule.h>
#include <kappa/term.h>
#include <kappa/variables.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace kappa {

struct TermInstance {
  std::string name;
  RowClass row_class = RowClass::hard;
  Schedule weight;
  std::unique_ptr<Term> term;
  int first_row = 0, row_count = 0;
};

class Problem {
 public:
  // `normalize`: scale the vertex positions to unit mean edge length (DESIGN.md 4).
  explicit Problem(Mesh mesh, bool normalize = true);
  ~Problem();
  Problem(Problem&&) noexcept;

  // Terms are set up and initialised in the order they are added.
  void add_term(std::string name, RowClass row_class, std::unique_ptr<Term> term,
                Schedule weight = Schedule(1.0));
  // Declares variables and rows, initialises x, builds the fixed pattern.
  void setup();
  // Re-initialises every block but "vertex" from the current positions.
  void reinitialize();

  const Mesh& mesh() const { return mesh_; }
  const Variables& variables() const { return variables_; }
  std::vector<double>& x() { return x_; }
  const std::vector<double>& x() const { return x_; }
  const std::vector<TermInstance>& terms() const { return terms_; }
  int num_rows() const { return num_rows_; }
  int num_free() const { return pattern_.n; }
  const SparsePattern& hessian_pattern() const { return pattern_; }
  // Per free unknown: a group id for the unknowns of one element of a block other than
  // "vertex" (the candidates for local elimination), -1 for vertex coordinates.
  std::vector<int> elimination_groups() const;
  // The mesh's quad polylines (quad_polylines) as lines of free unknowns for iterative
  // solvers: each vertex by the free index of its x coordinate, lines cut at vertices
  // with a fixed coordinate.
  LineFamilies solver_lines() const;
  std::int64_t jacobian_nnz() const { return static_cast<std::int64_t>(support_.size()); }
  double length_scale() const { return scale_; }
  const GeometryCache& geometry() const { return geometry_; }
  Context context(int iteration = 0) const;

  // Positions in model units (de-normalised) of the current x.
  std::vector<Vec3> model_positions() const;
  std::vector<Vec3> model_positions(const std::vector<double>& x) const;

  // Per-iteration pipeline.
  void refresh(int iteration);  // geometry, then every term's refresh()
  void evaluate(int iteration); // all rows, parallel
  // Sum of squared residuals of each term's rows (unweighted), size terms().size().
  void term_sums(std::vector<double>& sums) const;
  // term_sums() of the linearised rows r + J dx at the current state (the energies the
  // linear model predicts for the step dx, over free indices), size terms().size().
  void predicted_term_sums(const std::vector<double>& dx, std::vector<double>& sums) const;
  // Weighted per-vertex energy of the rows of one class (rows with a vertex).
  void vertex_energy(RowClass c, const std::vector<double>& term_weights,
                     std::vector<double>& out) const;
  // H = J^T W^2 J + eps^2 I on hessian_pattern() and g = -J^T W^2 r, W from term weights.
  void assemble(const std::vector<double>& term_weights, double eps,
                std::vector<double>& hessian_values, std::vector<double>& rhs) const;
  // x[free[k]] += dx[k].
  void apply_step(const std::vector<double>& dx, double scale = 1.0);
  // Term::project() of every term whose owned blocks no other term's rows read (after a
  // step, before refresh()); false when no term may project.
  bool project(int iteration);
  // Per term: whether project() calls it (set up by setup()).
  const std::vector<char>& projecting_terms() const { return projecting_; }
  double max_abs_step(const std::vector<double>& dx) const;
  // Every term's metrics() and fields() at the current state.
  void metrics(int iteration, std::vector<Metric>& out) const;
  void term_fields(Fields& out) const;

  // Raw rows, for tests and diagnostics.
  const std::vector<double>& residuals() const { return residual_; }
  const std::vector<double>& gradients() const { return gradient_; }
  const std::vector<std::int64_t>& row_start() const { return row_start_; }
  const std::vector<int>& row_support() const { return support_; }
  const std::vector<int>& free_index() const { return free_of_; }

 private:
  struct Impl;
  Mesh mesh_;
  Variables variables_;
  std::vector<double> x_, x_initial_;
  std::vector<TermInstance> terms_;
  GeometryCache geometry_;
  double scale_ = 1.0;
  Vec3 center_ = Vec3::Zero();
  bool normalize_ = true, set_up_ = false;

  int num_rows_ = 0;
  std::vector<std::int64_t> row_start_;   // size num_rows + 1, into support_/gradient_
  std::vector<int> support_;              // x indices
  std::vector<int> row_vertex_;
  std::vector<double> residual_, gradient_;
  std::vector<int> free_of_;              // x index -> free index or -1
  std::vector<int> x_of_free_;            // free index -> x index
  std::vector<char> projecting_;          // per term: owns blocks no other term reads
  SparsePattern pattern_;
  std::unique_ptr<Impl> impl_;            // column views and assembly maps
};

}  // namespace kappa
