// Per-vertex curvature: the calibrated discrete shape operator (thesis (4.5)) and the
// osculating paraboloid (thesis 2.2.4). See kappa/curvature.h and docs/curvature.md.
#include <kappa/curvature.h>

#include <kappa/error.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/QR>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace kappa {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

bool is_interior(const Mesh& mesh, int v) { return !mesh.is_boundary_vertex(v) && !mesh.is_isolated_vertex(v); }

// Any unit vector orthogonal to the unit vector n.
Vec3 some_tangent(const Vec3& n) {
  const Vec3 a = std::abs(n.x()) < 0.6 ? Vec3::UnitX() : (std::abs(n.y()) < 0.6 ? Vec3::UnitY() : Vec3::UnitZ());
  return (a - a.dot(n) * n).normalized();
}

// The vertices within `rings` rings of v (v itself excluded), one-ring first.
void gather_neighbourhood(const Mesh& mesh, int v, int rings, std::vector<int>& out) {
  out.clear();
  for (int j : mesh.vertex_neighbors(v)) out.push_back(j);
  if (rings < 2) return;
  const size_t first = out.size();
  for (size_t k = 0; k < first; ++k)
    for (int j : mesh.vertex_neighbors(out[k]))
      if (j != v && std::find(out.begin(), out.end(), j) == out.end()) out.push_back(j);
}

}  // namespace

namespace {

// N_i = kShapeOperatorCalibration sym(sum_e c_e (v_i - v_j)^T), c_e = n_s x n_t of the unit
// face normals normal(f); 0 at boundary and isolated vertices.
template <class Normal>
Eigen::Matrix3d numerator(const Mesh& mesh, const Vec3* positions, int vertex, const Normal& normal) {
  Eigen::Matrix3d w = Eigen::Matrix3d::Zero();
  if (!is_interior(mesh, vertex)) return w;
  const Vec3& vi = positions[vertex];
  for (int h : mesh.vertex_out_halfedges(vertex)) {  // h: v_i -> v_j
    const int t = Mesh::twin(h);                      // t: v_j -> v_i
    const int fs = mesh.face(t), ft = mesh.face(h);
    if (fs < 0 || ft < 0) continue;  // cannot happen at an interior vertex
    const Vec3 c = normal(fs).cross(normal(ft));
    w.noalias() += c * (vi - positions[mesh.to(h)]).transpose();
  }
  return kShapeOperatorCalibration * 0.5 * (w + w.transpose());
}

}  // namespace

Eigen::Matrix3d shape_operator(const Mesh& mesh, const Vec3* positions, const GeometryCache& g, int vertex) {
  const double area = g.vertex_area[vertex];
  if (!(area > 0)) return Eigen::Matrix3d::Zero();
  return numerator(mesh, positions, vertex, [&](int f) -> const Vec3& { return g.face_normal[f]; }) / area;
}

Eigen::Matrix3d shape_operator_numerator(const Mesh& mesh, const Vec3* positions, int vertex) {
  return numerator(mesh, positions, vertex,
                   [&](int f) -> Vec3 { return face_vector_area2(mesh, positions, f).normalized(); });
}

