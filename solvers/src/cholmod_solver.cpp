// The default back end: SuiteSparse CHOLMOD (int interface), supernodal LL^T of the
// lower-stored symmetric matrix. analyze() copies the pattern into a cholmod_sparse owned
// here and runs cholmod_analyze once; factorize() only copies values into that matrix and
// refactorises on the same symbolic factor; solve() uses cholmod_solve2 with workspace
// kept across calls, so the per-iteration path allocates nothing in CHOLMOD.
#include <kappa/error.h>
#include <kappa/linear_solver.h>

#include <algorithm>
#include <cstring>
#include <fmt/format.h>
#include <suitesparse/cholmod.h>

#include <dlfcn.h>

#include <cstdlib>

#include "solver_detail.h"

namespace kappa::detail {

namespace {
// OpenBLAS's own threads spin while they wait; next to TBB's workers, or on a machine
// that is busy with other work, that made supernodal factorisations up to ten times
// slower in our measurements (docs/benchmarks.md). Unless the user chose a thread count
// (OPENBLAS_NUM_THREADS), BLAS runs on one thread; looked up at run time, so any BLAS works.
void limit_blas_threads() {
  static const bool done = [] {
    if (std::getenv("OPENBLAS_NUM_THREADS")) return true;
    using SetThreads = void (*)(int);
    if (auto f = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) f(1);
    return true;
  }();
  (void)done;
}
}  // namespace
namespace {

const char* status_name(int status) {
  switch (status) {
    case CHOLMOD_OK: return "CHOLMOD_OK";
    case CHOLMOD_NOT_INSTALLED: return "CHOLMOD_NOT_INSTALLED (method not installed)";
    case CHOLMOD_OUT_OF_MEMORY: return "CHOLMOD_OUT_OF_MEMORY";
    case CHOLMOD_TOO_LARGE: return "CHOLMOD_TOO_LARGE (integer overflow)";
    case CHOLMOD_INVALID: return "CHOLMOD_INVALID (invalid input)";
    case CHOLMOD_GPU_PROBLEM: return "CHOLMOD_GPU_PROBLEM";
    case CHOLMOD_NOT_POSDEF: return "CHOLMOD_NOT_POSDEF";
    case CHOLMOD_DSMALL: return "CHOLMOD_DSMALL";
    default: return "unknown CHOLMOD status";
  }
}

const char* ordering_name(int ordering) {
  switch (ordering) {
    case CHOLMOD_NATURAL: return "natural";
    case CHOLMOD_GIVEN: return "given";
    case CHOLMOD_AMD: return "amd";
    case CHOLMOD_METIS: return "metis";
    case CHOLMOD_NESDIS: return "nesdis";
    case CHOLMOD_COLAMD: return "colamd";
    case CHOLMOD_POSTORDERED: return "postordered";
    default: return "unknown";
  }
}

const std::vector<std::string>& valid_orderings() {
  static const std::vector<std::string> names{"auto", "amd", "metis", "nesdis"};
  return names;
}

// "auto": CHOLMOD's own strategy (nmethods = 0): AMD, and where AMD's factor is dense
// (flops / nnz(L) >= 500 and nnz(L) / nnz(A) >= 5) also METIS, keeping the better one. On
// the curvature classes at 100k vertices METIS's factor has 24-31% fewer entries than AMD's
// (docs/scaling.md); on small problems AMD is kept and nothing changes.
constexpr int kAutoOrdering = -1;

int parse_ordering(const std::string& name) {
  if (name == "auto") return kAutoOrdering;
  if (name == "amd") return CHOLMOD_AMD;
  if (name == "metis") return CHOLMOD_METIS;
  if (name == "nesdis") return CHOLMOD_NESDIS;
  throw SolverError(fmt::format("cholmod: unknown ordering '{}'; valid orderings: {}", name,
                                join_names(valid_orderings())));
}

// Owns the CHOLMOD workspace and every object allocated with it; frees them (in the
// right order: objects first, then cholmod_finish) on destruction. Not copyable.
struct CholmodContext {
  cholmod_common common{};
  cholmod_sparse* matrix = nullptr;  // lower-stored A; pattern fixed at analyze
  cholmod_factor* factor = nullptr;  // symbolic after analyze, numeric after factorize
  cholmod_dense* rhs = nullptr;      // n x 1, reused by every solve
  cholmod_dense* solution = nullptr; // cholmod_solve2 workspaces (X, Y, E), reused
  cholmod_dense* work_y = nullptr;
  cholmod_dense* work_e = nullptr;

