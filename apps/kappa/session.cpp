#include "session.h"

#include <kappa/error.h>
#include <kappa/recipe.h>

#include <fmt/format.h>

namespace kappa::cli {

std::pair<std::string, nlohmann::json> parse_param(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0)
    throw RecipeError("--param '" + s + "' must be KEY=VALUE");
  const std::string key = s.substr(0, eq), value = s.substr(eq + 1);
  // A value nested deeper than a recipe may be is refused while parsing (copies recurse).
  const auto depth_limit = [&s](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxRecipeDepth)
      throw RecipeError(fmt::format("'{}': the value is nested more than {} levels deep", s, kMaxRecipeDepth));
    return true;
  };
  nlohmann::json v = nlohmann::json::parse(value, depth_limit, false);
  if (v.is_discarded()) v = value;
  return {key, v};
}

}  // namespace kappa::cli
