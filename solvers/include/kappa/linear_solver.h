#pragma once
// Sparse symmetric positive definite solvers behind one interface (docs/architecture.md, Parts):
// analyze() once per run on a fixed pattern, factorize() each iteration with new values
// on that same pattern, solve() with the factor.
#include <kappa/export.h>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace kappa {

// Lower triangle of a symmetric n x n matrix in compressed sparse columns: the entries
// of column j are row_index[col_start[j] .. col_start[j+1]), sorted ascending, all
// >= j, the diagonal present (first). Values are passed separately in this order.
struct KAPPA_API SparsePattern {
  int n = 0;
  std::vector<int> col_start{0};
  std::vector<int> row_index;
  std::int64_t nnz() const { return static_cast<std::int64_t>(row_index.size()); }
};

struct KAPPA_API SolverOptions {
  // auto | cholmod | ldlt | cg | pcg. auto: cholmod where the factor the symbolic analysis
  // predicts fits the memory budget, else pcg (the optimizer decides; make_linear_solver
  // gives cholmod for it).
  std::string name = "auto";
  // cholmod: auto | amd | metis | nesdis (auto: AMD, and METIS too where AMD's factor is
  // dense, the better kept; CHOLMOD's own strategy); ldlt: auto (= amd) | amd | natural.
  std::string ordering = "auto";
  double cg_tolerance = 1e-10;    // cg: relative residual
  int cg_max_iterations = 0;      // cg: 0 means 2 n
  // make_schur_solver: "auto" eliminates when the symbolic analysis predicts a smaller
  // factor than without, "always", or "never".
  std::string eliminate = "auto";
  // A matrix that is not positive definite is factorised again with a growing diagonal
  // shift (factorize()); false returns at once with FactorResult::not_positive_definite,
  // for callers that damp the step themselves (Newton steps on indefinite energies).
  bool shift_on_failure = true;
  // The optimizer wraps a direct back end in make_reusing_solver (factor reuse across
  // iterations where the matrix is positive definite by construction); false factorises
  // every matrix, as the thesis does.
  bool reuse = true;
};

struct KAPPA_API FactorResult {
  bool ok = true;       // false: could not be factorised even with the largest shift
  bool not_positive_definite = false;  // ok == false because the matrix is not positive definite
  double shift = 0.0;   // diagonal shift that had to be added (0: none)
  int attempts = 1;     // numeric factorisations done for this call
  std::string message;  // why a shift was needed (e.g. "not positive definite at column 17")
};

struct KAPPA_API SolverStats {
  int analyze_count = 0;
  int factorize_count = 0;
  std::int64_t factor_nnz = 0;  // nnz(L); 0 for cg
  double factor_flops = 0;      // predicted by the symbolic analysis (cholmod); 0 if unknown
  int last_iterations = 0;      // cg iterations of the last solve
  std::int64_t total_iterations = 0;  // cg, pcg: iterations of all solves so far
  double last_residual = 0.0;   // cg relative residual of the last solve
  std::string ordering;
  int eliminated = 0;           // unknowns eliminated locally before the global solve
  int lines = 0;                // pcg: lines solved along (0: block Jacobi only)
  // make_reusing_solver: factorisations skipped (the stale factor served), preconditioner
  // applications of the stale solves (the first one included), and stale solves that ran
  // out of their budget and factorised at once.
  std::int64_t reused = 0;
  std::int64_t reuse_applications = 0;
  std::int64_t reuse_renewed = 0;
};

// Factor reuse (make_reusing_solver).
struct KAPPA_API ReuseOptions {
  // Relative residual of a solve on a stale factor. The optimizer's steps are accepted by
  // the energy they reach, not by the solve's accuracy; at 1e-8 the best energies of the
  // bending classes at 10k-40k vertices agree with the direct solve's to 1e-11.
  double tolerance = 1e-8;
  // Preconditioner applications a stale solve may spend, as a fraction of what one
  // factorisation costs (its flops over a solve's 4 nnz(L)); a solve that needs more
  // factorises at once, one that needs more than half of it renews the factor next time.
  double budget_fraction = 0.25;
  int max_iterations = 40;       // and never more applications than this
};

// Optional structure for iterative back ends: families of lines, each line a list of
// unknown indices i whose unknowns i, i+1, i+2 form one block (a vertex's coordinates),
// consecutive blocks of a line coupled along it (a mesh polyline), the lines of one
// family disjoint. pcg solves along them (line relaxation); direct back ends ignore them.
using LineFamilies = std::vector<std::vector<std::vector<int>>>;

class KAPPA_API LinearSolver {
 public:
  virtual ~LinearSolver() = default;
  virtual std::string name() const = 0;
  // Before analyze(): lines of the matrix's unknowns (see LineFamilies). Default: unused.
  virtual void set_lines(LineFamilies) {}
  // Symbolic analysis (ordering, elimination tree, supernodes). Call once.
  virtual void analyze(const SparsePattern& pattern) = 0;
  // Numeric factorisation of the matrix with `values` on the analysed pattern. If the
  // matrix is not positive definite, retries on the same symbolic factor with a diagonal
  // shift growing from 1e-10 * max|diag| by factors of 100; reports the shift used.
  virtual FactorResult factorize(std::span<const double> values) = 0;
  virtual void solve(std::span<const double> rhs, std::span<double> solution) = 0;
  virtual SolverStats stats() const = 0;
  // make_reusing_solver only: whether the next factorize() may keep the stale factor (the
  // caller knows whether its matrix is positive definite by construction). Default: unused.
  virtual void set_reuse_allowed(bool) {}
};

// Throws SolverError for an unknown name, listing the valid ones.
KAPPA_API std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& options);
KAPPA_API std::vector<std::string> linear_solver_names();

// The back end of `options` with local elimination: group[k] >= 0 puts unknown k in that
// group; a set of groups (at most 16 unknowns each) no two of which are coupled, chosen
// greedily with larger groups first, is eliminated with their own dense Cholesky
// factors, and the back end solves the Schur complement on the other unknowns (its
// pattern is fixed by the matrix's, so it is analysed once). Exact up to rounding.
// options.eliminate "auto" analyses both systems and keeps the one with the smaller
// nnz(L); without that prediction it does not eliminate for cg (the thesis's baseline)
// and always eliminates for pcg (the Schur complement is smaller and better conditioned).
KAPPA_API std::unique_ptr<LinearSolver> make_schur_solver(const SolverOptions& options, std::vector<int> group);

// A direct back end (or make_schur_solver over one) that keeps its factor across
// factorize() calls where allowed (set_reuse_allowed) and solves the current matrix by
// conjugate gradients preconditioned with it, to options.tolerance; renews the factor when
// that gets expensive or fails. For symmetric positive definite matrices only: reuse is
// not allowed until the caller says the matrix is positive definite by construction.
KAPPA_API std::unique_ptr<LinearSolver> make_reusing_solver(std::unique_ptr<LinearSolver> inner,
                                                            const ReuseOptions& options = {});

}  // namespace kappa
