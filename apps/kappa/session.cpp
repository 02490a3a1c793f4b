#include "session.h"

#include <kappa/error.h>

namespace kappa::cli {

std::pair<std::string, nlohmann::json> parse_param(const std::string& s) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0)
    throw RecipeError("--param '" + s + "' must be KEY=VALUE");
  const std::string key = s.substr(0, eq), value = s.substr(eq + 1);
  nlohmann::json v = nlohmann::json::parse(value, nullptr, false);
  if (v.is_discarded()) v = value;
  return {key, v};
}

}  // namespace kappa::cli
