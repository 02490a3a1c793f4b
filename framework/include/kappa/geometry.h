#pragma once
// Basic discrete geometry of a polygon mesh for given positions: face normals (Newell),
// face areas, barycentric vertex areas (sum of area(f)/deg(f), docs/architecture.md, Conventions),
// area-weighted vertex normals. Free functions over a mesh and a position array.
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <array>
#include <vector>

namespace kappa {

// Newell's vector of face f: twice the vector area; its norm is 2 * area for planar faces.
KAPPA_API Vec3 face_vector_area2(const Mesh& mesh, const Vec3* positions, int f);
KAPPA_API double mean_edge_length(const Mesh& mesh, const Vec3* positions);
KAPPA_API double bounding_box_diagonal(const std::vector<Vec3>& positions);
// The median of `values` (the mean of the middle two for an even count; NaN when empty).
KAPPA_API double median(std::vector<double> values);
// Orthonormal t1, t2 orthogonal to the unit vector n (a fixed, deterministic choice).
KAPPA_API void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2);
// Interior vertices (not on the boundary, not isolated): the ones that carry curvature.
KAPPA_API bool is_interior_vertex(const Mesh& mesh, int v);
KAPPA_API std::vector<int> interior_vertices(const Mesh& mesh);

// The straight polylines of a quad net: the edge (v, w) continues through v to the
// opposite neighbour of w, at every regular vertex (interior: valence 4 and four quads;
// boundary: valence 3 and two quads, along the boundary). Polylines end at irregular
// vertices, corners and other faces. They come in two families, each a set of disjoint
// vertex chains (the two polylines crossing at a regular vertex are in different
// families where the net allows it; a chain that would reuse a vertex of its family is
// cut there). Chains of fewer than 2 vertices are left out.
KAPPA_API std::array<std::vector<std::vector<int>>, 2> quad_polylines(const Mesh& mesh);

// Per-iteration geometric constants, refreshed from the current positions (in parallel).
struct KAPPA_API GeometryCache {
  std::vector<Vec3> face_normal;    // unit Newell normal
  std::vector<double> face_area;    // half the norm of Newell's vector
  std::vector<Vec3> vertex_normal;  // unit, area-weighted mean of incident face normals
  std::vector<double> vertex_area;  // barycentric cell: sum over incident faces of area/deg

  void update(const Mesh& mesh, const Vec3* positions);
};

}  // namespace kappa

namespace kappa {

// Area of a polygon as half the norm of Newell's vector N = sum_k p_k x p_{k+1} (the
// exact area of a planar polygon; for a triangle half |e1 x e2|), with its exact gradient
// and Hessian with respect to the corner positions p[0..d) in face order:
//   gradient: 3d entries, gradient[3k + c] = d area / d p_k[c];
//   hessian:  3d x 3d, row-major, symmetric.
// Either output may be null. A face with N = 0 has area 0 and zero derivatives.
//   d area / d p_k = 1/2 (p_{k+1} - p_{k-1}) x n,  n = N / |N|;
//   Hessian = 1/2 (dN^T (I - n n^T) dN / |N| + d^2 (n . N)), the second part the
//   constant blocks -[n]x at (k, k+1) and [n]x at (k+1, k).
KAPPA_API double polygon_area_derivatives(std::span<const Vec3> p, double* gradient, double* hessian);

// Signed volume of the cone from the point o over a polygon, V = N . (c - o) / 6 with N
// Newell's vector and c the mean of the corners (the exact cone volume for a planar
// polygon); summed over a closed, outward-oriented mesh it is the enclosed volume,
// whatever o. Gradient and Hessian as above (either may be null).
KAPPA_API double polygon_cone_volume_derivatives(std::span<const Vec3> p, const Vec3& o, double* gradient, double* hessian);

}  // namespace kappa
