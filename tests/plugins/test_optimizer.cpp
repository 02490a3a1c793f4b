// Optimizer options that need real terms: the linear model behind adaptive damping, the
// adaptive damping itself and stopping on metric tolerances.
#include <doctest/doctest.h>

#include <kappa/optimizer.h>

#include <kappa/testing/plugins.h>

#include <cmath>
#include <random>

using namespace kappa;
using nlohmann::json;

namespace {

// A perturbed quad saddle under the planar class with constant weights, so that energies
// of different iterations are comparable.
json planar_saddle(const json& solver) {
  return {{"mesh", {{"generate", "saddle"}, {"quad", true}, {"perturb", 0.002}, {"seed", 4}}},
          {"class", "planar"},
          {"terms", {{{"term", "closeness_reference"}, {"weight", 0.01}},
                     {{"term", "fairness_polyline"}, {"weight", 1e-4}},
                     {{"term", "fairness_laplacian"}, {"weight", 1e-5}}}},
          {"solver", solver},
          {"stop", {{"max_iterations", 12}, {"metrics", json::object()}}}};
}

double total(const std::vector<double>& sums) {
  double e = 0;
  for (double s : sums) e += s;
  return e;
}

}  // namespace

TEST_CASE("the predicted energies are the linear model: exact at dx = 0, second-order accurate") {
  Job job = test::job(planar_saddle({{"eps", 1e-3}}));
  Problem& p = *job.problem;
  p.refresh(0);
  p.evaluate(0);
  std::vector<double> sums, predicted;
  p.term_sums(sums);
  std::vector<double> dx(p.num_free(), 0.0);
  p.predicted_term_sums(dx, predicted);
  REQUIRE(predicted.size() == sums.size());
  for (size_t t = 0; t < sums.size(); ++t) CHECK(predicted[t] == doctest::Approx(sums[t]).epsilon(1e-14));

  // Along a random direction the model error of the face-normal rows shrinks like h^2
  // (they are bilinear), so halving h divides it by about 4.
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  std::vector<double> dir(p.num_free());
  for (double& d : dir) d = n01(rng);
  const std::vector<double> x0 = p.x();
  auto model_error = [&](double h) {
    std::vector<double> step(dir.size());
    for (size_t k = 0; k < dir.size(); ++k) step[k] = h * dir[k];
    p.predicted_term_sums(step, predicted);
    p.apply_step(step);
    p.evaluate(0);  // per-iteration constants kept: the model is of these rows
    std::vector<double> actual;
    p.term_sums(actual);
    p.x() = x0;
    p.evaluate(0);
    return std::abs(total(actual) - total(predicted));
  };
  const double e1 = model_error(1e-3), e2 = model_error(5e-4);
  MESSAGE("model error " << e1 << " at h = 1e-3, " << e2 << " at h = 5e-4");
  CHECK(e1 > 0);
  CHECK(e2 < 0.35 * e1);
}

TEST_CASE("adaptive damping: every step lowers the energy, eps stays at or above the schedule, the gain is recorded") {
  Job job = test::job(planar_saddle({{"eps", 1e-3}, {"damping", "adaptive"}}));
  REQUIRE(job.options.adaptive_damping);
  const RunReport r = optimize(*job.problem, job.options);
  REQUIRE(!r.iterations.empty());
  double previous = r.initial.total;
  for (const auto& it : r.iterations) {
    CHECK(it.energy.total <= previous);
    CHECK(it.eps >= 1e-3);
    CHECK(std::isfinite(it.gain));
    previous = it.energy.total;
  }
  CHECK(history_json(r, job.problem->mesh())["iterations"][0].contains("gain"));
  CHECK(r.iterations.back().energy.total < 0.01 * r.initial.total);

  // Without it, the history has no gain and the step is not required to lower the energy.
  Job plain = test::job(planar_saddle({{"eps", 1e-3}, {"damping", "schedule"}}));
  const RunReport rp = optimize(*plain.problem, plain.options);
  CHECK(!history_json(rp, plain.problem->mesh())["iterations"][0].contains("gain"));
}

