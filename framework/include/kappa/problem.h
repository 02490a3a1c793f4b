#pragma once
// A Problem owns the mesh, the unknowns x, the terms and their rows (docs/architecture.md, Data flow of one run):
// set-up declares blocks and rows once; each iteration refreshes constants, evaluates
// all rows in parallel into fixed slots, and assembles J^T W^2 J + eps^2 I and
// -J^T W^2 r on the fixed pattern.
#include <kappa/export.h>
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

struct KAPPA_API TermInstance {
  std::string name;
  RowClass row_class = RowClass::hard;
  Schedule weight;
  std::unique_ptr<Term> term;
  int first_row = 0, row_count = 0;
  int first_element = 0, element_count = 0;
};

// How vertices may move in a step. `full`: every free coordinate is an unknown of the
// linear solve. `normal`: each vertex whose three coordinates are free moves along its
// per-iteration vertex normal only, one unknown per vertex (Surface Evolver's
// hessian_normal): the step solves the system restricted to that subspace, so tangential
// drift cannot happen within a step and the factor is about 9x smaller. Other blocks and
// partly fixed vertices keep their coordinates as unknowns.
// `full_then_normal`: both, full until Problem::use_normal_motion() switches (the
// optimizer switches when full steps stop paying: large deformations first, then the
// normal endgame).
enum class VertexMotion { full, normal, full_then_normal };

class KAPPA_API Problem {
 public:
  // `normalize`: scale the vertex positions to unit mean edge length (docs/architecture.md, Conventions).
  explicit Problem(Mesh mesh, bool normalize = true);
  ~Problem();
  Problem(Problem&&) noexcept;

  // Terms are set up and initialised in the order they are added.
  void add_term(std::string name, RowClass row_class, std::unique_ptr<Term> term,
                Schedule weight = Schedule(1.0));
  // Before setup(): the subspace of vertex steps (default full).
  void set_vertex_motion(VertexMotion motion);
  VertexMotion vertex_motion() const { return motion_; }
  // The motion of the steps now: normal or full (full_then_normal: full until switched).
  bool normal_motion_active() const { return normal_active_; }
  // full_then_normal: from now on steps move vertices along their normals.
  void use_normal_motion();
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
  int num_elements() const { return num_elements_; }
  int num_free() const { return pattern_.n; }
  const SparsePattern& hessian_pattern() const { return pattern_; }
  // The pattern of the system the linear solver factorises: hessian_pattern() in full
  // motion, its restriction to the step subspace in normal motion.
  const SparsePattern& solver_pattern() const { return normal_active_ ? reduced_pattern_ : pattern_; }
  int num_solver_unknowns() const { return solver_pattern().n; }
  // Restricts an assembled system (on hessian_pattern()) to the step subspace of the
  // current iterate (vertex normals of geometry()): hs = B^T H B, rs = B^T rhs. In full
  // motion a copy.
  void restrict_system(const std::vector<double>& hessian_values, const std::vector<double>& rhs,
                       std::vector<double>& solver_values, std::vector<double>& solver_rhs) const;
  // The step dx = B ds over free indices from the solver's solution ds.
  void expand_step(const std::vector<double>& ds, std::vector<double>& dx) const;
  // Per solver unknown: a group id for the unknowns of one element of a block other than
  // "vertex" (the candidates for local elimination), -1 for vertex unknowns.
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
  // Sets the vertex entries of x to positions in model units (a vertex at its input
  // position gets its input entries bit for bit); the caller reinitialises, refreshes and
  // evaluates. Used where a later stage's result comes back (Job polish).
  void set_model_positions(const std::vector<Vec3>& p);

