#pragma once
// Closest points on a polygon mesh (thesis 4.2.1, method 4: closeness to a reference
// surface). A CGAL AABB tree over the faces, polygons split into triangle fans; the
// CGAL headers stay in closest_point.cpp. Queries on a built tree are thread safe.
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <memory>
#include <span>
#include <vector>

namespace kappa {

struct KAPPA_API ClosestPoint {
  Vec3 point = Vec3::Zero();   // closest point on the surface
  Vec3 normal = Vec3::UnitZ(); // unit; vertex normals interpolated over the fan triangle
  int face = -1;               // face of the mesh the triangle belongs to
  double distance = 0;
};

class KAPPA_API ClosestPointTree {
 public:
  // `positions` of the vertices of `mesh` (any units; queries use the same units).
  ClosestPointTree(const Mesh& mesh, const std::vector<Vec3>& positions);
  ~ClosestPointTree();
  ClosestPointTree(const ClosestPointTree&) = delete;
  ClosestPointTree& operator=(const ClosestPointTree&) = delete;

  ClosestPoint closest(const Vec3& query) const;
  // out[i] = closest(queries[i]), in parallel.
  void closest(std::span<const Vec3> queries, std::span<ClosestPoint> out) const;
  // Diagonal of the bounding box of the positions.
  double bbox_diagonal() const { return diagonal_; }
  int num_triangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double diagonal_ = 0;
};

}  // namespace kappa
