#pragma once
// Basic discrete geometry of a polygon mesh for given positions: face normals (Newell),
// face areas, barycentric vertex areas (sum of area(f)/deg(f), DESIGN.md section 4),
// area-weighted vertex normals. Free functions over a mesh and a position array.
#include <kappa/mesh.h>

#include <array>
#include <vector>

namespace kappa {

// Newell's vector of face f: twice the vector area; its norm is 2 * area for planar faces.
Vec3 face_vector_area2(const Mesh& mesh, const Vec3* positions, int f);
double mean_edge_length(const Mesh& mesh, const Vec3* positions);
double bounding_box_diagonal(const std::vector<Vec3>& positions);
// Orthonormal t1, t2 orthogonal to the unit vector n (a fixed, deterministic choice).
void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2);
// Interior vertices (not on the boundary, not isolated): the ones that carry curvature.
bool is_interior_vertex(const Mesh& mesh, int v);
std::vector<int> interior_vertices(const Mesh& mesh);

// The straight polylines of a quad net: the edge (v, w) continues through v to the
// opposite neighbour of w, at every regular vertex (interior: valence 4 and four quads;
// boundary: valence 3 and two quads, along the boundary). Polylines end at irregular
// vertices, corners and other faces. They come in two families, each a set of disjoint
// vertex chains (the two polylines crossing at a regular vertex are in different
// families where the net allows it; a chain that would reuse a vertex of its family is
// cut there). Chains of fewer than 2 vertices are left out.
std::array<std::vector<std::vector<int>>, 2> quad_polylines(const Mesh& mesh);

// Per-iteration geometric constants, refreshed from the current positions (in parallel).
struct GeometryCache {
  std::vector<Vec3> face_normal;    // unit Newell normal
  std::vector<double> face_area;    // half the norm of Newell's vector
  std::vector<Vec3> vertex_normal;  // unit, area-weighted mean of incident face normals
  std::vector<double> vertex_area;  // barycentric cell: sum over incident faces of area/deg

  void update(const Mesh& mesh, const Vec3* positions);
};

}  // namespace kappa
