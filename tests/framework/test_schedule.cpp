#include <doctest/doctest.h>

#include <kappa/error.h>
#include <kappa/schedule.h>

#include <nlohmann/json.hpp>

using kappa::Schedule;

TEST_CASE("schedules: constant, log and linear ramps, piecewise") {
  CHECK(Schedule(0.5).at(0) == 0.5);
  CHECK(Schedule(0.5).settled(0));
  const auto log = Schedule::from_json(nlohmann::json::parse(R"({"from": 1e-5, "to": 1e-1, "iterations": 4})"), "w");
  CHECK(log.at(0) == doctest::Approx(1e-5));
  CHECK(log.at(1) == doctest::Approx(1e-4));
  CHECK(log.at(2) == doctest::Approx(1e-3));
  CHECK(log.at(4) == doctest::Approx(1e-1));
  CHECK(log.at(100) == doctest::Approx(1e-1));
  CHECK(!log.settled(3));
  CHECK(log.settled(4));
  const auto lin = Schedule::from_json(
      nlohmann::json::parse(R"({"from": 1, "to": 3, "iterations": 4, "ramp": "linear", "start": 2})"), "w");
  CHECK(lin.at(0) == 1);
  CHECK(lin.at(2) == 1);
  CHECK(lin.at(4) == doctest::Approx(2));
  CHECK(lin.at(6) == 3);
  const auto pw = Schedule::from_json(nlohmann::json::parse(R"({"piecewise": [[0, 1e-3], [10, 1e-5]]})"), "w");
  CHECK(pw.at(9) == 1e-3);
  CHECK(pw.at(10) == 1e-5);
  CHECK(!pw.settled(9));
  CHECK(pw.settled(10));
  CHECK(Schedule::from_json(pw.to_json(), "w").at(10) == 1e-5);
}

TEST_CASE("schedules: malformed input names the key") {
  using nlohmann::json;
  CHECK_THROWS_WITH_AS(Schedule::from_json(json::parse(R"({"from": 1, "to": 2})"), "terms.x.weight"),
                       doctest::Contains("'terms.x.weight' is missing 'iterations'"), kappa::RecipeError);
  CHECK_THROWS_WITH_AS(Schedule::from_json(json::parse(R"({"from": 1, "to": 2, "iterations": 3, "rmap": 1})"), "w"),
                       doctest::Contains("w.rmap"), kappa::RecipeError);
  CHECK_THROWS_WITH_AS(Schedule::from_json(json::parse(R"({"from": 0, "to": 2, "iterations": 3})"), "w"),
                       doctest::Contains("positive"), kappa::RecipeError);
  CHECK_THROWS_AS(Schedule::from_json(json("fast"), "w"), kappa::RecipeError);
}
