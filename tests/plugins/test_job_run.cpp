// execute_job and job_history_json (kappa/recipe.h): one run shared by the CLI and the
// Python module; make_job on a mesh given by the caller; estimate_curvatures by name.
#include <doctest/doctest.h>

#include <kappa/curvature.h>
#include <kappa/generate.h>

#include <kappa/testing/plugins.h>

using namespace kappa;
using nlohmann::json;

namespace {
const json kCylinder = {{"generate", "cylinder"}, {"segments", 12}, {"rings", 5}};
}

TEST_CASE("make_job on a given mesh runs as the recipe's own mesh does") {
  Job from_recipe = test::job({{"mesh", kCylinder}, {"class", "minimal"}});
  GeneratedMesh g = generate(shape_spec_from_json(kCylinder));
  Job given = make_job({{"class", "minimal"}}, test::plugins().registry, Mesh::build(std::move(g.soup)), "arrays");
  CHECK(given.recipe["mesh"] == "arrays");
  CHECK(given.mesh_source == "arrays");
  const JobRun a = execute_job(from_recipe, true);
  const JobRun b = execute_job(given, false);
  REQUIRE(a.defect == RunDefect::none);
  CHECK(a.defect_message.empty());
  CHECK(a.report.converged);
  CHECK(a.fields.has_value());
  CHECK_FALSE(b.fields.has_value());
  REQUIRE(a.positions.size() == b.positions.size());
  for (size_t v = 0; v < a.positions.size(); ++v) CHECK((a.positions[v] - b.positions[v]).norm() <= 1e-12);
  // The estimate: |H| of the paraboloid, far lower on the result than on the cylinder (H = 1/2).
  CHECK(a.estimate.quantity == "H");
  CHECK(a.estimate.initial == doctest::Approx(0.5).epsilon(0.05));
  CHECK(a.estimate.result < 0.2 * a.estimate.initial);
  const json h = job_history_json(from_recipe, a);
  CHECK(h["paraboloid"]["result"] == a.estimate.result);
  CHECK(h["paraboloid"]["method"] == a.estimate.method);
  CHECK(h["recipe"]["class"] == "minimal");
  CHECK(h["iterations"].size() == a.report.iterations.size());
  CHECK(job_history_json(given, b)["mesh_source"] == "arrays");
}

TEST_CASE("execute_job names a run that accepted no step") {
  // Under scheduled damping a reject_factor of zero rejects every step (as the CLI's exit 7
  // test in tests/apps/test_cli_run_status.cpp): the result would be the input.
  json mesh = kCylinder;
  mesh["perturb"] = 0.05;
  Job job = test::job({{"mesh", mesh},
                       {"class", "minimal"},
                       {"solver", {{"damping", "schedule"}}},
                       {"stop", {{"reject_factor", 0}, {"max_retries", 1}}}});
  const JobRun run = execute_job(job, false);
  CHECK(run.defect == RunDefect::no_progress);
  CHECK(run.defect_message.find("no step improved the input") == 0);
}

TEST_CASE("estimate_curvatures: the methods of kappa curvature by name, as fields") {
  GeneratedMesh g = generate(shape_spec_from_json({{"generate", "sphere"}, {"radius", 2.0}}));
  const Mesh mesh = Mesh::build(std::move(g.soup));
  Fields fields;
  const auto both = estimate_curvatures(mesh, mesh.positions(), {}, fields);
  REQUIRE(both.size() == 2);
  CHECK(both[0].has_calibration_stats);
  REQUIRE(fields.find_vertex("H") != nullptr);
  REQUIRE(fields.find_vertex("paraboloid_H") != nullptr);
  CHECK(fields.find_vertex("H")->values[0] == doctest::Approx(0.5).epsilon(0.02));
  CHECK(fields.find_vertex("paraboloid_K")->values[0] == doctest::Approx(0.25).epsilon(0.05));
  Fields cotan;
  CurvatureRequest r;
  r.method = "cotan";
  const auto h = estimate_curvatures(mesh, mesh.positions(), r, cotan);
  CHECK(h[0].curvatures.empty());
  CHECK(cotan.vertex.size() == 2);
  r.method = "nope";
  CHECK_THROWS_WITH_AS(estimate_curvatures(mesh, mesh.positions(), r, cotan),
                       doctest::Contains("unknown method 'nope'"), InputError);
  r.method = "shape-operator";
  r.radius = 1.0;
  CHECK_THROWS_WITH_AS(estimate_curvatures(mesh, mesh.positions(), r, cotan),
                       doctest::Contains("--radius is for --method jet"), InputError);
}

