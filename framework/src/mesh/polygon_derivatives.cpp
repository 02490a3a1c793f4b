// Exact area and cone-volume derivatives of polygons (kappa/geometry.h): the second-order
// models of the area and volume energies (Newton steps of minimal and CMC surfaces).
#include <kappa/geometry.h>

#include <Eigen/Core>

#include <cmath>
#include <vector>

namespace kappa {

namespace {

using Mat3 = Eigen::Matrix3d;

Mat3 cross_matrix(const Vec3& w) {
  Mat3 m;
  m << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return m;
}

Vec3 newell(std::span<const Vec3> p) {
  Vec3 n = Vec3::Zero();
  const size_t d = p.size();
  for (size_t k = 0; k < d; ++k) n += p[k].cross(p[(k + 1) % d]);
  return n;
}

// w_k = p_{k+1} - p_{k-1}: dN = sum_k -[w_k]x dp_k.
Vec3 neighbour_difference(std::span<const Vec3> p, size_t k) {
  const size_t d = p.size();
  return p[(k + 1) % d] - p[(k + d - 1) % d];
}

}  // namespace

double polygon_area_derivatives(std::span<const Vec3> p, double* gradient, double* hessian) {
  const size_t d = p.size();
  const Vec3 big_n = newell(p);
  const double len = big_n.norm();
  const int m = static_cast<int>(3 * d);
  if (gradient) std::fill(gradient, gradient + m, 0.0);
  if (hessian) std::fill(hessian, hessian + m * m, 0.0);
  if (!(len > 0)) return 0.0;
  const Vec3 n = big_n / len;
  if (gradient)
    for (size_t k = 0; k < d; ++k) {
      const Vec3 g = 0.5 * neighbour_difference(p, k).cross(n);
      for (int c = 0; c < 3; ++c) gradient[3 * k + c] = g[c];
    }
  if (hessian) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> h(hessian, m, m);
    const Mat3 proj = (Mat3::Identity() - n * n.transpose()) / len;
    std::vector<Mat3> g(d);  // dN / dp_k
    for (size_t k = 0; k < d; ++k) g[k] = -cross_matrix(neighbour_difference(p, k));
    for (size_t a = 0; a < d; ++a)
      for (size_t b = a; b < d; ++b) {
        Mat3 block = 0.5 * g[a].transpose() * proj * g[b];
        if (b == (a + 1) % d) block -= 0.5 * cross_matrix(n);
        if (a == (b + 1) % d) block += 0.5 * cross_matrix(n);
        h.block<3, 3>(3 * a, 3 * b) = block;
        if (b != a) h.block<3, 3>(3 * b, 3 * a) = block.transpose();
      }
  }
  return 0.5 * len;
}

double polygon_cone_volume_derivatives(std::span<const Vec3> p, const Vec3& o, double* gradient, double* hessian) {
  const size_t d = p.size();
  const double inv_d = 1.0 / static_cast<double>(d);
  const Vec3 big_n = newell(p);
  Vec3 c = Vec3::Zero();
  for (const Vec3& q : p) c += q;
  c *= inv_d;
  const Vec3 u = c - o;
  const int m = static_cast<int>(3 * d);
  if (gradient)
    for (size_t k = 0; k < d; ++k) {
      const Vec3 g = (neighbour_difference(p, k).cross(u) + big_n * inv_d) / 6.0;
      for (int i = 0; i < 3; ++i) gradient[3 * k + i] = g[i];
    }
  if (hessian) {
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> h(hessian, m, m);
    std::vector<Mat3> wx(d);
    for (size_t k = 0; k < d; ++k) wx[k] = cross_matrix(neighbour_difference(p, k));
    const Mat3 ux = cross_matrix(u);
    for (size_t a = 0; a < d; ++a)
      for (size_t b = 0; b < d; ++b) {
        Mat3 block = (wx[a] - wx[b]) * inv_d;
        if (b == (a + 1) % d) block -= ux;
        if (b == (a + d - 1) % d) block += ux;
        h.block<3, 3>(3 * a, 3 * b) = block / 6.0;
      }
  }
  return big_n.dot(u) / 6.0;
}

}  // namespace kappa
