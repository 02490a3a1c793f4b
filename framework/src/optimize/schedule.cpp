#include <kappa/error.h>
#include <kappa/schedule.h>

#include <nlohmann/json.hpp>

#include "../base/json_checks.h"

#include <algorithm>
#include <climits>
#include <string>
#include <cmath>

namespace kappa {

using detail::fits_int;

Schedule Schedule::ramp(double from, double to, int iterations, bool logarithmic, int start) {
  if (iterations < 0) throw RecipeError("a schedule needs iterations >= 0");
  if (logarithmic && (from <= 0 || to <= 0))
    throw RecipeError("a logarithmic schedule needs positive 'from' and 'to'");
  Schedule s(from);
  s.kind_ = logarithmic ? Kind::log : Kind::linear;
  s.from_ = from;
  s.to_ = to;
  s.iterations_ = iterations;
  s.start_ = start;
  return s;
}

Schedule Schedule::piecewise(std::vector<std::pair<int, double>> steps) {
  if (steps.empty()) throw RecipeError("a piecewise schedule needs at least one [iteration, value]");
  std::sort(steps.begin(), steps.end());
  Schedule s(steps.front().second);
  s.kind_ = Kind::piecewise;
  s.steps_ = std::move(steps);
  return s;
}

double Schedule::at(int it) const {
  switch (kind_) {
    case Kind::constant: return from_;
    case Kind::linear:
    case Kind::log: {
      if (iterations_ == 0) return it >= start_ ? to_ : from_;
      if (it <= start_) return from_;
      if (it >= start_ + iterations_) return to_;
      const double t = double(it - start_) / double(iterations_);
      return kind_ == Kind::linear ? from_ + t * (to_ - from_)
                                   : std::exp(std::log(from_) + t * (std::log(to_) - std::log(from_)));
    }
    case Kind::piecewise: {
      double v = steps_.front().second;
      for (const auto& [i, value] : steps_)
        if (i <= it) v = value;
      return v;
    }
  }
  return from_;
}

bool Schedule::settled(int it) const {
  switch (kind_) {
    case Kind::constant: return true;
    case Kind::linear:
    case Kind::log: return it >= start_ + iterations_ || from_ == to_;
    case Kind::piecewise: return it >= steps_.back().first;
  }
  return true;
}

bool Schedule::within(double lo, double hi) const {
  auto in = [&](double v) { return std::isfinite(v) && v >= lo && v <= hi; };
  if (kind_ == Kind::piecewise)
    return std::all_of(steps_.begin(), steps_.end(), [&](const auto& s) { return in(s.second); });
  return in(from_) && in(to_);
}

Schedule Schedule::scaled(double f) const {
  Schedule s = *this;
  s.from_ *= f;
  s.to_ *= f;
  for (auto& st : s.steps_) st.second *= f;
  return s;
}

Schedule Schedule::from_json(const nlohmann::json& j, const std::string& key) {
  if (j.is_number()) return Schedule(j.get<double>());
  if (!j.is_object())
    throw RecipeError("'" + key + "' must be a number or a schedule object {from, to, iterations[, ramp, start]} or {piecewise: [[it, value], ...]}");
  if (j.contains("piecewise")) {
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key() != "piecewise")
        throw RecipeError("'" + key + "." + it.key() + "': unknown key; a piecewise schedule has only 'piecewise'");
    std::vector<std::pair<int, double>> steps;
    const auto& p = j["piecewise"];
    if (!p.is_array()) throw RecipeError("'" + key + ".piecewise' must be a list of [iteration, value]");
    for (const auto& e : p) {
      if (!e.is_array() || e.size() != 2 || !fits_int(e[0], 0) || !e[1].is_number())
        throw RecipeError("'" + key + ".piecewise' entries must be [iteration, value] with an iteration in [0, " +
                          std::to_string(INT_MAX) + "]");
      steps.emplace_back(e[0].get<int>(), e[1].get<double>());
    }
    return piecewise(std::move(steps));
  }
  static const char* valid[] = {"from", "to", "iterations", "ramp", "start"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(std::begin(valid), std::end(valid), it.key()) == std::end(valid))
      throw RecipeError("'" + key + "." + it.key() + "': unknown key; valid: from, to, iterations, ramp, start, piecewise");
  for (const char* k : {"from", "to", "iterations"})
    if (!j.contains(k)) throw RecipeError("'" + key + "' is missing '" + k + "'");
  if (!j["from"].is_number() || !j["to"].is_number() || !fits_int(j["iterations"], 0))
    throw RecipeError("'" + key + "': from and to must be numbers, iterations an integer in [0, " +
                      std::to_string(INT_MAX) + "]");
  if (j.contains("start") && !fits_int(j["start"], 0))
    throw RecipeError("'" + key + ".start' must be an integer in [0, " + std::to_string(INT_MAX) + "]");
  if (j.contains("ramp") && !j["ramp"].is_string())
    throw RecipeError("'" + key + ".ramp' must be 'log' or 'linear'");
  std::string ramp = j.value("ramp", std::string("log"));
  if (ramp != "log" && ramp != "linear")
    throw RecipeError("'" + key + ".ramp' must be 'log' or 'linear', not '" + ramp + "'");
  const int start = j.contains("start") ? j["start"].get<int>() : 0;
  return Schedule::ramp(j["from"].get<double>(), j["to"].get<double>(), j["iterations"].get<int>(),
                        ramp == "log", start);
}

nlohmann::json Schedule::to_json() const {
  switch (kind_) {
    case Kind::constant: return from_;
    case Kind::linear:
    case Kind::log:
      return {{"from", from_}, {"to", to_}, {"iterations", iterations_},
              {"ramp", kind_ == Kind::log ? "log" : "linear"}, {"start", start_}};
    case Kind::piecewise: {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& [i, v] : steps_) a.push_back({i, v});
      return {{"piecewise", a}};
    }
  }
  return from_;
}

}  // namespace kappa
