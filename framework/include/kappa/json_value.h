#pragma once
// A stored JSON value (a parameter's default, a class's recipe) for the headers plugins
// include, which see only <nlohmann/json_fwd.hpp>: compiling nlohmann/json is left to
// the translation units that read or build JSON (they include <nlohmann/json.hpp>).
// Immutable and cheap to copy (shared); implicitly made from a JSON value or a plain
// number, boolean or string, so that {"delta", 1e-3, "help"} needs no JSON header.
#include <kappa/export.h>

#include <nlohmann/json_fwd.hpp>

#include <memory>
#include <string>

namespace kappa {

class KAPPA_API JsonValue {
 public:
  JsonValue();  // null
  JsonValue(const nlohmann::json& value);
  JsonValue(double value);
  JsonValue(int value);
  JsonValue(bool value);
  JsonValue(const char* value);
  JsonValue(const std::string& value);

  const nlohmann::json& get() const;
  const nlohmann::json& operator*() const { return get(); }
  const nlohmann::json* operator->() const { return &get(); }
  operator const nlohmann::json&() const { return get(); }

 private:
  std::shared_ptr<const nlohmann::json> value_;  // null pointer: the JSON null
};

}  // namespace kappa
