#pragma once
// Test kit for terms (shipped for plugin authors, used by kappa's generic suite).
// For every term of a set-up problem, at a randomly perturbed state with the
// per-iteration constants frozen:
// - gradient check: each row's gradient against central finite differences along
//   random directions (exact for quadratic rows up to rounding);
// - quadratic check: the third finite difference of r(x + t d) in t vanishes, i.e. the
//   row is at most quadratic in x (docs/architecture.md, Parts, "Terms and rows");
// - for energy elements (Term::evaluate_elements): the gradient against central
//   differences of the energy and the Hessian against central differences of the
//   gradient (Newton's model is exact to second order).
#include <kappa/export.h>
#include <kappa/problem.h>

#include <cstdint>
#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API TermCheckOptions {
  double perturbation = 0.05;  // random displacement of every unknown (normalised units)
  double fd_step = 1e-5;       // finite-difference step along a unit direction
  double quadratic_step = 0.3; // step of the third difference
  int directions = 3;
  std::uint64_t seed = 1;
};

struct KAPPA_API TermCheckResult {
  std::string term;
  int rows = 0;
  double gradient_error = 0;   // max over rows and directions of |fd - J d| / (1 + |J d|)
  int gradient_worst_row = -1; // row within the term
  double quadratic_error = 0;  // max of |third difference| / (1 + max |r|)
  int quadratic_worst_row = -1;
  double linearization_error = 0;  // linearized terms: |fd of the re-linearised r - J d| / (1 + |J d|)
  int elements = 0;
  double element_gradient_error = 0;  // max of |fd of E - g d| / (1 + |g d|)
  double element_hessian_error = 0;   // max over support entries of |fd of g - H d| / (1 + |H d|)
  int element_worst = -1;
};

// Leaves x as it was. Calls refresh() once at the perturbed state.
KAPPA_API std::vector<TermCheckResult> check_terms(Problem& problem, const TermCheckOptions& options = {});

}  // namespace kappa
