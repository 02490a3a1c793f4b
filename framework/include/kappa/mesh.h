#pragma once
// Polygon mesh with halfedge connectivity.
//
// Vertex and face indices are those of the input, in the input's order; output keeps
// them. Halfedges come in pairs: twin(h) == h ^ 1 and edge(h) == h / 2. A halfedge
// of a face runs from() -> to() in the face's winding; boundary halfedges have
// face() == -1. Connectivity is immutable; positions are plain data.
#include <kappa/export.h>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <string>
#include <vector>

namespace kappa {

using Vec3 = Eigen::Vector3d;

// Faces as given by a file or a generator: face f has the vertices
// face_vertices[face_offsets[f] .. face_offsets[f+1]).
struct KAPPA_API PolygonSoup {
  std::vector<Vec3> points;
  std::vector<int> face_offsets{0};
  std::vector<int> face_vertices;

  int num_faces() const { return static_cast<int>(face_offsets.size()) - 1; }
  void add_face(std::initializer_list<int> vertices);
  void add_face(std::span<const int> vertices);
};

class KAPPA_API Mesh {
 public:
  Mesh() = default;

  // Validates `soup` and builds the connectivity. Throws InputError naming the first
  // offending element for: index out of range, face of fewer than 3 vertices,
  // repeated vertex in a face, NaN/Inf coordinates, non-manifold edge or vertex,
  // inconsistent orientation, zero-area face. `source` names the file in messages.
  // Vertices referenced by no face are kept (so numbering does not change), marked
  // isolated, and reported in `warnings`; no term touches them.
  static Mesh build(PolygonSoup soup, const std::string& source = "mesh",
                    std::vector<std::string>* warnings = nullptr);

  int num_vertices() const { return static_cast<int>(points_.size()); }
  int num_faces() const { return static_cast<int>(face_offsets_.size()) - 1; }
  int num_halfedges() const { return static_cast<int>(to_.size()); }
  int num_edges() const { return num_halfedges() / 2; }

  // Faces in input order and winding.
  std::span<const int> face_vertices(int f) const {
    return {face_vertices_.data() + face_offsets_[f],
            static_cast<size_t>(face_offsets_[f + 1] - face_offsets_[f])};
  }
  int face_degree(int f) const { return face_offsets_[f + 1] - face_offsets_[f]; }
  int max_face_degree() const { return max_degree_; }
  int min_face_degree() const { return min_degree_; }
  // The halfedge from face_vertices(f)[0] to face_vertices(f)[1]; next() walks the face.
  int face_halfedge(int f) const { return face_halfedge_[f]; }

  static int twin(int h) { return h ^ 1; }
  static int edge(int h) { return h >> 1; }
  int to(int h) const { return to_[h]; }
  int from(int h) const { return to_[h ^ 1]; }
  int next(int h) const { return next_[h]; }
  int prev(int h) const { return prev_[h]; }
  int face(int h) const { return face_[h]; }
  // Halfedges of edge e run between these vertices.
  int edge_halfedge(int e) const { return 2 * e; }
  bool is_boundary_halfedge(int h) const { return face_[h] < 0; }
  bool is_boundary_edge(int e) const { return face_[2 * e] < 0 || face_[2 * e + 1] < 0; }

  bool is_boundary_vertex(int v) const { return vertex_flags_[v] & kBoundary; }
  bool is_isolated_vertex(int v) const { return vertex_flags_[v] & kIsolated; }
  // Number of interior (non-boundary, non-isolated) vertices.
  int num_interior_vertices() const { return num_interior_; }

  // One ring of v, in rotational order (for a boundary vertex from one boundary
  // neighbour to the other): neighbour vertices, the outgoing halfedges to them, and
  // the incident faces (faces may be fewer than neighbours on the boundary).
  std::span<const int> vertex_neighbors(int v) const { return ring(ring_vertices_, v); }
  std::span<const int> vertex_out_halfedges(int v) const { return ring(ring_halfedges_, v); }
  std::span<const int> vertex_faces(int v) const {
    return {vertex_face_list_.data() + vertex_face_offsets_[v],
            static_cast<size_t>(vertex_face_offsets_[v + 1] - vertex_face_offsets_[v])};
  }
  int valence(int v) const { return ring_offsets_[v + 1] - ring_offsets_[v]; }

  // Boundary loops as vertex sequences following boundary halfedges.
  const std::vector<std::vector<int>>& boundary_loops() const { return boundary_loops_; }

  const std::vector<Vec3>& positions() const { return points_; }
  std::vector<Vec3>& positions() { return points_; }
  const Vec3& position(int v) const { return points_[v]; }

  // The faces as a soup (for writers and for CGAL algorithms).
  PolygonSoup soup() const;

 private:
  static constexpr unsigned char kBoundary = 1, kIsolated = 2;
  std::span<const int> ring(const std::vector<int>& a, int v) const {
    return {a.data() + ring_offsets_[v], static_cast<size_t>(ring_offsets_[v + 1] - ring_offsets_[v])};
  }
  friend struct MeshBuilder;

  std::vector<Vec3> points_;
  std::vector<int> face_offsets_{0}, face_vertices_, face_halfedge_;
  std::vector<int> to_, next_, prev_, face_;
  std::vector<int> ring_offsets_{0}, ring_vertices_, ring_halfedges_;
  std::vector<int> vertex_face_offsets_{0}, vertex_face_list_;
  std::vector<unsigned char> vertex_flags_;
  std::vector<std::vector<int>> boundary_loops_;
  int max_degree_ = 0, min_degree_ = 0, num_interior_ = 0;
};

}  // namespace kappa
