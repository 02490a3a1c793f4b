#include <kappa/error.h>
#include <kappa/registry.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>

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

namespace {
// The plugin that registered `name` first: committed, or staged by the current plugin.
template <class Info>
const Info* registered(const std::map<std::string, Info>& committed, const std::map<std::string, Info>& staged,
                       const std::string& name) {
  if (auto it = committed.find(name); it != committed.end()) return &it->second;
  if (auto it = staged.find(name); it != staged.end()) return &it->second;
  return nullptr;
}

template <class Info>
void add_entry(std::map<std::string, Info>& committed, std::map<std::string, Info>& staged, bool staging,
               const std::string& plugin, std::string& staging_error, const char* kind, Info info) {
  if (const Info* first = registered(committed, staged, info.name)) {
    const auto e = fmt::format("{} '{}' is registered twice (by plugin '{}' and by plugin '{}')", kind, info.name,
                               first->plugin, plugin);
    if (staging && staging_error.empty()) staging_error = e;
    throw PluginError(e);
  }
  info.plugin = plugin;
  const std::string name = info.name;
  (staging ? staged : committed).emplace(name, std::move(info));
}
}  // namespace

void Registry::add_term(TermInfo info) {
  if (info.name.empty() || !info.create) throw PluginError("a term needs a name and a factory");
  add_entry(terms_, staged_terms_, staging_, current_plugin_, staging_error_, "term", std::move(info));
}

void Registry::add_class(SurfaceClassInfo info) {
  if (info.name.empty()) throw PluginError("a surface class needs a name");
  add_entry(classes_, staged_classes_, staging_, current_plugin_, staging_error_, "surface class", std::move(info));
}

void Registry::begin_plugin(std::string plugin) {
  discard_plugin();
  staging_ = true;
  current_plugin_ = std::move(plugin);
}

void Registry::commit_plugin() {
  if (!staging_error_.empty()) {
    const std::string e = staging_error_;
    discard_plugin();
    throw PluginError(e);
  }
  terms_.merge(staged_terms_);
  classes_.merge(staged_classes_);
  discard_plugin();
}

