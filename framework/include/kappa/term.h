#pragma once
// Terms: groups of rows r_i(x) of the guided projection (thesis 4.2-4.5, docs/architecture.md, The method).
//
// Contract (checked by the generic test suite for every registered term):
// - declare_variables() creates the blocks the term owns and may fix scalars;
// - declare_rows() declares every row once with its support (indices into x); the
//   support never changes, so the sparsity pattern of J is fixed for the run;
// - refresh() recomputes per-iteration constants (vertex normals, areas, signs,
//   reweighting factors) from the current x; it is the only place where state changes;
// - evaluate() writes, for rows [begin, end) of this term, the residual r_i and the
//   gradient dr_i/dx at the support entries, in the declared order. For fixed
//   per-iteration constants each r_i is at most quadratic in x. It is const and is
//   called concurrently on disjoint ranges: no locks, no allocation.
// Weights are not the term's business: the optimizer multiplies every row of a term
// by the term's weight (its schedule times the schedule of its row class).
//
// Energy elements (Newton's method where a quantity is not a sum of squares, e.g. the
// area of a face): instead of, or besides, rows a term may declare elements with
// RowSetup::add_element(). Element e contributes weight^2 * E_e(x) to the objective;
// evaluate_elements() writes E_e, its gradient and its Hessian at the element's
// support (exact, not frozen: the optimizer uses them as the second-order model of the
// step, and the generic suite checks both against finite differences of E_e). The
// Hessian may be indefinite; the optimizer damps the step until the model is convex.
#include <kappa/export.h>
#include <kappa/fields.h>
#include <kappa/geometry.h>
#include <kappa/mesh.h>
#include <kappa/variables.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kappa {

// The three classes of equations (docs/architecture.md, The method), and `damping`: rows that shape
// the step without being part of the objective (a step metric such as the Dirichlet
// energy of the step). Their weight is the optimizer's damping parameter times their
// schedule; their energy is reported apart and never enters the total.
enum class RowClass { hard = 0, fairness = 1, target = 2, damping = 3 };
constexpr int kRowClassCount = 4;
KAPPA_API const char* to_string(RowClass c);

// What every term may read during set-up, refresh and evaluation.
struct KAPPA_API Context {
  const Mesh* mesh = nullptr;
  const Variables* variables = nullptr;
  const double* x = nullptr;               // current unknowns (normalised units)
  const double* x_initial = nullptr;       // unknowns after initialisation
  const GeometryCache* geometry = nullptr; // refreshed from x before refresh()
  double length_scale = 1.0;  // model units per normalised unit (mean edge length)
  int iteration = 0;

  const Vec3* positions() const { return reinterpret_cast<const Vec3*>(x); }
  const Vec3* initial_positions() const { return reinterpret_cast<const Vec3*>(x_initial); }
};

class KAPPA_API VariableSetup {
 public:
  virtual ~VariableSetup() = default;
  virtual const Mesh& mesh() const = 0;
  // Creates a block owned by the calling term; returns its id.
  virtual int create_block(const std::string& name, ElementKind kind, int dimension) = 0;
  virtual void fix(int index) = 0;
  virtual const Variables& variables() const = 0;
};

class KAPPA_API RowSetup {
 public:
  virtual ~RowSetup() = default;
  virtual const Mesh& mesh() const = 0;
  virtual const Variables& variables() const = 0;
  // Id of a block some term created; throws RecipeError naming the calling term and
  // the terms that would provide it when absent.
  virtual int require_block(const std::string& name) = 0;
  // Declares the next row of this term. `support` lists distinct indices into x.
  // `vertex` attributes the row's energy to a vertex for per-vertex energies (-1: none).
  virtual void add_row(std::span<const int> support, int vertex = -1) = 0;
  void add_row(std::initializer_list<int> support, int vertex = -1) {
    add_row(std::span<const int>(support.begin(), support.size()), vertex);
  }
  // Declares the next energy element of this term (see the contract above).
  virtual void add_element(std::span<const int> support, int vertex = -1) = 0;
  void add_element(std::initializer_list<int> support, int vertex = -1) {
    add_element(std::span<const int>(support.begin(), support.size()), vertex);
  }
};

