#include <kappa/error.h>
#include <kappa/registry.h>

#include <fmt/format.h>

namespace kappa {

namespace {
std::string join_names(const std::vector<std::string>& names) {
  std::string s;
  for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
  return s.empty() ? "(none)" : s;
}

const char* json_type(const nlohmann::json& j) {
  if (j.is_boolean()) return "boolean";
  if (j.is_number_integer()) return "integer";
  if (j.is_number()) return "number";
  if (j.is_string()) return "string";
  if (j.is_array()) return "list";
  if (j.is_object()) return "object";
  return "null";
}

bool compatible(const nlohmann::json& def, const nlohmann::json& v) {
  if (def.is_number_integer()) return v.is_number_integer();
  if (def.is_number()) return v.is_number();
  if (def.is_boolean()) return v.is_boolean();
  if (def.is_string()) return v.is_string();
  if (def.is_array()) return v.is_array();
  if (def.is_object()) return v.is_object();
  return true;  // null default: anything
}
}  // namespace

void Registry::add_term(TermInfo info) {
  if (info.name.empty() || !info.create) throw PluginError("a term needs a name and a factory");
  if (auto it = terms_.find(info.name); it != terms_.end())
    throw PluginError(fmt::format("term '{}' is registered twice (by plugin '{}' and by plugin '{}')",
                                  info.name, it->second.plugin, current_plugin_));
  info.plugin = current_plugin_;
  terms_.emplace(info.name, std::move(info));
}

void Registry::add_class(SurfaceClassInfo info) {
  if (info.name.empty()) throw PluginError("a surface class needs a name");
  if (auto it = classes_.find(info.name); it != classes_.end())
    throw PluginError(fmt::format("surface class '{}' is registered twice (by plugin '{}' and by plugin '{}')",
                                  info.name, it->second.plugin, current_plugin_));
  info.plugin = current_plugin_;
  classes_.emplace(info.name, std::move(info));
}

const TermInfo* Registry::find_term(const std::string& name) const {
  auto it = terms_.find(name);
  return it == terms_.end() ? nullptr : &it->second;
}

const SurfaceClassInfo* Registry::find_class(const std::string& name) const {
  auto it = classes_.find(name);
  return it == classes_.end() ? nullptr : &it->second;
}

std::vector<std::string> Registry::term_names() const {
  std::vector<std::string> v;
  for (const auto& [n, _] : terms_) v.push_back(n);
  return v;
}

std::vector<std::string> Registry::class_names() const {
  std::vector<std::string> v;
  for (const auto& [n, _] : classes_) v.push_back(n);
  return v;
}

nlohmann::json Registry::resolve_params(const std::vector<ParamSpec>& specs,
                                        const nlohmann::json& given, const std::string& where) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& s : specs) out[s.name] = s.default_value;
  if (given.is_null()) return out;
  if (!given.is_object()) throw RecipeError(where + ": 'params' must be an object");
  std::vector<std::string> valid;
  for (const auto& s : specs) valid.push_back(s.name);
  for (auto it = given.begin(); it != given.end(); ++it) {
    const ParamSpec* spec = nullptr;
    for (const auto& s : specs)
      if (s.name == it.key()) spec = &s;
    if (!spec)
      throw RecipeError(fmt::format("{}: unknown parameter '{}'; valid: {}", where, it.key(), join_names(valid)));
    if (!compatible(spec->default_value, it.value()))
      throw RecipeError(fmt::format("{}: parameter '{}' must be a {}, not a {}", where, it.key(),
                                    json_type(spec->default_value), json_type(it.value())));
    out[it.key()] = it.value();
  }
  return out;
}

namespace {
nlohmann::json params_json(const std::vector<ParamSpec>& specs) {
  nlohmann::json params = nlohmann::json::object();
  for (const auto& ps : specs) params[ps.name] = {{"default", ps.default_value}, {"help", ps.help}};
  return params;
}
}  // namespace

nlohmann::json Registry::terms_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [n, t] : terms_)
    j[n] = {{"class", to_string(t.row_class)}, {"summary", t.summary}, {"plugin", t.plugin}, {"params", params_json(t.params)}};
  return j;
}

nlohmann::json Registry::classes_json() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [n, c] : classes_)
    j[n] = {{"summary", c.summary}, {"plugin", c.plugin}, {"recipe", c.recipe}, {"params", params_json(c.params)}};
  return j;
}

}  // namespace kappa
