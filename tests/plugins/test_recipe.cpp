// Recipe resolution: errors name the key and list the valid choices.
#include <doctest/doctest.h>

#include "test_plugins.h"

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