namespace {

// The tangent block (xx, xy, yy) in (t1, t2) of N_i = (1/2) sym(sum_e c_e (v_i - v_j)^T)
// when every vertex of the star of v_i is lifted to the height z = height(x) over its
// tangential position x, to first order in the heights (face normals by Newell; the
// Newell vector's tangent part is linear in the heights, its normal part does not depend
// on them). A linear height field gives 0. False where a face of the star folds over in
// the projection.
template <class Height>
bool star_response(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1, const Vec3& t2,
                   const Height& height, Eigen::Vector3d& out) {
  const Vec3& vi = positions[vertex];
  auto tangential = [&](int j) {
    const Vec3 d = positions[j] - vi;
    return Eigen::Vector2d(d.dot(t1), d.dot(t2));
  };
  // Tangent part of the unit face normal to first order: (Nx, Ny) / Nz of the Newell
  // vector of the lifted face.
  auto face_slope = [&](int f) -> std::optional<Eigen::Vector2d> {
    double nx = 0, ny = 0, nz = 0;
    const auto fv = mesh.face_vertices(f);
    const size_t k = fv.size();
    for (size_t a = 0; a < k; ++a) {
      const Eigen::Vector2d p = tangential(fv[a]), q = tangential(fv[(a + 1) % k]);
      const double zp = height(p), zq = height(q);
      nx += p.y() * zq - zp * q.y();
      ny += zp * q.x() - p.x() * zq;
      nz += p.x() * q.y() - q.x() * p.y();
    }
    if (!(nz > 0)) return std::nullopt;
    return Eigen::Vector2d(nx / nz, ny / nz);
  };
  double xx = 0, xy = 0, yy = 0;
  for (int h : mesh.vertex_out_halfedges(vertex)) {  // h: v_i -> v_j, t: v_j -> v_i
    const int t = Mesh::twin(h);
    const auto at = face_slope(mesh.face(t)), ah = face_slope(mesh.face(h));
    if (!at || !ah) return false;
    // c = n_face(t) x n_face(h) = n x (a_h - a_t) to first order, a = -(slope) in (t1, t2).
    const Eigen::Vector2d d = -(*ah) + *at;  // a_h - a_t
    const Eigen::Vector2d c(-d.y(), d.x());  // n x (d.x t1 + d.y t2) = d.x t2 - d.y t1
    const Eigen::Vector2d e = -tangential(mesh.to(h));
    xx += 0.5 * c.x() * e.x();
    xy += 0.25 * (c.x() * e.y() + c.y() * e.x());
    yy += 0.5 * c.y() * e.y();
  }
  out << xx, xy, yy;
  return out.allFinite();
}

}  // namespace

bool shape_operator_quadratic_map(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1,
                                  const Vec3& t2, const Vec3& n, Eigen::Matrix3d& m) {
  (void)n;
  if (!is_interior(mesh, vertex)) return false;
  Eigen::Matrix3d out;
  const Eigen::Matrix2d basis[3] = {(Eigen::Matrix2d() << 1, 0, 0, 0).finished(),
                                    (Eigen::Matrix2d() << 0, 1, 1, 0).finished(),
                                    (Eigen::Matrix2d() << 0, 0, 0, 1).finished()};
  for (int col = 0; col < 3; ++col) {
    const Eigen::Matrix2d& w = basis[col];
    const Eigen::Matrix2d s = w.trace() * Eigen::Matrix2d::Identity() - w;
    Eigen::Vector3d column;
    if (!star_response(
            mesh, positions, vertex, t1, t2, [&](const Eigen::Vector2d& p) { return 0.5 * p.dot(s * p); }, column))
      return false;
    out.col(col) = column;
  }
  m = out;
  return true;
}

bool shape_operator_cubic_response(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1,
                                   const Vec3& t2, const Vec3& n, Eigen::Vector3d& response,
                                   Eigen::Vector3d* fitted) {
  if (!is_interior(mesh, vertex)) return false;
  // The vertices of the faces around the vertex, and of the faces around those: the
  // 2-ring on a triangle mesh, and on a quad mesh also the diagonal neighbours (the edge
  // 2-ring of a regular quad star has 12 vertices on 5 lines, too few for a cubic).
  std::vector<int> nb;
  auto add_face_ring = [&](int v) {
    for (int h : mesh.vertex_out_halfedges(v)) {
      const int f = mesh.face(h);
      if (f < 0) continue;
      for (int j : mesh.face_vertices(f))
        if (j != vertex && std::find(nb.begin(), nb.end(), j) == nb.end()) nb.push_back(j);
    }
  };
  add_face_ring(vertex);
  size_t ring_begin = 0;
  auto grow = [&] {
    const size_t end = nb.size();
    for (size_t k = ring_begin; k < end; ++k) add_face_ring(nb[k]);
    ring_begin = end;
  };
  grow();  // two rings
  constexpr int kUnknowns = 9;
  const Vec3& p = positions[vertex];
  double h = 0;
  Eigen::Matrix<double, kUnknowns, 1> c;
  // z / h = a x + b y + (quadratic) + (cubic) in the coordinates scaled by h, least
  // squares; where two rings do not determine the cubic (too few vertices, or they lie on
  // too few lines), one ring more.
  auto fit = [&]() -> bool {
    if (static_cast<int>(nb.size()) < kUnknowns + 3) return false;
    h = 0;
    for (int j : nb) h += (positions[j] - p).norm();
    h /= static_cast<double>(nb.size());
    if (!(h > 0)) return false;
    Eigen::Matrix<double, Eigen::Dynamic, kUnknowns> a(static_cast<Eigen::Index>(nb.size()), kUnknowns);
    Eigen::VectorXd z(static_cast<Eigen::Index>(nb.size()));
    for (size_t k = 0; k < nb.size(); ++k) {
      const Vec3 q = (positions[nb[k]] - p) / h;
      const double x = q.dot(t1), y = q.dot(t2);
      a.row(static_cast<Eigen::Index>(k)) << x, y, x * x, x * y, y * y, x * x * x, x * x * y, x * y * y, y * y * y;
      z(static_cast<Eigen::Index>(k)) = q.dot(n);
    }
    Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
    qr.setThreshold(1e-8);
    if (qr.rank() < kUnknowns) return false;
    c = qr.solve(z);
    return c.allFinite();
  };
  if (!fit()) {
    grow();
    if (!fit()) return false;
  }
  if (fitted) {
    // z = h f(x / h): a quadratic coefficient c becomes c / h; S = -Hessian(z).
    const double sxx = -2 * c(2) / h, sxy = -c(3) / h, syy = -2 * c(4) / h;
    *fitted << syy, -sxy, sxx;  // trace(S) I - S
  }
  const double s = 1.0 / (h * h);  // z = h f(x / h): a cubic coefficient c becomes c / h^2
  const double c30 = c(5) * s, c21 = c(6) * s, c12 = c(7) * s, c03 = c(8) * s;
  // The quadratic map lifts z = +1/2 x^T S x for the operator of S, while a surface with
  // that operator lies at z = -1/2 x^T S x (a sphere below its tangent plane): N_t = L(-z)
  // for the actual heights z, so the cubic part enters with the opposite sign.
  return star_response(
      mesh, positions, vertex, t1, t2,
      [&](const Eigen::Vector2d& x) {
        const double u = x.x(), v = x.y();
        return -(c30 * u * u * u + c21 * u * u * v + c12 * u * v * v + c03 * v * v * v);
      },
      response);
}

