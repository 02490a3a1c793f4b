// Factory of the linear solver back ends.
#include <kappa/error.h>
#include <kappa/linear_solver.h>

namespace kappa {

std::vector<std::string> linear_solver_names() { return {}; }

std::unique_ptr<LinearSolver> make_linear_solver(const SolverOptions& options) {
  throw SolverError("unknown linear solver '" + options.name + "'");
}

}  // namespace kappa
