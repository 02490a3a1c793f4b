#pragma once
// A weight as a function of the iteration number (thesis 4.5.1). JSON forms:
//   1e-3                                   constant
//   {"from": 1e-3, "to": 1e-5, "iterations": 30, "ramp": "log"|"linear", "start": 0}
//   {"piecewise": [[0, 1e-3], [10, 1e-5]]} step function: the value of the last
//                                          listed iteration <= the current one
#include <kappa/export.h>
#include <nlohmann/json_fwd.hpp>

#include <string>
#include <utility>
#include <vector>

namespace kappa {

class KAPPA_API Schedule {
 public:
  Schedule(double value = 1.0) : kind_(Kind::constant), from_(value), to_(value) {}
  static Schedule ramp(double from, double to, int iterations, bool logarithmic, int start = 0);
  static Schedule piecewise(std::vector<std::pair<int, double>> steps);
  // Throws RecipeError naming `key` for malformed input.
  static Schedule from_json(const nlohmann::json& j, const std::string& key);
  nlohmann::json to_json() const;

  double at(int iteration) const;
  // True if at(i) == at(iteration) for every i >= iteration.
  bool settled(int iteration) const;
  Schedule scaled(double factor) const;
  // True if every value the schedule takes (its defining values; ramps lie between
  // them) is finite and in [lo, hi]; lo <= at(i) <= hi for every i then.
  bool within(double lo, double hi) const;

 private:
  enum class Kind { constant, linear, log, piecewise };
  Kind kind_;
  double from_, to_;
  int start_ = 0, iterations_ = 0;
  std::vector<std::pair<int, double>> steps_;
};

}  // namespace kappa