// curvature_shape_operator: shape_operator_calibration.cpp (it shares the calibration
// with the shape_operator term).

std::vector<VertexCurvature> curvature_paraboloid(const Mesh& mesh, const std::vector<Vec3>& positions, int rings) {
  const int nv = mesh.num_vertices();
  if (static_cast<int>(positions.size()) != nv)
    throw InputError("curvature_paraboloid: positions and mesh differ in vertex count");
  if (rings != 1 && rings != 2) throw InputError("curvature_paraboloid: rings must be 1 or 2");
  GeometryCache g;
  g.update(mesh, positions.data());
  std::vector<VertexCurvature> out(nv);
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 256), [&](const tbb::blocked_range<int>& r) {
    std::vector<int> nb;
    Eigen::Matrix<double, Eigen::Dynamic, 5> a;
    Eigen::VectorXd z;
    for (int v = r.begin(); v != r.end(); ++v) {
      VertexCurvature& c = out[v];
      if (!is_interior(mesh, v)) continue;
      const Vec3 n = g.vertex_normal[v];
      if (n.squaredNorm() == 0) continue;
      gather_neighbourhood(mesh, v, mesh.valence(v) < 5 ? 2 : rings, nb);
      if (nb.size() < 5) continue;
      const Vec3 t1 = some_tangent(n), t2 = n.cross(t1);
      const Vec3& p = positions[v];
      // Scale by the mean neighbour distance so the least-squares matrix is well scaled;
      // in scaled units the quadratic coefficients are a h, the linear ones unchanged.
      double h = 0;
      for (int j : nb) h += (positions[j] - p).norm();
      h /= static_cast<double>(nb.size());
      if (!(h > 0)) continue;
      a.resize(static_cast<Eigen::Index>(nb.size()), 5);
      z.resize(static_cast<Eigen::Index>(nb.size()));
      for (size_t k = 0; k < nb.size(); ++k) {
        const Vec3 q = (positions[nb[k]] - p) / h;
        const double x = q.dot(t1), y = q.dot(t2);
        a.row(static_cast<Eigen::Index>(k)) << x * x, x * y, y * y, x, y;
        z(static_cast<Eigen::Index>(k)) = q.dot(n);
      }
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
      qr.setThreshold(1e-10);
      if (qr.rank() < 5) continue;
      const Eigen::Matrix<double, 5, 1> s = qr.solve(z);
      const double ca = s(0) / h, cb = s(1) / h, cc = s(2) / h, fx = s(3), fy = s(4);
      // Graph (x, y, f(x, y)) at the origin: X_x = (1, 0, fx), X_y = (0, 1, fy), upward
      // unit normal N = (-fx, -fy, 1) / w, II = Hess(f) / w.
      const double w = std::sqrt(1 + fx * fx + fy * fy);
      Eigen::Matrix2d first, second;
      first << 1 + fx * fx, fx * fy, fx * fy, 1 + fy * fy;
      second << 2 * ca, cb, cb, 2 * cc;
      second /= w;
      if (!second.allFinite()) continue;
      Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::Matrix2d> es(second, first);
      if (es.info() != Eigen::Success) continue;
      // The eigenvalues lambda of II u = lambda I u are the curvatures measured against
      // the upward normal with the opposite sign of ours (a sphere below its tangent
      // plane has lambda = -1/R): k = -lambda, so k1 = -lambda_min.
      const Vec3 xu = t1 + fx * n, xv = t2 + fy * n;
      const Vec3 normal = ((n - fx * t1 - fy * t2) / w).normalized();
      const Vec3 d1 = (es.eigenvectors()(0, 0) * xu + es.eigenvectors()(1, 0) * xv).normalized();
      c.k1 = -es.eigenvalues()(0);
      c.k2 = -es.eigenvalues()(1);
      c.normal = normal;
      c.d1 = d1;
      c.d2 = normal.cross(d1);
      c.valid = std::isfinite(c.k1) && std::isfinite(c.k2) && d1.allFinite();
    }
  });
  return out;
}

