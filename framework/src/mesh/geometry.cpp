// Face normals and areas (Newell), barycentric vertex areas and area-weighted vertex
// normals of a polygon mesh for given positions.
#include <kappa/geometry.h>

#include "mesh_validate.h"

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>

namespace kappa {

Vec3 face_vector_area2(const Mesh& mesh, const Vec3* positions, int f) {
  const auto fv = mesh.face_vertices(f);
  return detail::newell_vector(positions, fv.data(), static_cast<int>(fv.size()));
}

double mean_edge_length(const Mesh& mesh, const Vec3* positions) {
  const int ne = mesh.num_edges();
  if (ne == 0) return 0.0;
  double sum = 0.0;
  for (int e = 0; e < ne; ++e) {
    const int h = mesh.edge_halfedge(e);
    sum += (positions[mesh.to(h)] - positions[mesh.from(h)]).norm();
  }
  return sum / ne;
}

double bounding_box_diagonal(const std::vector<Vec3>& positions) {
  if (positions.empty()) return 0.0;
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Vec3& p : positions) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  return (hi - lo).norm();
}

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const auto mid = values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2);
  std::nth_element(values.begin(), mid, values.end());
  return values.size() % 2 ? *mid : 0.5 * (*mid + *std::max_element(values.begin(), mid));
}

void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2) {
  const Vec3 a = std::abs(n.x()) < 0.6 ? Vec3::UnitX() : (std::abs(n.y()) < 0.6 ? Vec3::UnitY() : Vec3::UnitZ());
  t1 = (a - a.dot(n) * n).normalized();
  t2 = n.cross(t1);
}

bool is_interior_vertex(const Mesh& mesh, int v) { return !mesh.is_boundary_vertex(v) && !mesh.is_isolated_vertex(v); }

std::vector<int> interior_vertices(const Mesh& mesh) {
  std::vector<int> out;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (is_interior_vertex(mesh, v)) out.push_back(v);
  return out;
}

void GeometryCache::update(const Mesh& mesh, const Vec3* positions) {
  const size_t nf = mesh.num_faces(), nv = mesh.num_vertices();
  // Resize only when the mesh changed, so the per-iteration refresh does not allocate.
  if (face_normal.size() != nf) face_normal.resize(nf);
  if (face_area.size() != nf) face_area.resize(nf);
  if (vertex_normal.size() != nv) vertex_normal.resize(nv);
  if (vertex_area.size() != nv) vertex_area.resize(nv);

  tbb::parallel_for(tbb::blocked_range<size_t>(0, nf, 512), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t f = r.begin(); f != r.end(); ++f) {
      const Vec3 n = face_vector_area2(mesh, positions, static_cast<int>(f));
      const double len = n.norm();
      face_area[f] = 0.5 * len;
      face_normal[f] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    }
  });
  tbb::parallel_for(tbb::blocked_range<size_t>(0, nv, 512), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t v = r.begin(); v != r.end(); ++v) {
      double area = 0.0;
      Vec3 n = Vec3::Zero();
      for (int f : mesh.vertex_faces(static_cast<int>(v))) {
        area += face_area[f] / mesh.face_degree(f);
        n += face_area[f] * face_normal[f];  // area-weighted: half Newell's vector
      }
      const double len = n.norm();
      vertex_area[v] = area;
      vertex_normal[v] = len > 0 ? Vec3(n / len) : Vec3::Zero();
    }
  });
}

}  // namespace kappa
