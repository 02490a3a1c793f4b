// Closest points on a mesh through a CGAL AABB tree of its fan triangles.
#include <kappa/closest_point.h>
#include <kappa/error.h>
#include <kappa/geometry.h>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/parallel_for.h>

namespace kappa {

namespace {
using K = CGAL::Simple_cartesian<double>;
using Triangle = K::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
K::Point_3 point(const Vec3& p) { return {p.x(), p.y(), p.z()}; }
}  // namespace

struct ClosestPointTree::Impl {
  std::vector<Triangle> triangles;
  std::vector<int> face;       // per triangle
  std::vector<Vec3> normal;    // per triangle
  std::vector<int> corner;     // 3 vertex indices per triangle
  std::vector<Vec3> vertex_normal;
  Tree tree;
};

ClosestPointTree::ClosestPointTree(const Mesh& mesh, const std::vector<Vec3>& p) : impl_(std::make_unique<Impl>()) {
  if (mesh.num_faces() == 0) throw InputError("closest points: the reference mesh has no faces");
  auto& I = *impl_;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto fv = mesh.face_vertices(f);
    for (size_t k = 1; k + 1 < fv.size(); ++k) {
      const Vec3 &a = p[fv[0]], &b = p[fv[k]], &c = p[fv[k + 1]];
      Vec3 n = (b - a).cross(c - a);
      if (n.norm() <= 1e-14 * (b - a).squaredNorm()) continue;  // degenerate fan triangle
      I.triangles.emplace_back(point(a), point(b), point(c));
      I.face.push_back(f);
      I.normal.push_back(n.normalized());
      I.corner.insert(I.corner.end(), {fv[0], fv[k], fv[k + 1]});
    }
  }
  if (I.triangles.empty()) throw InputError("closest points: every face of the reference mesh is degenerate");
  // Area-weighted vertex normals, interpolated linearly over each triangle: the tangent
  // plane then varies continuously over the surface (no jumps at its edges and vertices).
  I.vertex_normal.assign(p.size(), Vec3::Zero());
  for (size_t t = 0; t < I.face.size(); ++t) {
    const Vec3 &a = p[I.corner[3 * t]], &b = p[I.corner[3 * t + 1]], &c = p[I.corner[3 * t + 2]];
    const Vec3 n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) I.vertex_normal[I.corner[3 * t + k]] += n;
  }
  for (auto& n : I.vertex_normal)
    if (n.norm() > 0) n.normalize();
  I.tree.insert(I.triangles.cbegin(), I.triangles.cend());
  I.tree.build();
  I.tree.accelerate_distance_queries();
  diagonal_ = bounding_box_diagonal(p);
}

ClosestPointTree::~ClosestPointTree() = default;

int ClosestPointTree::num_triangles() const { return static_cast<int>(impl_->triangles.size()); }

ClosestPoint ClosestPointTree::closest(const Vec3& q) const {
  const auto& I = *impl_;
  const auto hit = I.tree.closest_point_and_primitive(point(q));
  const auto t = static_cast<size_t>(hit.second - I.triangles.cbegin());
  ClosestPoint r;
  r.point = Vec3(hit.first.x(), hit.first.y(), hit.first.z());
  // Barycentric coordinates of the closest point in triangle t.
  const auto& tri = I.triangles[t];
  const Vec3 a(tri[0].x(), tri[0].y(), tri[0].z()), b(tri[1].x(), tri[1].y(), tri[1].z()),
      c(tri[2].x(), tri[2].y(), tri[2].z());
  const Vec3 n = (b - a).cross(c - a);
  const double nn = n.squaredNorm();
  const double wa = (b - r.point).cross(c - r.point).dot(n) / nn, wb = (c - r.point).cross(a - r.point).dot(n) / nn;
  const Vec3 smooth = wa * I.vertex_normal[I.corner[3 * t]] + wb * I.vertex_normal[I.corner[3 * t + 1]] +
                      (1.0 - wa - wb) * I.vertex_normal[I.corner[3 * t + 2]];
  r.normal = smooth.norm() > 1e-8 ? Vec3(smooth.normalized()) : I.normal[t];
  r.face = I.face[t];
  r.distance = (q - r.point).norm();
  return r;
}

void ClosestPointTree::closest(std::span<const Vec3> queries, std::span<ClosestPoint> out) const {
  tbb::parallel_for(tbb::blocked_range<size_t>(0, queries.size(), 256), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i < r.end(); ++i) out[i] = closest(queries[i]);
  });
}

}  // namespace kappa
