#pragma once
// Test kit (kappa::testing): analytic references shared by tests: a least-squares
// sphere fit, the catenoid neck through two circles, and a UV sphere built in code.
#include <kappa/mesh.h>

#include <Eigen/Dense>

#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

namespace kappa::test {

// Algebraic least-squares sphere through the points: (centre, radius).
inline std::pair<Vec3, double> fit_sphere(const std::vector<Vec3>& p) {
  Eigen::MatrixXd a(p.size(), 4);
  Eigen::VectorXd b(p.size());
  for (size_t i = 0; i < p.size(); ++i) {
    a.row(i) << 2 * p[i].x(), 2 * p[i].y(), 2 * p[i].z(), 1.0;
    b[i] = p[i].squaredNorm();
  }
  const Eigen::Vector4d s = a.colPivHouseholderQr().solve(b);
  const Vec3 c = s.head<3>();
  return {c, std::sqrt(s[3] + c.squaredNorm())};
}

// Neck a of the stable catenoid r(z) = a cosh(z/a) through two circles of `radius` at
// distance `height`: a cosh(height / (2a)) = radius, the larger root.
inline double catenoid_neck(double radius, double height) {
  double a = 0.85 * radius;
  for (int i = 0; i < 100; ++i) {
    const double u = 0.5 * height / a;
    a -= (a * std::cosh(u) - radius) / (std::cosh(u) - u * std::sinh(u));
  }
  return a;
}

// Unit UV sphere about the origin: triangles at the poles, quads elsewhere, outward
// winding. An odd number of latitude bands keeps every vertex off the equator.
inline PolygonSoup uv_sphere(int bands = 15, int segments = 32) {
  PolygonSoup s;
  s.points.push_back({0, 0, 1});
  for (int i = 1; i < bands; ++i)
    for (int j = 0; j < segments; ++j) {
      const double th = std::numbers::pi * i / bands, ph = 2 * std::numbers::pi * j / segments;
      s.points.push_back({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
    }
  s.points.push_back({0, 0, -1});
  const int south = static_cast<int>(s.points.size()) - 1;
  auto ring = [&](int i, int j) { return 1 + (i - 1) * segments + (j % segments); };
  for (int j = 0; j < segments; ++j) s.add_face({0, ring(1, j), ring(1, j + 1)});
  for (int i = 1; i + 1 < bands; ++i)
    for (int j = 0; j < segments; ++j) s.add_face({ring(i, j), ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)});
  for (int j = 0; j < segments; ++j) s.add_face({south, ring(bands - 1, j + 1), ring(bands - 1, j)});
  return s;
}

}  // namespace kappa::test