TEST_CASE("execute_job: a run that does not converge must improve its target") {
  // Two iterations of minimal on the cylinder: not converged, |H| lower (the default target).
  Job h = test::job({{"mesh", kCylinder}, {"class", "minimal"}, {"stop", {{"max_iterations", 2}}}});
  const JobRun a = execute_job(h, false);
  REQUIRE_FALSE(a.report.converged);
  CHECK(a.defect == RunDefect::none);
  CHECK(a.target.source == "estimate");
  CHECK(a.target.name == "H");
  CHECK(a.target.statistic == "area-weighted mean");
  CHECK(a.target.initial == a.estimate.initial_area_weighted);
  CHECK(a.target.result == a.estimate.result_area_weighted);
  // On the cylinder's uniform cells the weighted mean is the plain one, nearly.
  CHECK(a.estimate.initial_area_weighted == doctest::Approx(a.estimate.initial).epsilon(0.02));
  CHECK(a.target.improved);
  // The unit cylinder's |H| is 1/2 at most vertices; two area steps lower it.
  CHECK(a.estimate.initial_median == doctest::Approx(0.5).epsilon(0.03));
  CHECK(a.estimate.result_median < a.estimate.initial_median);
  CHECK_FALSE(a.estimate.worse());
  const json hist = job_history_json(h, a);
  CHECK(hist["target_check"]["improved"] == true);
  CHECK(hist["target_check"]["source"] == "estimate");
  CHECK(hist["paraboloid"]["initial_median"] == a.estimate.initial_median);
  CHECK(hist["paraboloid"]["result_median"] == a.estimate.result_median);
  CHECK(hist["paraboloid"]["worse"] == false);

  // The same run measured by |K|: the cylinder's is about zero, the catenoid it heads
  // for has K < 0, so the target got worse: no result.
  Job k = test::job({{"mesh", kCylinder},
                     {"class", "minimal"},
                     {"estimate", {{"quantity", "K"}}},
                     {"stop", {{"max_iterations", 2}}}});
  const JobRun b = execute_job(k, false);
  CHECK(b.defect == RunDefect::no_improvement);
  CHECK_FALSE(b.target.improved);
  CHECK(b.target.result >= b.target.initial);
  CHECK(b.defect_message.find("not converged: iteration limit 2 reached") == 0);
  CHECK(b.defect_message.find("the target did not improve: K estimated by") != std::string::npos);
  // Converged runs are not checked; the same |K| recipe with its full budget converges.
  Job full = test::job({{"mesh", kCylinder}, {"class", "minimal"}, {"estimate", {{"quantity", "K"}}}});
  const JobRun c = execute_job(full, false);
  CHECK(c.report.converged);
  CHECK(c.defect == RunDefect::none);
  CHECK_FALSE(c.target.improved);
  // ... and it is flagged: the catenoid's |K| is above the cylinder's in the median and the
  // area-weighted mean (the summary's warning, the history's paraboloid.worse).
  CHECK(c.estimate.result_median > 1.01 * c.estimate.initial_median);
  CHECK(c.estimate.worse());
  CHECK(job_history_json(full, c)["paraboloid"]["worse"] == true);
  CHECK(b.defect_message.find("; the median ") != std::string::npos);
}

TEST_CASE("execute_job: the stop metrics are the target where the recipe has them") {
  // planar converges on planarity_max; one iteration on the perturbed saddle lowers it.
  const json saddle = {{"generate", "saddle"}, {"n", 9}, {"quad", true}, {"perturb", 0.05}, {"seed", 2}};
  Job p = test::job({{"mesh", saddle}, {"class", "planar"}, {"stop", {{"max_iterations", 1}}}});
  const JobRun r = execute_job(p, false);
  REQUIRE_FALSE(r.report.converged);
  CHECK(r.defect == RunDefect::none);
  CHECK(r.target.source == "metric");
  CHECK(r.target.name == "planarity_max");
  CHECK(r.target.result < r.target.initial);
  CHECK(r.target.improved);
}

TEST_CASE("RunEstimate::worse: both statistics up by more than 1%, and not within 1% of a target c") {
  RunEstimate e;
  e.initial_median = 2.5e-4;
  e.result_median = 1.6e-3;
  e.initial_area_weighted = 2.8e-4;
  e.result_area_weighted = 1.9e-3;
  CHECK(e.worse());  // no target: any rise of both counts
  e.parameter = 1.0;
  CHECK_FALSE(e.worse());  // |K - 1| of 1.6e-3: within 1% of c = 1
  e.result_median = 0.02;
  CHECK(e.worse());
  e.result_area_weighted = 2.8e-4;  // the area-weighted mean did not rise
  CHECK_FALSE(e.worse());
  e.result_area_weighted = 1.9e-3;
  e.initial_median = NAN;  // nothing to compare
  CHECK_FALSE(e.worse());
}
