#pragma once
// Named per-vertex and per-face scalar fields, carried into PLY output as properties.
#include <kappa/export.h>
#include <string>
#include <utility>
#include <vector>

namespace kappa {

struct KAPPA_API Field {
  std::string name;
  std::vector<double> values;
};

struct KAPPA_API Fields {
  std::vector<Field> vertex;  // each of size num_vertices
  std::vector<Field> face;    // each of size num_faces

  void add_vertex(std::string name, std::vector<double> values) {
    vertex.push_back({std::move(name), std::move(values)});
  }
  void add_face(std::string name, std::vector<double> values) {
    face.push_back({std::move(name), std::move(values)});
  }
  const Field* find_vertex(const std::string& name) const;
  const Field* find_face(const std::string& name) const;
};

}  // namespace kappa
