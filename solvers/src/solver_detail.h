#pragma once
// Private helpers shared by the linear solver back ends (not installed, not included by
// framework or plugins): pattern validation, the diagonal-shift schedule, and the
// per-back-end factory functions that make_linear_solver dispatches to.
#include <kappa/linear_solver.h>

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <functional>
#include <vector>

namespace kappa::detail {

// Throws SolverError unless `pattern` is a valid lower-triangle CSC pattern as documented
// in SparsePattern (sizes consistent, rows in range, sorted, strictly ascending, >= the
// column, diagonal first in every column). The message names the offending column.
void validate_pattern(const SparsePattern& pattern);

// Throws SolverError unless values.size() == pattern.nnz(); `who` prefixes the message.
void check_value_count(const char* who, const SparsePattern& pattern,
                       std::span<const double> values);

// Index into `values` of the first non-finite entry, or -1 if all are finite.
std::int64_t first_non_finite(std::span<const double> values);

// Column of the pattern entry with value index `entry` (binary search in col_start).
int column_of_entry(const SparsePattern& pattern, std::int64_t entry);

// max_j |A_jj| over the diagonal entries (values[col_start[j]]); 1 if that is zero, so
// that the shift schedule of a matrix with an all-zero diagonal is still meaningful.
double diagonal_scale(const SparsePattern& pattern, std::span<const double> values);

// The shifts tried after a failed unshifted factorisation: scale * 1e-10, 1e-8, ..., 1
// (six values, growing by x100, the last exactly `scale`).
std::vector<double> shift_schedule(double scale);

// "not positive definite at column N; shifted by S" (ok) or
// "not positive definite at column N; failed even with shift S" (not ok). column < 0
// means the column is unknown and is left out.
std::string shift_message(int column, double shift, bool ok);

// For back ends without a factor (cg, pcg), where positive definiteness cannot be
// checked: rejects non-finite values (naming entry and column), then checks the
// necessary condition "every diagonal entry > 0"; where it fails, result.shift is the
// first shift of shift_schedule() that makes the whole diagonal positive (ok = false
// when none does), and the message ("<who>: diagonal not positive at column N; ...")
// says so.
FactorResult check_diagonal(const char* who, const SparsePattern& pattern, std::span<const double> values);

// Both triangles of a lower-stored pattern (for iterative back ends that multiply by the
// matrix): per column of the full matrix (= row, it is symmetric) its entries in
// ascending order, and for each lower entry k the positions lower_slot[k] and
// upper_slot[k] (-1 on the diagonal) its value fills.
struct FullPattern {
  std::vector<std::int64_t> start;  // n + 1
  std::vector<int> index;
  std::vector<std::int64_t> lower_slot, upper_slot;
};
FullPattern full_pattern(const SparsePattern& pattern);
// check_diagonal(), then, if ok, the values (plus the shift on the diagonal) into the
// full matrix's value array `full` at the slots of `f`.
FactorResult load_full(const char* who, const SparsePattern& pattern, const FullPattern& f,
                       std::span<const double> values, double* full);

// Back ends. Each validates options.ordering and throws SolverError listing the valid
// orderings for an unknown one.
std::unique_ptr<LinearSolver> make_cholmod_solver(const SolverOptions& options);
std::unique_ptr<LinearSolver> make_ldlt_solver(const SolverOptions& options);
std::unique_ptr<LinearSolver> make_cg_solver(const SolverOptions& options);
std::unique_ptr<LinearSolver> make_pcg_solver(const SolverOptions& options);

// "a, b, c" for error messages.
std::string join_names(const std::vector<std::string>& names);

// The factorisation protocol every direct back end follows: reject non-finite values
// (naming the entry and column), `load` the values, try without a shift, then along
// shift_schedule(). `attempt(shift, result, column)` factorises with that diagonal shift,
// counts result.attempts, and on failure sets `column` (the failing column, or -1).
// Without `shift` (SolverOptions::shift_on_failure false) a failure returns at once.
FactorResult factorize_with_shifts(
    const SparsePattern& pattern, std::span<const double> values,
    const std::function<void(std::span<const double>)>& load,
    const std::function<bool(double shift, FactorResult& result, int& column)>& attempt, bool shift = true);

}  // namespace kappa::detail