TEST_CASE("stop.metrics: converged when the metrics reach their tolerances, on the input too") {
  json r = planar_saddle({{"eps", 1e-3}, {"damping", "adaptive"}});
  r["stop"]["max_iterations"] = 30;
  r["stop"]["metrics"] = {{"planarity_max", 1e-4}};
  Job job = test::job(r);
  const RunReport run = optimize(*job.problem, job.options);
  CHECK(run.converged);
  CHECK(run.reason.find("planarity_max") != std::string::npos);
  CHECK(run.iterations.size() < 30);

  // A mesh that already meets them is not touched.
  r["stop"]["metrics"] = {{"planarity_max", 1.0}};
  Job met = test::job(r);
  const auto before = met.problem->x();
  const RunReport none = optimize(*met.problem, met.options);
  CHECK(none.converged);
  CHECK(none.iterations.empty());
  CHECK(none.reason.find("already meets") != std::string::npos);
  CHECK(met.problem->x() == before);

  // A metric no term reports is an error naming it and the reported ones.
  r["stop"]["metrics"] = {{"planarity", 1e-4}};
  Job bad = test::job(r);
  try {
    optimize(*bad.problem, bad.options);
    FAIL("expected a RecipeError");
  } catch (const RecipeError& e) {
    CHECK(std::string(e.what()).find("'planarity'") != std::string::npos);
    CHECK(std::string(e.what()).find("planarity_max") != std::string::npos);
  }
  CHECK_THROWS_AS(test::job({{"mesh", {{"generate", "saddle"}}}, {"class", "planar"},
                             {"stop", {{"metrics", {{"planarity_max", "small"}}}}}}),
                  RecipeError);
  CHECK_THROWS_AS(test::job({{"mesh", {{"generate", "saddle"}}}, {"class", "planar"},
                             {"solver", {{"damping", "trust"}}}}),
                  RecipeError);
}

TEST_CASE("variable projection: face normals become the exact minimisers of their rows, only where no other term reads them") {
  Job job = test::job(planar_saddle({{"eps", 1e-3}}));
  Problem& p = *job.problem;
  const auto& terms = p.terms();
  const auto normals = std::find_if(terms.begin(), terms.end(), [](const auto& t) { return t.name == "face_normals"; });
  REQUIRE(normals != terms.end());
  const size_t ti = static_cast<size_t>(normals - terms.begin());
  CHECK(p.projecting_terms()[ti]);

  // Move the vertices (faces less planar) and the normals off their minimisers.
  std::mt19937 rng(3);
  std::normal_distribution<double> n01;
  for (double& x : p.x()) x += 0.05 * n01(rng);
  p.refresh(0);
  p.evaluate(0);
  std::vector<double> before, after;
  p.term_sums(before);
  REQUIRE(p.project(0));
  p.refresh(0);
  p.evaluate(0);
  p.term_sums(after);
  MESSAGE("face_normals rows " << before[ti] << " -> " << after[ti]);
  CHECK(after[ti] < 0.5 * before[ti]);
  CHECK(after[ti] > 0);  // the faces are not planar: the minimum is not zero
  for (size_t t = 0; t < terms.size(); ++t)
    if (t != ti) CHECK(after[t] == doctest::Approx(before[t]).epsilon(1e-12));  // nothing else moved

  // At the minimiser the gradient of the term's energy in the normals vanishes: for every
  // face, sum over its rows of r * dr/dn = 0.
  const auto& r = p.residuals();
  const auto& g = p.gradients();
  const auto& start = p.row_start();
  const auto& support = p.row_support();
  const int offset = p.variables().block(p.variables().find("face_normal")).offset;
  std::vector<double> grad(p.x().size(), 0.0);
  for (int row = normals->first_row; row < normals->first_row + normals->row_count; ++row)
    for (auto q = start[row]; q < start[row + 1]; ++q) grad[support[q]] += r[row] * g[q];
  double worst = 0, scale = 0;
  for (size_t i = offset; i < static_cast<size_t>(offset + 3 * p.mesh().num_faces()); ++i) worst = std::max(worst, std::abs(grad[i]));
  for (int row = normals->first_row; row < normals->first_row + normals->row_count; ++row)
    scale = std::max(scale, std::abs(r[row]));
  MESSAGE("largest normal gradient " << worst << " (largest residual " << scale << ")");
  CHECK(worst < 1e-10 * std::max(1.0, scale));

  // Where another term reads the normals (the edge form of total absolute curvature), they
  // are not projected.
  Job tac = test::job({{"mesh", {{"generate", "cylinder"}, {"segments", 12}, {"rings", 5}}},
                       {"class", "total-absolute-curvature"}});
  for (size_t t = 0; t < tac.problem->terms().size(); ++t)
    if (tac.problem->terms()[t].name == "face_normals") CHECK(!tac.problem->projecting_terms()[t]);
}

