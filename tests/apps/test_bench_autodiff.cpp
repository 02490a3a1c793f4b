// kappa bench autodiff (apps/kappa/cmd_bench.cpp): a small run and its JSON, and bad input.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "cli.h"

using namespace kappa;
using test::TempDir;

TEST_CASE("kappa bench autodiff: the same rows by hand and by dual numbers, timed; bad input") {
  TempDir d;
  auto r = test::kappa("bench autodiff --size 12x6 --repeats 2 --json b.json", d);
  INFO(r.out, r.err);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("fairness_edge_length_autodiff") != std::string::npos);
  CHECK(r.out.find("ratio autodiff / hand-written: ") != std::string::npos);
  const auto j = nlohmann::json::parse(test::read_text(d.path / "b.json"));
  REQUIRE(j["terms"].size() == 2);
  CHECK(j["terms"][0]["rows"] == 3 * 2 * 12 * 5);  // 3 corners of 2 triangles per cell, 12 x 5 cells
  CHECK(j["terms"][1]["best_seconds"].get<double>() > 0);
  CHECK(j["max_residual_difference"].get<double>() < 1e-12);
  CHECK(j["max_gradient_difference"].get<double>() < 1e-12);

  for (const auto& [args, message] :
       {std::pair{"--size 12", "--size '12' must be SEGMENTSxRINGS"},
        std::pair{"--size 12x6 --repeats 0", "--repeats must be at least 1"},
        std::pair{"--size 12x6 --hand no_such_term", "unknown term 'no_such_term'"},
        std::pair{"--size 12x6 --hand fairness_laplacian", "do not have the same rows"}}) {
    r = test::kappa(std::string("bench autodiff ") + args + " --json bad.json", d);
    CAPTURE(args);
    CHECK(r.status == 2);
    CHECK(r.err.find(message) != std::string::npos);
    CHECK(test::count_lines(r.err) == 1);
    CHECK(!std::filesystem::exists(d.path / "bad.json"));
  }
}