// Output slots of the rows of one term.
class KAPPA_API RowOutput {
 public:
  RowOutput(double* residual, double* gradient, const std::int64_t* row_start)
      : residual_(residual), gradient_(gradient), row_start_(row_start) {}
  double& residual(int row) const { return residual_[row]; }
  double* gradient(int row) const { return gradient_ + row_start_[row]; }

 private:
  double* residual_;
  double* gradient_;
  const std::int64_t* row_start_;  // relative to this term's first row
};

// Output slots of the energy elements of one term: per element its energy, its gradient
// (support order) and its Hessian (support x support, row-major, both triangles).
class KAPPA_API ElementOutput {
 public:
  ElementOutput(double* energy, double* gradient, double* hessian, const std::int64_t* gradient_start,
                const std::int64_t* hessian_start)
      : energy_(energy), gradient_(gradient), hessian_(hessian), gradient_start_(gradient_start),
        hessian_start_(hessian_start) {}
  double& energy(int element) const { return energy_[element]; }
  double* gradient(int element) const { return gradient_ + gradient_start_[element]; }
  double* hessian(int element) const { return hessian_ + hessian_start_[element]; }

 private:
  double *energy_, *gradient_, *hessian_;
  const std::int64_t *gradient_start_, *hessian_start_;  // relative to the term's first element
};

// A named quantity a term reports after every iteration (e.g. "planarity_max"); it goes
// into the history ("metrics") and the progress line. Units: model units where it has any.
struct KAPPA_API Metric {
  std::string name;
  double value = 0;
};

class KAPPA_API Term {
 public:
  virtual ~Term() = default;
  virtual void declare_variables(VariableSetup&) {}
  virtual void declare_rows(RowSetup&) = 0;
  // Writes initial values of the blocks this term owns; the vertex block and the blocks
  // of terms listed earlier are already set. Also called on re-initialisation.
  virtual void initialize(const Context&, std::span<double> x) {}
  virtual void refresh(const Context&) {}
  virtual void evaluate(const Context&, int begin, int end, const RowOutput&) const {}
  // Energy elements [begin, end) of this term (those declared with add_element), in
  // parallel like evaluate(): const, lock-free, allocation-free.
  virtual void evaluate_elements(const Context&, int begin, int end, const ElementOutput&) const {}
  // Optional (variable projection): after each step, set the free unknowns of the blocks
  // this term owns to the minimiser of this term's own rows, the other unknowns held.
  // The problem calls it only where no other term's rows read those blocks, so the step's
  // energy can only fall; the vertex block is never owned by a term. `x` is the whole
  // unknown vector, c.x points into it.
  virtual void project(const Context&, std::span<double> x) const {}
  // True for rows that are the first-order expansion, about the last refresh, of a smooth
  // function (kappa/linearized_term.h): the generic suite then also checks the gradient
  // against finite differences of the function re-linearised at displaced points.
  virtual bool linearized() const { return false; }
  // Optional: a dense rank-one part weight * u u^T of this term's energy Hessian, u over x
  // indices (the gradient of a global quantity such as an enclosed volume): it would fill
  // the factor, so the optimizer keeps it out of the sparse system and applies it with the
  // Sherman-Morrison formula (one more solve with the same factor). Current at the last
  // refresh; the term's weight squared multiplies it like its other energies.
  virtual bool rank_one(const Context&, double& weight, std::vector<std::pair<int, double>>& u) const {
    return false;
  }
  // Optional: called once after every accepted step, before the next iteration's energies
  // are measured (e.g. a Lagrange multiplier update).
  virtual void accept(const Context&) {}
  // Optional: quantities to report after each accepted step (constants are refreshed).
  virtual void metrics(const Context&, std::vector<Metric>& out) const {}
  // Optional: per-vertex / per-face fields of the result (written to the fields PLY).
  virtual void fields(const Context&, Fields& out) const {}
};

}  // namespace kappa
