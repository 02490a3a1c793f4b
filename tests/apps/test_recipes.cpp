// Every recipe in docs/recipes/ runs: a smoke test with the iterations capped at 3 and
// the outputs redirected into a temporary folder.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "cli.h"

#include <filesystem>
#include <fstream>

using test_dir = kappa::test::TempDir;

TEST_CASE("every recipe in docs/recipes runs (3 iterations)") {
  const std::filesystem::path folder = std::filesystem::path(KAPPA_SOURCE_DIR) / "docs" / "recipes";
  REQUIRE(std::filesystem::is_directory(folder));
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (entry.path().extension() != ".json") continue;
    CAPTURE(entry.path().string());
    ++count;
    nlohmann::json recipe = nlohmann::json::parse(kappa::test::read_text(entry.path()));
    recipe["stop"]["max_iterations"] = 3;
    // Three iterations are this test's budget, not the recipe's: the thesis classes ramp
    // their weights and need their full budget to improve their target (docs/recipes.md,
    // "When a run does not converge"), so the check is off here.
    recipe["stop"]["require_improvement"] = false;
    // A mesh file is relative to the recipe's folder (e.g. ../shared/data beside the
    // repository); the copy runs elsewhere, so make it absolute, and skip when absent.
    if (recipe["mesh"].is_string()) recipe["mesh"] = {{"file", recipe["mesh"]}};
    if (recipe["mesh"].contains("file")) {
      const auto file = (folder / recipe["mesh"]["file"].get<std::string>()).lexically_normal();
      if (!std::filesystem::exists(file)) {
        MESSAGE("skipped " << entry.path().filename().string() << ": " << file.string() << " is absent");
        continue;
      }
      recipe["mesh"]["file"] = file.string();
    }
    test_dir d;
    std::ofstream(d / "recipe.json") << recipe.dump(2);
    const auto r = kappa::test::kappa("run recipe.json", d);
    CAPTURE(r.err);
    CHECK(r.status == 0);
    if (recipe.contains("output"))
      for (const auto& [key, path] : recipe["output"].items())
        if (key != "report") CHECK(std::filesystem::exists(d / path.get<std::string>()));
  }
  CHECK(count >= 5);
}
