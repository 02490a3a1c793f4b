// The neighbourhoods of the osculating-paraboloid fit (kappa/paraboloid_fit.h).
#include <kappa/geometry.h>
#include <kappa/mesh.h>
#include <kappa/paraboloid_fit.h>

#include <algorithm>

namespace kappa {

bool paraboloid_neighbourhood(const Mesh& mesh, int v, int rings, std::vector<int>& vertices,
                              std::vector<std::array<int, 3>>& fan, std::vector<int>& fit) {
  vertices.clear();
  fan.clear();
  fit.clear();
  if (!is_interior_vertex(mesh, v)) return false;
  vertices.push_back(v);
  auto local = [&](int u) {
    auto it = std::find(vertices.begin(), vertices.end(), u);
    if (it != vertices.end()) return static_cast<int>(it - vertices.begin());
    vertices.push_back(u);
    return static_cast<int>(vertices.size()) - 1;
  };
  for (int u : mesh.vertex_neighbors(v)) fit.push_back(local(u));
  if (rings >= 2 || mesh.valence(v) < 5) {
    const auto ring = mesh.vertex_neighbors(v);
    for (int u : ring)
      for (int w : mesh.vertex_neighbors(u))
        if (w != v && std::find(vertices.begin(), vertices.end(), w) == vertices.end()) fit.push_back(local(w));
  }
  // The corner triangle of every face at v: (v, next, previous) in the face's winding.
  for (int f : mesh.vertex_faces(v)) {
    const auto fv = mesh.face_vertices(f);
    const int d = static_cast<int>(fv.size());
    int k = 0;
    while (fv[k] != v) ++k;
    fan.push_back({0, local(fv[(k + 1) % d]), local(fv[(k + d - 1) % d])});
  }
  return true;
}

}  // namespace kappa