  // Per-iteration pipeline.
  void refresh(int iteration);  // geometry, then every term's refresh()
  void evaluate(int iteration); // all rows, parallel
  // Per term (unweighted): the sum of squared residuals of its rows plus the sum of its
  // element energies; size terms().size().
  void term_sums(std::vector<double>& sums) const;
  // term_sums() as the step's model predicts it for dx (over free indices): rows
  // linearised, r + J dx; elements to second order, E + g dx + dx^T H dx / 2.
  void predicted_term_sums(const std::vector<double>& dx, std::vector<double>& sums) const;
  // Weighted per-vertex energy of the rows of one class (rows with a vertex).
  void vertex_energy(RowClass c, const std::vector<double>& term_weights,
                     std::vector<double>& out) const;
  // H = J^T W^2 J + sum of weighted element Hessians + eps^2 I on hessian_pattern() and
  // g = -J^T W^2 r - sum of weighted element gradients, W from term weights. With
  // `convex_elements` every element Hessian is first projected onto the positive
  // semidefinite matrices (its negative eigenvalues set to 0), so that H is positive
  // definite: the modified Newton step where the exact model is not convex.
  void assemble(const std::vector<double>& term_weights, double eps,
                std::vector<double>& hessian_values, std::vector<double>& rhs, bool convex_elements = false) const;
  // The terms' rank-one Hessian parts (Term::rank_one) as dense vectors over the free
  // indices, weight including the term's weight squared.
  struct RankOne {
    int term = -1;
    double weight = 0.0;
    std::vector<double> u;
  };
  void rank_one_parts(const std::vector<double>& term_weights, std::vector<RankOne>& out) const;
  // Restricts a vector over free indices to the solver's unknowns (B^T v; a copy in full motion).
  void restrict_vector(const std::vector<double>& v, std::vector<double>& out) const;
  // Term::accept() of every term (after an accepted step).
  void accept(int iteration);
  // x[free[k]] += dx[k].
  void apply_step(const std::vector<double>& dx, double scale = 1.0);
  // Term::project() of every term whose owned blocks no other term's rows read (after a
  // step, before refresh()); false when no term may project.
  bool project(int iteration);
  // Per term: whether project() calls it (set up by setup()).
  const std::vector<char>& projecting_terms() const { return projecting_; }
  double max_abs_step(const std::vector<double>& dx) const;
  // Tangential relaxation (Surface Evolver's vertex averaging): every vertex with three
  // free coordinates moves by `lambda` of the way to the area-weighted centroid of its
  // faces' centroids, projected onto its tangent plane (vertex normal of geometry(),
  // which must be current). Moves the mesh along itself; the shape changes only to
  // second order. Call refresh() afterwards.
  void relax_tangentially(double lambda);
  // Every term's metrics() and fields() at the current state.
  void metrics(int iteration, std::vector<Metric>& out) const;
  void term_fields(Fields& out) const;

  // Raw rows, for tests and diagnostics.
  const std::vector<double>& residuals() const { return residual_; }
  const std::vector<double>& gradients() const { return gradient_; }
  const std::vector<std::int64_t>& row_start() const { return row_start_; }
  const std::vector<int>& row_support() const { return support_; }
  const std::vector<int>& free_index() const { return free_of_; }
  const std::vector<double>& element_energies() const { return energy_; }
  const std::vector<double>& element_gradients() const { return element_gradient_; }
  const std::vector<double>& element_hessians() const { return element_hessian_; }
  const std::vector<std::int64_t>& element_start() const { return element_start_; }
  const std::vector<std::int64_t>& element_hessian_start() const { return element_hessian_start_; }
  const std::vector<int>& element_support() const { return element_support_; }

 private:
  struct Impl;
  void build_reduction();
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
  int num_elements_ = 0;
  std::vector<std::int64_t> element_start_;          // size num_elements + 1, into element_support_
  std::vector<std::int64_t> element_hessian_start_;  // size num_elements + 1, into element_hessian_
  std::vector<int> element_support_, element_vertex_;
  std::vector<double> energy_, element_gradient_, element_hessian_;
  mutable std::vector<double> element_hessian_convex_;  // assemble(convex_elements = true)
  std::vector<int> free_of_;              // x index -> free index or -1
  std::vector<int> x_of_free_;            // free index -> x index
  std::vector<char> projecting_;          // per term: owns blocks no other term reads
  SparsePattern pattern_;
  VertexMotion motion_ = VertexMotion::full;
  bool normal_active_ = false;
  // Normal motion: per free index its solver unknown and, for a reduced vertex, the
  // coordinate (0..2; -1: the unknown is the free index itself); per solver unknown the
  // reduced vertex (-1: none).
  std::vector<int> solver_of_free_, component_of_free_, vertex_of_solver_;
  SparsePattern reduced_pattern_;
  std::vector<int> reduced_slot_;  // per entry of pattern_: its entry in reduced_pattern_
  std::unique_ptr<Impl> impl_;            // column views and assembly maps
};

}  // namespace kappa
