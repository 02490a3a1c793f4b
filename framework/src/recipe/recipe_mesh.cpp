// The "mesh" of a recipe: a file, or a generated shape.
#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/mesh_io.h>
#include <kappa/recipe.h>

#include <fmt/format.h>

#include <filesystem>

namespace kappa {

ShapeSpec shape_spec_from_json(const nlohmann::json& j) {
  ShapeSpec spec;
  if (!j.contains("generate") || !j["generate"].is_string())
    throw RecipeError("'mesh.generate' must name a shape");
  spec.shape = j["generate"].get<std::string>();
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    if (k == "generate") continue;
    if (k == "quad") {
      if (!it.value().is_boolean()) throw RecipeError("'mesh.quad' must be true or false");
      spec.quad = it.value().get<bool>();
    } else if (k == "perturb") {
      if (!it.value().is_number()) throw RecipeError("'mesh.perturb' must be a number");
      spec.perturb = it.value().get<double>();
    } else if (k == "perturb_mode") {
      if (!it.value().is_string()) throw RecipeError("'mesh.perturb_mode' must be a string");
      spec.perturb_mode = it.value().get<std::string>();
    } else if (k == "seed") {
      if (!it.value().is_number_integer()) throw RecipeError("'mesh.seed' must be an integer");
      spec.seed = it.value().get<std::uint64_t>();
    } else {
      if (!it.value().is_number())
        throw RecipeError(fmt::format("'mesh.{}' must be a number (a parameter of shape '{}')", k, spec.shape));
      spec.params[k] = it.value().get<double>();
    }
  }
  return spec;
}

std::string recipe_mesh_path(const nlohmann::json& m, const std::string& base_dir) {
  std::string file;
  if (m.is_string()) {
    file = m.get<std::string>();
  } else {
    if (!m.is_object()) throw RecipeError("'mesh' must be a path or an object {file: ...} or {generate: SHAPE, ...}");
    if (!m.contains("file")) {
      if (!m.contains("generate")) throw RecipeError("'mesh' needs 'file' or 'generate'; valid keys: file, generate");
      return "";
    }
    for (const auto& [k, v] : m.items())
      if (k != "file" && k != "repair")
        throw RecipeError("'mesh' with 'file' takes only 'repair' besides it, not '" + k + "'");
    if (!m["file"].is_string()) throw RecipeError("'mesh.file' must be a path");
    if (m.contains("repair") && !m["repair"].is_boolean()) throw RecipeError("'mesh.repair' must be true or false");
    file = m["file"].get<std::string>();
  }
  return recipe_file_path(file, base_dir);
}

std::string recipe_file_path(const std::string& file, const std::string& base_dir) {
  std::filesystem::path p(file);
  if (p.is_relative() && !base_dir.empty()) p = std::filesystem::path(base_dir) / p;
  return p.lexically_normal().string();
}

Mesh load_recipe_mesh(const nlohmann::json& m, const std::string& base_dir, std::string& description,
                      std::vector<std::string>& warnings, VertexAttributes* attributes) {
  if (const std::string file = recipe_mesh_path(m, base_dir); !file.empty()) {
    description = file;
    ReadOptions read;
    read.repair = m.is_object() && m.value("repair", false);
    LoadedMesh lm = read_mesh(description, read);
    for (auto& w : lm.warnings) warnings.push_back(std::move(w));
    if (attributes) *attributes = std::move(lm.attributes);
    return std::move(lm.mesh);
  }
  GeneratedMesh g = generate(shape_spec_from_json(m));
  description = "generated " + g.description;
  return Mesh::build(std::move(g.soup), description, &warnings);
}

}  // namespace kappa
