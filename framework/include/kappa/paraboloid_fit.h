#pragma once
// The osculating-paraboloid shape operator of one vertex as a function of the positions
// of its neighbourhood, written once over the scalar type so that the curvature classes
// differentiate it exactly (kappa/autodiff.h) and kappa curvature evaluates the same
// function with doubles (docs/curvature.md, "The osculating paraboloid").
//
// Input: the vertex's position p[0] and its neighbours p[1..m] (the one-ring, widened to
// the two-ring where the one-ring has fewer than 5 vertices), and the corners of the
// faces around the vertex as index triples into p (a fan per polygon), which define the
// area-weighted vertex normal and the barycentric vertex area.
// In the frame (t1, t2, n) of that normal, the neighbours are fitted in the least-squares
// sense by z = a x^2 + b x y + c y^2 + d x + e y; with the first fundamental form
// I = [[1 + d^2, d e], [d e, 1 + e^2]] and the second II = [[2a, b], [b, 2c]] / w,
// w = sqrt(1 + d^2 + e^2), the shape operator in an orthonormal frame of the fitted
// tangent plane is S = -I^(-1/2) II I^(-1/2) (symmetric; eigenvalues k1 >= k2 with the
// sign convention of kappa/curvature.h: a sphere with outward normals has S = I / R).
#include <kappa/export.h>
#include <kappa/autodiff.h>

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <span>
#include <vector>

