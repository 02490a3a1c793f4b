// The resolved recipe of every shipped surface class, against the recorded set in
// tests/plugins/data/resolved_classes.json: sharing recipe code between plugins, or
// building classes on base classes, must not change what a class runs. A deliberate
// change of a class updates the file (the test writes the new set to the build folder).
#include <doctest/doctest.h>

#include <kappa/testing/plugins.h>

#include <fstream>

using namespace kappa;
using nlohmann::json;

TEST_CASE("every shipped class resolves to its recorded recipe") {
  const auto& reg = test::plugins().registry;
  json resolved = json::object();
  for (const auto& name : reg.class_names())
    resolved[name] = resolve_recipe({{"mesh", "input.obj"}, {"class", name}}, reg);
  std::ifstream in(std::string(KAPPA_SOURCE_DIR) + "/tests/plugins/data/resolved_classes.json");
  const json recorded = json::parse(in, nullptr, false);
  const std::string written = std::string(KAPPA_BINARY_DIR) + "/resolved_classes.json";
  std::ofstream(written) << resolved.dump(2) << "\n";
  INFO("the resolved set is written to " << written);
  REQUIRE(recorded.is_object());
  for (auto it = recorded.begin(); it != recorded.end(); ++it) {
    CAPTURE(it.key());
    REQUIRE(resolved.contains(it.key()));
    CHECK(resolved[it.key()].dump(2) == it.value().dump(2));
  }
  CHECK(resolved.size() == recorded.size());
}

TEST_CASE("a class built on a class: drop, replace, reweight, terms, merged keys") {
  Registry reg;
  reg.add_class({"root", "", json::parse(R"({
    "terms": [{"term": "a", "weight": 2}, {"term": "b", "weight": {"from": 1, "to": 2, "iterations": 3}},
              {"term": "c", "params": {"x": 1}}, {"term": "d"}],
    "stop": {"max_iterations": 10, "fold_angle": 120}, "estimate": {"quantity": "K"}})"), {}});
  reg.add_class({"child", "", json::parse(R"({
    "base": "root", "drop": ["a"], "replace": {"b": {"term": "e"}}, "reweight": {"d": 0.5},
    "terms": [{"term": "c", "params": {"y": 2}}, {"term": "f", "weight": 3}],
    "stop": {"max_iterations": 20, "fold_angle": null}, "estimate": null})"), {}});
  reg.add_class({"grandchild", "", json::parse(R"({"base": "child", "replace": {"e": {"term": "g", "weight": 4}}})"), {}});
  const json c = reg.class_recipe("child");
  CHECK(c == json::parse(R"({
    "terms": [{"term": "e", "weight": {"from": 1, "to": 2, "iterations": 3}}, {"term": "c", "params": {"x": 1, "y": 2}},
              {"term": "d", "weight": 0.5}, {"term": "f", "weight": 3}],
    "stop": {"max_iterations": 20}})"));
  CHECK(reg.class_recipe("grandchild")["terms"][0] == json::parse(R"({"term": "g", "weight": 4})"));
  CHECK(reg.class_recipe("root") == *reg.find_class("root")->recipe);
}

TEST_CASE("class bases: a missing base names both classes; cycles and unknown terms are errors") {
  Registry reg;
  reg.begin_plugin("p");
  reg.add_class({"orphan", "", json{{"base", "nowhere"}}, {}});
  reg.add_class({"x", "", json{{"base", "y"}}, {}});
  reg.add_class({"y", "", json{{"base", "x"}}, {}});
  reg.add_class({"root", "", json{{"terms", {{{"term", "a"}}}}}, {}});
  reg.add_class({"bad_drop", "", json{{"base", "root"}, {"drop", {"zz"}}}, {}});
  reg.commit_plugin();
  CHECK_THROWS_WITH_AS(reg.class_recipe("orphan"),
                       "class 'orphan' (plugin 'p') builds on class 'nowhere', which no loaded plugin registers",
                       RecipeError);
  CHECK_THROWS_WITH_AS(reg.class_recipe("x"), "class 'x' builds on itself: x -> y -> x", RecipeError);
  CHECK_THROWS_WITH_AS(reg.class_recipe("bad_drop"),
                       "class 'bad_drop' (built on 'root'): 'drop' names term 'zz', which class 'root' does not have",
                       RecipeError);
  CHECK_THROWS_WITH_AS(resolve_recipe({{"mesh", "m.obj"}, {"class", "orphan"}}, reg),
                       doctest::Contains("builds on class 'nowhere'"), RecipeError);
}

TEST_CASE("a base may be registered after the class built on it") {
  Registry reg;
  reg.add_class({"late-child", "", json{{"base", "late-root"}, {"stop", {{"max_iterations", 5}}}}, {}});
  reg.add_class({"late-root", "", json{{"terms", json::array()}, {"stop", {{"max_iterations", 1}, {"step_tol", 1e-9}}}}, {}});
  CHECK(reg.class_recipe("late-child")["stop"] == json{{"max_iterations", 5}, {"step_tol", 1e-9}});
}