TEST_CASE("adaptive damping rejects a step that collapses a face and retries with more damping") {
  json r = planar_saddle({{"eps", 1e-4}, {"damping", "adaptive"}});
  r["mesh"]["perturb"] = 0.2;
  r["stop"]["max_iterations"] = 6;
  r["stop"]["min_area_ratio"] = 0.5;
  Job job = test::job(r);
  // The limit is the smaller of stop.min_area_ratio and a tenth of the input's own ratio.
  const auto& area = job.problem->geometry().face_area;
  double lo = INFINITY, sum = 0;
  for (double a : area) lo = std::min(lo, a), sum += a;
  const double limit = std::min(0.5, 0.1 * lo / (sum / area.size()));
  const RunReport run = optimize(*job.problem, job.options);
  int retries = 0;
  for (const auto& it : run.iterations) {
    retries += it.retries;
    CHECK(it.min_area_ratio >= limit);  // no accepted step went below it
  }
  MESSAGE(run.iterations.size() << " iterations, " << retries << " retries, limit " << limit << ": " << run.reason);
  CHECK(retries > 0);
  if (!run.converged && run.iterations.size() < 6) CHECK(run.termination == Termination::degenerate);

  // Under the plain schedule the same mesh is not protected: a step may collapse a face,
  // and the run stops there.
  r["solver"]["damping"] = "schedule";
  Job plain = test::job(r);
  const RunReport rp = optimize(*plain.problem, plain.options);
  MESSAGE("schedule: " << rp.iterations.size() << " iterations: " << rp.reason);
  CHECK(rp.termination == Termination::degenerate);
  CHECK(rp.reason.find("degenerating") != std::string::npos);  // and the words say so
}

TEST_CASE("an indefinite exact model is retried after 1, 2, 4, ... convexified iterations, not every iteration") {
  // The area alone under full motion: its exact Hessian has negative tangential curvature at
  // every iterate, so each exact factorisation fails and the step is the modified Newton one.
  const json r = {{"mesh", {{"generate", "cylinder"}, {"segments", 16}, {"rings", 9}, {"perturb", 0.05}, {"seed", 3}}},
                  {"terms", {{{"term", "fixed_boundary"}}, {{"term", "area"}, {"weight", 1}}}},
                  {"solver", {{"eps", 1e-6}, {"damping", "adaptive"}, {"motion", "full"}}},
                  {"stop", {{"max_iterations", 12}, {"energy_rtol", 1e-14}, {"step_tol", 0}}}};
  Job job = test::job(r);
  const RunReport run = optimize(*job.problem, job.options);
  REQUIRE(run.iterations.size() == 12);
  std::vector<int> tried;  // iterations whose exact model was factorised (and failed)
  for (const auto& it : run.iterations) {
    CHECK(it.convex);  // every step came from the convexified model
    CHECK(it.rejected_indefinite <= 1);
    if (it.rejected_indefinite > 0) tried.push_back(it.iteration);
    if (it.iteration > 1) CHECK(it.energy.total < run.iterations[it.iteration - 2].energy.total);
  }
  CHECK(tried == std::vector<int>{1, 3, 6, 11});
  CHECK(run.rejected_indefinite == 4);
  CHECK(run.solver.factorize_count == 12 + 4);
}

TEST_CASE("schedule_offset: a continued run reads its schedules that many iterations on") {
  const json eps = {{"piecewise", {{0, 1e-3}, {50, 0.5}}}};
  for (const int offset : {0, 49, 50, 60}) {
    CAPTURE(offset);
    Job job = test::job(planar_saddle({{"eps", eps}, {"damping", "schedule"}}));
    job.options.max_iterations = 2;
    job.options.schedule_offset = offset;
    const RunReport r = optimize(*job.problem, job.options);
    REQUIRE(r.iterations.size() == 2);
    CHECK(r.iterations[0].iteration == 1);  // the loop's own numbering is kept
    CHECK(r.iterations[0].eps == doctest::Approx(offset >= 50 ? 0.5 : 1e-3));
    CHECK(r.iterations[1].eps == doctest::Approx(offset + 1 >= 50 ? 0.5 : 1e-3));
  }
  OptimizerOptions bad;
  bad.schedule_offset = -1;
  std::string why;
  CHECK_FALSE(bad.is_valid(&why));
  CHECK(why.find("schedule_offset") != std::string::npos);
}