CurvatureSummary summarize(const std::vector<double>& values, const std::vector<VertexCurvature>& c) {
  std::vector<double> x;
  x.reserve(values.size());
  double sum_abs = 0;
  for (size_t v = 0; v < values.size() && v < c.size(); ++v)
    if (c[v].valid && std::isfinite(values[v])) {
      x.push_back(values[v]);
      sum_abs += std::abs(values[v]);
    }
  CurvatureSummary s{kNaN, kNaN, kNaN, kNaN, static_cast<int>(x.size())};
  if (x.empty()) return s;
  std::sort(x.begin(), x.end());
  const size_t m = x.size() / 2;
  s.min = x.front();
  s.max = x.back();
  s.median = x.size() % 2 ? x[m] : 0.5 * (x[m - 1] + x[m]);
  s.mean_abs = sum_abs / static_cast<double>(x.size());
  return s;
}

const std::vector<std::string>& paraboloid_estimate_quantities() {
  static const std::vector<std::string> names = {"H", "H-c", "K", "K-c", "willmore", "abs"};
  return names;
}

TargetQuantity target_quantity(const std::string& name, double parameter) {
  const auto& names = paraboloid_estimate_quantities();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) {
    std::string valid;
    for (const auto& n : names) valid += (valid.empty() ? "" : ", ") + n;
    throw InputError("unknown estimate quantity '" + name + "'; valid: " + valid);
  }
  TargetQuantity q{name, parameter, {}};
  switch (it - names.begin()) {
    case 0: q.value = [](const VertexCurvature& k) { return std::abs(k.H()); }; break;
    case 1: q.value = [parameter](const VertexCurvature& k) { return std::abs(k.H() - parameter); }; break;
    case 2: q.value = [](const VertexCurvature& k) { return std::abs(k.K()); }; break;
    case 3: q.value = [parameter](const VertexCurvature& k) { return std::abs(k.K() - parameter); }; break;
    case 4: q.value = [](const VertexCurvature& k) { return 0.25 * (k.k1 - k.k2) * (k.k1 - k.k2); }; break;
    default: q.value = [](const VertexCurvature& k) { return std::abs(k.k1) + std::abs(k.k2); }; break;
  }
  return q;
}

double mean_curvature_quantity(const std::vector<VertexCurvature>& c, const TargetQuantity& q) {
  double sum = 0;
  int count = 0;
  for (const auto& k : c) {
    if (!k.valid) continue;
    sum += q.value(k);
    ++count;
  }
  return count ? sum / count : kNaN;
}

double mean_curvature_quantity(const std::vector<VertexCurvature>& c, const std::string& quantity,
                               double parameter) {
  return mean_curvature_quantity(c, target_quantity(quantity, parameter));
}

double paraboloid_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions, const std::string& quantity,
                                  double parameter) {
  const TargetQuantity q = target_quantity(quantity, parameter);  // unknown quantities fail before the fit
  return mean_curvature_quantity(curvature_paraboloid(mesh, positions, 1), q);
}

}  // namespace kappa