void Registry::discard_plugin() {
  staged_terms_.clear();
  staged_classes_.clear();
  staging_error_.clear();
  staging_ = false;
  current_plugin_.clear();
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

namespace {
using nlohmann::json;

const std::vector<std::string> kDerivedKeys = {"base", "drop", "replace", "reweight", "terms"};

json::iterator find_term_entry(json& terms, const std::string& name) {
  return std::find_if(terms.begin(), terms.end(), [&](const json& t) { return t.value("term", "") == name; });
}

// Applies the changes of derived class `name` to the flattened recipe of its base.
json derive(json out, const json& d, const std::string& name, const std::string& base) {
  const auto fail = [&](const std::string& what) {
    return RecipeError(fmt::format("class '{}' (built on '{}'): {}", name, base, what));
  };
  json& terms = out["terms"];
  if (!terms.is_array()) terms = json::array();
  const auto existing = [&](const json& term, const char* op) {
    if (!term.is_string()) throw fail(fmt::format("'{}' names terms by string, not {}", op, term.dump()));
    auto it = find_term_entry(terms, term.get<std::string>());
    if (it == terms.end())
      throw fail(fmt::format("'{}' names term '{}', which class '{}' does not have", op, term.get<std::string>(), base));
    return it;
  };
  if (d.contains("drop") && !d["drop"].is_array()) throw fail("'drop' must be a list of term names");
  for (const auto& t : d.value("drop", json::array())) terms.erase(existing(t, "drop"));
  if (d.contains("replace")) {
    if (!d["replace"].is_object()) throw fail("'replace' must be an object {TERM: entry}");
    for (auto r = d["replace"].begin(); r != d["replace"].end(); ++r) {
      auto it = existing(json(r.key()), "replace");
      if (!r.value().is_object() || !r.value().contains("term"))
        throw fail(fmt::format("'replace.{}' must be a term entry {{\"term\": ...}}", r.key()));
      json entry = r.value();
      if (!entry.contains("weight") && it->contains("weight")) entry["weight"] = (*it)["weight"];
      *it = entry;
    }
  }
  if (d.contains("reweight")) {
    if (!d["reweight"].is_object()) throw fail("'reweight' must be an object {TERM: weight}");
    for (auto r = d["reweight"].begin(); r != d["reweight"].end(); ++r)
      (*existing(json(r.key()), "reweight"))["weight"] = r.value();
  }
  for (const auto& e : d.value("terms", json::array())) {
    if (!e.is_object() || !e.contains("term") || !e["term"].is_string()) throw fail("a 'terms' entry needs 'term'");
    auto it = find_term_entry(terms, e["term"].get<std::string>());
    if (it == terms.end()) {
      terms.push_back(e);
      continue;
    }
    for (auto k = e.begin(); k != e.end(); ++k) {
      if (k.key() == "params" && k.value().is_object() && it->contains("params"))
        for (auto p = k.value().begin(); p != k.value().end(); ++p) (*it)["params"][p.key()] = p.value();
      else
        (*it)[k.key()] = k.value();
    }
  }
  // Other keys: one level deep, null removes.
  for (auto k = d.begin(); k != d.end(); ++k) {
    if (std::find(kDerivedKeys.begin(), kDerivedKeys.end(), k.key()) != kDerivedKeys.end()) continue;
    if (k.value().is_null()) {
      out.erase(k.key());
    } else if (k.value().is_object() && out.contains(k.key()) && out[k.key()].is_object()) {
      for (auto v = k.value().begin(); v != k.value().end(); ++v) {
        if (v.value().is_null())
          out[k.key()].erase(v.key());
        else
          out[k.key()][v.key()] = v.value();
      }
    } else {
      out[k.key()] = k.value();
    }
  }
  return out;
}
}  // namespace

nlohmann::json Registry::class_recipe(const std::string& name) const {
  std::vector<const SurfaceClassInfo*> chain;  // name, its base, its base's base, ...
  std::string next = name;
  for (;;) {
    const SurfaceClassInfo* c = find_class(next);
    if (!c) {
      if (chain.empty())
        throw RecipeError(fmt::format("unknown class '{}'; valid: {}", name, join_names(class_names())));
      throw RecipeError(fmt::format("class '{}' (plugin '{}') builds on class '{}', which no loaded plugin registers",
                                    chain.back()->name, chain.back()->plugin, next));
    }
    for (const auto* seen : chain)
      if (seen == c) {
        std::string path;
        for (const auto* x : chain) path += x->name + " -> ";
        throw RecipeError(fmt::format("class '{}' builds on itself: {}{}", name, path, next));
      }
    chain.push_back(c);
    const json& r = *c->recipe;
    if (!r.is_object() || !r.contains("base")) break;
    if (!r["base"].is_string()) throw RecipeError(fmt::format("class '{}': 'base' must be a class name", c->name));
    next = r["base"].get<std::string>();
  }
  json out = chain.back()->recipe->is_object() ? *chain.back()->recipe : json::object();
  for (size_t i = chain.size() - 1; i-- > 0;)
    out = derive(std::move(out), *chain[i]->recipe, chain[i]->name, chain[i + 1]->name);
  return out;
}

nlohmann::json Registry::resolve_params(const std::vector<ParamSpec>& specs,
                                        const nlohmann::json& given, const std::string& where) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& s : specs) out[s.name] = *s.default_value;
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
    if (!compatible(*spec->default_value, it.value()))
      throw RecipeError(fmt::format("{}: parameter '{}' must be a {}, not a {}", where, it.key(),
                                    json_type(*spec->default_value), json_type(it.value())));
    out[it.key()] = it.value();
  }
  return out;
}

namespace {
nlohmann::json params_json(const std::vector<ParamSpec>& specs) {
  nlohmann::json params = nlohmann::json::object();
  for (const auto& ps : specs) {
    params[ps.name] = {{"default", *ps.default_value}, {"help", ps.help}};
    if (ps.file) params[ps.name]["file"] = true;  // a path, read from the recipe's folder
  }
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
  for (const auto& [n, c] : classes_) {
    j[n] = {{"summary", c.summary}, {"plugin", c.plugin}, {"recipe", class_recipe(n)}, {"params", params_json(c.params)}};
    if (c.recipe->contains("base")) j[n]["base"] = (*c.recipe)["base"];
  }
  return j;
}

}  // namespace kappa
