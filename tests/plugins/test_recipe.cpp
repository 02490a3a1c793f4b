// Recipe resolution: errors name the key and list the valid choices.
#include <doctest/doctest.h>

#include <kappa/testing/plugins.h>

using namespace kappa;
using nlohmann::json;

namespace {
std::string error_of(const json& r) {
  try {
    resolve_recipe(r, test::plugins().registry);
  } catch (const RecipeError& e) {
    return e.what();
  }
  return "";
}
const json kMesh = {{"generate", "cylinder"}};
}  // namespace

TEST_CASE("recipe errors name the key and list the valid choices") {
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"stopp", 1}}).find("'stopp'") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"stopp", 1}}).find("stop") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "nope"}}).find("minimal-curvature, minimal-thesis, minimal-trace") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"terms", {{{"term", "nope"}}}}}).find("face_normals") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"stop", {{"max_iterations", "many"}}}})
            .find("'stop.max_iterations' must be an integer") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"terms", {{{"term", "fixed_boundary"}, {"params", {{"mode", 3}}}}}}})
            .find("parameter 'mode' must be a string") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"params", {{"zzz", 1}}}}).find("'zzz'") != std::string::npos);
  CHECK(error_of({{"class", "minimal"}}).find("no 'mesh'") != std::string::npos);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"solver", {{"name", "lu"}}}}).find("cholmod") != std::string::npos);
}

TEST_CASE("recipe terms override the class's by name, add new ones, and can be disabled") {
  const json r = resolve_recipe({{"mesh", kMesh},
                                 {"class", "minimal"},
                                 {"terms", {{{"term", "fairness_laplacian"}, {"enabled", false}},
                                            {{"term", "fairness_tangential"}, {"weight", 0.01}},
                                            {{"term", "fixed_boundary"}, {"params", {{"mode", "weight"}}}}}}},
                                test::plugins().registry);
  std::vector<std::string> names;
  for (const auto& t : r["terms"]) names.push_back(t["term"]);
  CHECK(std::find(names.begin(), names.end(), "fairness_laplacian") == names.end());
  CHECK(names.back() == "fairness_tangential");
  CHECK(r["terms"][0]["params"]["mode"] == "weight");
  CHECK(r["terms"][0]["params"]["strength"] == 100.0);  // default filled in
}

TEST_CASE("the default cg tolerance depends on the solver: 1e-10 for cg, 1e-4 for pcg; a given one is kept") {
  const auto tolerance = [](const json& solver) {
    return resolve_recipe({{"mesh", kMesh}, {"class", "minimal"}, {"solver", solver}}, test::plugins().registry)["solver"]
                         ["cg_tolerance"]
                             .get<double>();
  };
  CHECK(tolerance({{"name", "cg"}}) == 1e-10);
  CHECK(tolerance({{"name", "cholmod"}}) == 1e-10);
  CHECK(tolerance({{"name", "pcg"}}) == 1e-4);
  CHECK(tolerance({{"name", "pcg"}, {"cg_tolerance", 1e-6}}) == 1e-6);
  CHECK(error_of({{"mesh", kMesh}, {"class", "minimal"}, {"solver", {{"name", "pcg"}, {"cg_tolerance", "tight"}}}})
            .find("cg_tolerance") != std::string::npos);
}

TEST_CASE("each class reports the estimate of its own target (SurfaceClassInfo::estimate or its recipe)") {
  // Unit sphere, outward normals: k1 = k2 = 1, so H^2 = 1, k1^2 + k2^2 = 2, |k1| + |k2| = 2,
  // (k1 - k2)^2 / 4 = 0; the paraboloid estimate is within a few percent on 642 vertices.
  const json sphere = {{"generate", "sphere"}, {"radius", 1.0}, {"subdivisions", 3}};
  struct Expected {
    const char* cls;
    const char* quantity;
    const char* source;
    double value;
  };
  for (const Expected& e : {Expected{"willmore", "H^2", "class", 1.0}, Expected{"total-curvature", "k1^2+k2^2", "class", 2.0},
                            Expected{"total-curvature-thesis", "k1^2+k2^2", "class", 2.0},
                            Expected{"total-absolute-curvature-shape-operator", "abs", "recipe", 2.0},
                            Expected{"willmore-thesis", "willmore", "recipe", 0.0}, Expected{"minimal", "H", "recipe", 1.0}}) {
    CAPTURE(e.cls);
    const Job job = test::job({{"mesh", sphere}, {"class", e.cls}});
    CHECK(job.estimate.name == e.quantity);
    CHECK(job.estimate_source == e.source);
    const auto estimate = curvature_target_estimate(job.problem->mesh(), job.problem->model_positions(),
                                                    job.estimate, job.estimate_options);
    CHECK(estimate.value == doctest::Approx(e.value).epsilon(0.03));
  }
  // Below the jet's range the estimate is the shape operator, except for the recipes that
  // optimise it (the shape_operator term): there it would only repeat the run's own rows.
  const json coarse = {{"generate", "sphere"}, {"radius", 1.0}, {"subdivisions", 2}};  // 162 vertices
  for (const auto& [cls, method] : {std::pair<std::string, std::string>{"minimal-curvature", "the osculating paraboloid (one-ring)"},
                                    {"willmore-thesis", "the osculating paraboloid (one-ring)"},
                                    {"willmore", "the shape operator (cubic calibration)"}}) {
    CAPTURE(cls);
    const Job job = test::job({{"mesh", coarse}, {"class", cls}});
    CHECK(job.estimate_options.shape_operator == (cls == "willmore"));
    CHECK(curvature_target_estimate(job.problem->mesh(), job.problem->model_positions(), job.estimate,
                                    job.estimate_options)
              .method == method);
  }
  // A recipe's own "estimate" wins over the class's.
  const Job job = test::job({{"mesh", sphere}, {"class", "willmore"}, {"estimate", {{"quantity", "K"}}}});
  CHECK(job.estimate.name == "K");
  CHECK(job.estimate_source == "recipe");
}

TEST_CASE("a class's estimate receives its number parameters as the run uses them") {
  // cmc declares H; its recipe estimate is "H-c" with the parameter taken from the terms.
  const Job job = test::job({{"mesh", kMesh}, {"class", "cmc"}, {"params", {{"H", 0.25}}}});
  CHECK(job.estimate.name == "H-c");
  CHECK(job.estimate.parameter == 0.25);
  CHECK(job.estimate_params.at("H") == 0.25);
  CHECK(job.estimate_params.at("volume") == 0.0);
}
