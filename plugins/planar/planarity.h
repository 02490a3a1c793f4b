#pragma once
// Planarity of a polygon (scale invariant, 0 for a planar face).
//   triangle: 0 (always planar).
//   quad v0 v1 v2 v3: distance between the lines of the two diagonals (v0 v2) and
//     (v1 v3) divided by the mean length of the diagonals (Tang et al. 2014; the
//     measure of the peers in the issue). For parallel diagonals (degenerate quads)
//     the distance of v1 from the line v0 v2 is used instead.
//   n-gon, n > 4: the largest distance of a vertex from the least-squares plane of the
//     vertices (through their centroid, normal = eigenvector of the smallest eigenvalue
//     of their covariance) divided by the mean length of the "short diagonals" v_i v_{i+2}.
//     For a quad this is not the same number as the diagonal distance, so quads always
//     use the diagonal measure.
#include <kappa/mesh.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <span>

namespace kappa::planar {

inline double quad_planarity(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 d1 = c - a, d2 = d - b;
  const double mean = 0.5 * (d1.norm() + d2.norm());
  if (!(mean > 0)) return 0.0;
  const Vec3 n = d1.cross(d2);
  const double nn = n.norm();
  double dist;
  if (nn > 1e-12 * d1.norm() * d2.norm())
    dist = std::abs(n.dot(b - a)) / nn;
  else
    dist = d1.norm() > 0 ? (b - a).cross(d1).norm() / d1.norm() : 0.0;
  return dist / mean;
}

inline double polygon_planarity(std::span<const Vec3> p) {
  const size_t n = p.size();
  if (n <= 3) return 0.0;
  if (n == 4) return quad_planarity(p[0], p[1], p[2], p[3]);
  Vec3 c = Vec3::Zero();
  for (const auto& q : p) c += q;
  c /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& q : p) cov += (q - c) * (q - c).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(cov);
  const Vec3 normal = es.eigenvectors().col(0);
  double dmax = 0, diag = 0;
  for (size_t i = 0; i < n; ++i) {
    dmax = std::max(dmax, std::abs(normal.dot(p[i] - c)));
    diag += (p[(i + 2) % n] - p[i]).norm();
  }
  diag /= static_cast<double>(n);
  return diag > 0 ? dmax / diag : 0.0;
}

// Planarity of face f of `mesh` with vertex positions `x` (any units).
inline double face_planarity(const Mesh& mesh, const Vec3* x, int f) {
  const auto fv = mesh.face_vertices(f);
  if (fv.size() <= 3) return 0.0;
  if (fv.size() == 4) return quad_planarity(x[fv[0]], x[fv[1]], x[fv[2]], x[fv[3]]);
  Vec3 buf[64];
  if (fv.size() <= 64) {
    for (size_t i = 0; i < fv.size(); ++i) buf[i] = x[fv[i]];
    return polygon_planarity(std::span<const Vec3>(buf, fv.size()));
  }
  std::vector<Vec3> v(fv.size());
  for (size_t i = 0; i < fv.size(); ++i) v[i] = x[fv[i]];
  return polygon_planarity(v);
}

}  // namespace kappa::planar
