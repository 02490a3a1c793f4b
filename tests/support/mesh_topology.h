#pragma once
// Topology checks shared by the mesh tests.
#include <kappa/mesh.h>

namespace kappa::test {

// Euler characteristic V - E + F over the vertices that a face references (isolated
// vertices are not counted): 2 for a closed sphere, 1 for a disc, 0 for a torus.
inline int euler_characteristic(const Mesh& m) {
  int referenced = 0;
  for (int v = 0; v < m.num_vertices(); ++v) referenced += !m.is_isolated_vertex(v);
  return referenced - m.num_edges() + m.num_faces();
}

}  // namespace kappa::test