namespace kappa {

template <class T>
struct FittedShapeOperator {
  T s00{}, s01{}, s11{};  // S in an orthonormal tangent frame
  T area{};               // barycentric vertex area (sum over the faces of area / 3)
  bool valid = false;     // false: the fit is rank deficient (fewer than 5 independent points)
  T trace() const { return s00 + s11; }
  T det() const { return s00 * s11 - s01 * s01; }
};

namespace detail {

template <class T> using V3 = std::array<T, 3>;
template <class T> V3<T> sub(const V3<T>& a, const V3<T>& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
template <class T> V3<T> cross(const V3<T>& a, const V3<T>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
template <class T> T dot(const V3<T>& a, const V3<T>& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Solves the symmetric positive definite 5 x 5 system m s = r in place (Cholesky).
template <class T> bool solve5(std::array<T, 25>& m, std::array<T, 5>& r) {
  using std::sqrt;
  for (int j = 0; j < 5; ++j) {
    T d = m[5 * j + j];
    for (int k = 0; k < j; ++k) d -= m[5 * j + k] * m[5 * j + k];
    if (!(value(d) > 1e-14)) return false;
    const T l = sqrt(d);
    m[5 * j + j] = l;
    for (int i = j + 1; i < 5; ++i) {
      T v = m[5 * i + j];
      for (int k = 0; k < j; ++k) v -= m[5 * i + k] * m[5 * j + k];
      m[5 * i + j] = v / l;
    }
  }
  for (int i = 0; i < 5; ++i) {
    for (int k = 0; k < i; ++k) r[i] -= m[5 * i + k] * r[k];
    r[i] = r[i] / m[5 * i + i];
  }
  for (int i = 4; i >= 0; --i) {
    for (int k = i + 1; k < 5; ++k) r[i] -= m[5 * k + i] * r[k];
    r[i] = r[i] / m[5 * i + i];
  }
  return true;
}

}  // namespace detail

// p: positions (p[0] the vertex), fan: triangles of the faces around p[0] as indices
// into p (area-weighted normal and area), fit: indices into p of the fitted neighbours.
template <class T>
FittedShapeOperator<T> fit_shape_operator(std::span<const detail::V3<T>> p, std::span<const std::array<int, 3>> fan,
                                          std::span<const int> fit) {
  using namespace detail;
  using std::sqrt;
  FittedShapeOperator<T> out;
  V3<T> n{T(0), T(0), T(0)};
  T area(0);
  for (const auto& t : fan) {
    const V3<T> c = cross(sub(p[t[1]], p[t[0]]), sub(p[t[2]], p[t[0]]));
    for (int i = 0; i < 3; ++i) n[i] += c[i];
    area += sqrt(dot(c, c)) * (1.0 / 6.0);
  }
  const T nn = sqrt(dot(n, n));
  if (!(value(nn) > 0) || fit.size() < 5) return out;
  for (auto& v : n) v = v / nn;
  // A tangent basis: a fixed axis projected (the choice does not change any invariant).
  const double ax = std::abs(value(n[0])), ay = std::abs(value(n[1]));
  V3<T> a = ax < 0.6 ? V3<T>{T(1), T(0), T(0)} : (ay < 0.6 ? V3<T>{T(0), T(1), T(0)} : V3<T>{T(0), T(0), T(1)});
  const T an = dot(a, n);
  V3<T> t1{a[0] - an * n[0], a[1] - an * n[1], a[2] - an * n[2]};
  const T tl = sqrt(dot(t1, t1));
  for (auto& v : t1) v = v / tl;
  const V3<T> t2 = cross(n, t1);
  // Scale by the mean neighbour distance (conditioning only: the fit does not depend on it).
  double h = 0;
  for (int k : fit) {
    const V3<T> d = sub(p[k], p[0]);
    h += std::sqrt(value(dot(d, d)));
  }
  h /= static_cast<double>(fit.size());
  if (!(h > 0)) return out;
  std::array<T, 25> m{};
  std::array<T, 5> r{};
  for (int k : fit) {
    const V3<T> d = sub(p[k], p[0]);
    const T x = dot(d, t1) / h, y = dot(d, t2) / h, z = dot(d, n) / h;
    const std::array<T, 5> row{x * x, x * y, y * y, x, y};
    for (int i = 0; i < 5; ++i) {
      r[i] += row[i] * z;
      for (int j = 0; j <= i; ++j) m[5 * i + j] += row[i] * row[j];
    }
  }
  for (int i = 0; i < 5; ++i)
    for (int j = i + 1; j < 5; ++j) m[5 * i + j] = m[5 * j + i];
  if (!solve5(m, r)) return out;
  const T ca = r[0] / h, cb = r[1] / h, cc = r[2] / h, fx = r[3], fy = r[4];
  const T w = sqrt(1.0 + fx * fx + fy * fy);
  // I^(1/2) of the 2 x 2 first fundamental form: (I + sqrt(det) E) / sqrt(trace + 2 sqrt(det)).
  const T i00 = 1.0 + fx * fx, i01 = fx * fy, i11 = 1.0 + fy * fy;
  const T sd = sqrt(i00 * i11 - i01 * i01), st = sqrt(i00 + i11 + 2.0 * sd);
  const T q00 = (i00 + sd) / st, q01 = i01 / st, q11 = (i11 + sd) / st;
  const T qdet = q00 * q11 - q01 * q01;
  const T u00 = q11 / qdet, u01 = -q01 / qdet, u11 = q00 / qdet;  // I^(-1/2)
  const T h00 = 2.0 * ca / w, h01 = cb / w, h11 = 2.0 * cc / w;  // II
  // S = -U II U, U symmetric.
  const T a00 = h00 * u00 + h01 * u01, a01 = h00 * u01 + h01 * u11;
  const T a10 = h01 * u00 + h11 * u01, a11 = h01 * u01 + h11 * u11;
  out.s00 = -(u00 * a00 + u01 * a10);
  out.s01 = -(u00 * a01 + u01 * a11);
  out.s11 = -(u01 * a01 + u11 * a11);
  out.area = area;
  out.valid = true;
  return out;
}

// The neighbourhood of vertex v as fit_shape_operator wants it: `vertices` (v first, then
// the one-ring, then the two-ring where the one-ring has fewer than 5 vertices), `fan`
// (the faces around v as triangles, indices into `vertices`), `fit` (indices of the
// fitted neighbours). Returns false for boundary and isolated vertices.
class Mesh;
KAPPA_API bool paraboloid_neighbourhood(const Mesh& mesh, int v, int rings, std::vector<int>& vertices,
                              std::vector<std::array<int, 3>>& fan, std::vector<int>& fit);

}  // namespace kappa