  CholmodContext() {
    if (!cholmod_start(&common)) throw SolverError("cholmod: cholmod_start failed");
    limit_blas_threads();
    common.print = 0;              // CHOLMOD prints nothing; errors surface as SolverError
    common.error_handler = nullptr;
    common.supernodal = CHOLMOD_SUPERNODAL;
    common.quick_return_if_not_posdef = 1;
  }
  CholmodContext(const CholmodContext&) = delete;
  CholmodContext& operator=(const CholmodContext&) = delete;
  ~CholmodContext() {
    release_objects();
    cholmod_finish(&common);
  }
  void release_objects() {
    cholmod_free_dense(&work_e, &common);
    cholmod_free_dense(&work_y, &common);
    cholmod_free_dense(&solution, &common);
    cholmod_free_dense(&rhs, &common);
    cholmod_free_factor(&factor, &common);
    cholmod_free_sparse(&matrix, &common);
  }
  // Throws SolverError for a fatal CHOLMOD status (negative); warnings pass.
  void check(const char* call) const {
    if (common.status < 0)
      throw SolverError(fmt::format("cholmod: {} failed: {} (status {})", call,
                                    status_name(common.status), common.status));
  }
};

// nnz(L) counted from the supernodal structure: supernode s holds columns
// super[s] .. super[s+1]) with nrows = pi[s+1] - pi[s] rows, and its lower trapezoid has
// ncols * nrows - ncols (ncols - 1) / 2 entries. This counts the zeros that relaxed
// amalgamation adds (it is nnz of L as stored, what cholmod_factor_to_sparse would give),
// but not the unused upper part of the dense diagonal blocks that L->xsize includes.
std::int64_t supernodal_nnz(const cholmod_factor& L) {
  const int* super = static_cast<const int*>(L.super);
  const int* pi = static_cast<const int*>(L.pi);
  std::int64_t nnz = 0;
  for (std::size_t s = 0; s < L.nsuper; ++s) {
    const std::int64_t ncols = super[s + 1] - super[s];
    const std::int64_t nrows = pi[s + 1] - pi[s];
    nnz += ncols * nrows - ncols * (ncols - 1) / 2;
  }
  return nnz;
}

// Relaxed supernodal amalgamation: CHOLMOD merges a child supernode into its parent when
// the merged one has at most nrelax[k] columns and a fraction of explicit zeros below
// zrelax[k]. Larger supernodes give BLAS larger blocks at the cost of stored zeros.
// Measured on planarisation (docs/benchmarks.md, "Supernodes"): with CHOLMOD's defaults
// (4, 16, 48 / 0.8, 0.1, 0.05) the numeric factorisation of the 5k-unknown tutorial
// system took 25.8 ms, with (32, 96, 192 / 0.9, 0.5, 0.2) 16.3 ms (+ nnz(L) 40%); at 96k
// and 386k unknowns (8, 32, 96 / 0.9, 0.3, 0.1) was 1.15x and 1.23x faster for 11% more
// nnz(L). Beyond a million unknowns memory decides: CHOLMOD's defaults.
void set_supernode_relaxation(cholmod_common& c, int n) {
  if (n >= 1000000) return;
  const bool small = n < 20000;
  const std::size_t nrelax[3] = {small ? 32u : 8u, small ? 96u : 32u, small ? 192u : 96u};
  const double zrelax[3] = {0.9, small ? 0.5 : 0.3, small ? 0.2 : 0.1};
  for (int k = 0; k < 3; ++k) {
    c.nrelax[k] = nrelax[k];
    c.zrelax[k] = zrelax[k];
  }
}

class CholmodSolver final : public LinearSolver {
 public:
  explicit CholmodSolver(const SolverOptions& options)
      : shift_on_failure_(options.shift_on_failure), ordering_(parse_ordering(options.ordering)) {}

  std::string name() const override { return "cholmod"; }

