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
#include <map>
#include <memory>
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

// The bounds of the generic suite (tests/plugins/test_terms.cpp) and of
// `kappa plugins --check`: a term passes if every error is below its bound.
struct TermCheckTolerances {
  double gradient = 1e-6;
  double quadratic = 1e-9;
  double element_gradient = 1e-6;
  double element_hessian = 1e-6;
  double linearization = 1e-5;
};
// The failed measures of `r` ("gradient 0.1 > 1e-06; ..."), empty if it passes.
KAPPA_API std::string term_check_failures(const TermCheckResult& r, const TermCheckTolerances& tolerances = {});

class Registry;

// Problems for checking registered terms one at a time on one mesh: the term with the
// registered terms that create the blocks it requires (found once, by setting every
// registered term up alone on the mesh).
class KAPPA_API TermCheckSetup {
 public:
  TermCheckSetup(const Registry& registry, const Mesh& mesh);
  // The set-up problem of `term` (default parameters) and its providers, or null with
  // `why` if a term rejects the mesh (InputError). Throws RecipeError if a required
  // block has no provider.
  std::unique_ptr<Problem> problem_for(const std::string& term, std::string& why) const;

 private:
  const Registry& registry_;
  const Mesh& mesh_;
  std::map<std::string, std::string> providers_;  // block name -> term that creates it
};

}  // namespace kappa
