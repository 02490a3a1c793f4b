#include <kappa/json_value.h>

#include <nlohmann/json.hpp>

namespace kappa {

JsonValue::JsonValue() = default;
JsonValue::JsonValue(const nlohmann::json& value) : value_(std::make_shared<const nlohmann::json>(value)) {}
JsonValue::JsonValue(double value) : JsonValue(nlohmann::json(value)) {}
JsonValue::JsonValue(int value) : JsonValue(nlohmann::json(value)) {}
JsonValue::JsonValue(bool value) : JsonValue(nlohmann::json(value)) {}
JsonValue::JsonValue(const char* value) : JsonValue(nlohmann::json(value)) {}
JsonValue::JsonValue(const std::string& value) : JsonValue(nlohmann::json(value)) {}

const nlohmann::json& JsonValue::get() const {
  static const nlohmann::json null;
  return value_ ? *value_ : null;
}

}  // namespace kappa