  void analyze(const SparsePattern& pattern) override {
    validate_pattern(pattern);
    pattern_ = pattern;
    factor_valid_ = false;
    context_.release_objects();  // a repeated analyze() starts from scratch
    cholmod_common& c = context_.common;

    const auto n = static_cast<std::size_t>(pattern.n);
    const auto nnz = static_cast<std::size_t>(pattern.nnz());
    context_.matrix = cholmod_allocate_sparse(n, n, std::max<std::size_t>(nnz, 1), /*sorted=*/1,
                                              /*packed=*/1, /*stype=*/-1, CHOLMOD_REAL, &c);
    context_.check("cholmod_allocate_sparse");
    std::copy(pattern.col_start.begin(), pattern.col_start.end(),
              static_cast<int*>(context_.matrix->p));
    std::copy(pattern.row_index.begin(), pattern.row_index.end(),
              static_cast<int*>(context_.matrix->i));
    std::fill_n(static_cast<double*>(context_.matrix->x), nnz, 0.0);

    if (ordering_ == kAutoOrdering) {
      c.nmethods = 0;
    } else {
      c.nmethods = 1;
      c.method[0].ordering = ordering_;
    }
    c.postorder = 1;
    set_supernode_relaxation(c, pattern.n);
    context_.factor = cholmod_analyze(context_.matrix, &c);
    ++stats_.analyze_count;
    if (context_.factor == nullptr || c.status < 0) {
      const int status = c.status;
      throw SolverError(fmt::format(
          "cholmod: cholmod_analyze with ordering '{}' failed: {} (status {}){}",
          ordering_ == kAutoOrdering ? "auto" : ordering_name(ordering_), status_name(status), status,
          status == CHOLMOD_NOT_INSTALLED ? "; this CHOLMOD build lacks that ordering" : ""));
    }
    stats_.ordering = ordering_name(context_.factor->ordering);
    stats_.factor_nnz = context_.factor->is_super ? supernodal_nnz(*context_.factor)
                                                  : static_cast<std::int64_t>(c.lnz);
    stats_.factor_flops = c.fl;

    context_.rhs = cholmod_allocate_dense(n, 1, n, CHOLMOD_REAL, &c);
    context_.check("cholmod_allocate_dense");
  }

  FactorResult factorize(std::span<const double> values) override {
    if (context_.factor == nullptr) throw SolverError("cholmod: factorize() before analyze()");
    check_value_count("cholmod", pattern_, values);
    factor_valid_ = false;
    ++stats_.factorize_count;

    return factorize_with_shifts(
        pattern_, values, [&](std::span<const double> v) { std::copy(v.begin(), v.end(), static_cast<double*>(context_.matrix->x)); },
        [&](double shift, FactorResult& result, int& column) { return try_factorize(shift, result, column); },
        shift_on_failure_);
  }

  void solve(std::span<const double> rhs, std::span<double> solution) override {
    if (!factor_valid_)
      throw SolverError("cholmod: solve() without a successful factorize()");
    const auto n = static_cast<std::size_t>(pattern_.n);
    if (rhs.size() != n || solution.size() != n)
      throw SolverError(fmt::format("cholmod: solve() needs vectors of size {}, got {} and {}",
                                    n, rhs.size(), solution.size()));
    cholmod_common& c = context_.common;
    std::copy(rhs.begin(), rhs.end(), static_cast<double*>(context_.rhs->x));
    // X, Y, E are allocated on the first call and reused afterwards (same size).
    const int ok = cholmod_solve2(CHOLMOD_A, context_.factor, context_.rhs, nullptr,
                                  &context_.solution, nullptr, &context_.work_y,
                                  &context_.work_e, &c);
    if (!ok || c.status < 0)
      throw SolverError(fmt::format("cholmod: cholmod_solve2 failed: {} (status {})",
                                    status_name(c.status), c.status));
    const double* x = static_cast<const double*>(context_.solution->x);
    std::copy(x, x + n, solution.begin());
  }

  SolverStats stats() const override { return stats_; }

 private:
  bool shift_on_failure_ = true;
  // One numeric factorisation of A + shift I on the analysed symbolic factor. Returns
  // true on success; on a non-positive pivot sets `column` to the original (unpermuted)
  // column where it occurred. Fatal CHOLMOD errors throw.
  bool try_factorize(double shift, FactorResult& result, int& column) {
    cholmod_common& c = context_.common;
    cholmod_factor* L = context_.factor;
    double beta[2] = {shift, 0.0};
    ++result.attempts;
    cholmod_factorize_p(context_.matrix, beta, nullptr, 0, L, &c);
    context_.check("cholmod_factorize_p");
    if (c.status == CHOLMOD_NOT_POSDEF && L->minor < L->n) {
      const int* perm = static_cast<const int*>(L->Perm);
      column = perm != nullptr ? perm[L->minor] : static_cast<int>(L->minor);
      return false;
    }
    factor_valid_ = true;
    return true;
  }

  int ordering_;
  CholmodContext context_;
  SparsePattern pattern_;
  SolverStats stats_;
  bool factor_valid_ = false;
};

}  // namespace

std::unique_ptr<LinearSolver> make_cholmod_solver(const SolverOptions& options) {
  return std::make_unique<CholmodSolver>(options);
}

}  // namespace kappa::detail
