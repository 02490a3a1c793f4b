#pragma once
// Private to libkappa: checks of JSON values shared by the recipe resolver and the
// schedules (integers that fit, nesting depth).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <climits>
#include <string>
#include <vector>

namespace kappa::detail {

// An integer JSON number in [lo, hi] (2^63, 1.5 and "3" are not).
inline bool fits_int(const nlohmann::json& j, long long lo, long long hi = INT_MAX) {
  if (j.is_number_unsigned()) {
    const unsigned long long u = j.get<unsigned long long>();
    return u <= static_cast<unsigned long long>(LLONG_MAX) && static_cast<long long>(u) >= lo &&
           static_cast<long long>(u) <= hi;
  }
  return j.is_number_integer() && j.get<long long>() >= lo && j.get<long long>() <= hi;
}

// The deepest nesting of arrays and objects in `j` (a scalar: 0, [] or {}: 1), counted
// without recursion, stopping once it exceeds `limit`.
inline int json_depth(const nlohmann::json& j, int limit) {
  struct Entry {
    const nlohmann::json* value;
    int depth;
  };
  std::vector<Entry> stack{{&j, 0}};
  int deepest = 0;
  while (!stack.empty()) {
    const Entry e = stack.back();
    stack.pop_back();
    if (!e.value->is_structured()) continue;
    const int d = e.depth + 1;
    deepest = std::max(deepest, d);
    if (deepest > limit) return deepest;
    for (const auto& child : *e.value) stack.push_back({&child, d});
  }
  return deepest;
}

}  // namespace kappa::detail
