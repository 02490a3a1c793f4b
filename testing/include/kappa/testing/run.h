#pragma once
// Test kit (kappa::testing): runs a surface class of the test plugins (plugins.h) on a
// mesh and returns the result, for tests of a class against a known answer.
#include <kappa/curvature.h>
#include <kappa/optimizer.h>
#include <kappa/recipe.h>
#include <kappa/testing/plugins.h>

#include <string>
#include <utility>
#include <vector>

namespace kappa::test {

struct ClassRun {
  Job job;                      // resolved recipe, problem (its mesh: job.problem->mesh()), options
  RunReport report;             // energies, iterations, termination
  std::vector<Vec3> positions;  // the result in model units
  // The run's target estimate (Job::estimate: the class's own quantity if it declares
  // one) before and after, in model units, as `kappa optimize` reports it.
  TargetEstimate estimate_initial, estimate_result;
};

// Class `cls` on `mesh` with the class parameters `params` (as --param sets them) and
// `recipe` keys merged into the class (e.g. {"stop": {"max_iterations": 20}}).
inline ClassRun run_class(const std::string& cls, Mesh mesh, const nlohmann::json& params = nlohmann::json::object(),
                          const nlohmann::json& recipe = nlohmann::json::object()) {
  nlohmann::json r = recipe.is_object() ? recipe : nlohmann::json::object();
  r["class"] = cls;
  if (!params.empty()) r["params"] = params;
  ClassRun out{make_job(r, plugins().registry, std::move(mesh), "test mesh"), {}, {}, {}, {}};
  Problem& p = *out.job.problem;
  out.estimate_initial = curvature_target_estimate(p.mesh(), p.model_positions(), out.job.estimate);
  out.report = optimize(p, out.job.options);
  out.positions = p.model_positions();
  out.estimate_result = curvature_target_estimate(p.mesh(), out.positions, out.job.estimate);
  return out;
}

}  // namespace kappa::test
