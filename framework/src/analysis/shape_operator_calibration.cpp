// The calibration of the edge-based shape operator W (thesis (4.5)) at one vertex, shared
// by the shape_operator term of plugins/shape_operator and curvature_shape_operator()
// (`kappa curvature --method shape-operator`). Derivation and measurements:
// docs/curvature.md, "The quadratic calibration" and "The cubic correction".
#include <kappa/curvature.h>

#include <kappa/error.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

namespace kappa {

namespace {

// The tangent entries (xx, xy, yy) as orthonormal coordinates of a symmetric 2x2 matrix
// (xx, sqrt(2) xy, yy): a rotation of the tangent frame acts on them by an orthogonal
// 3x3 matrix, so the singular values and the blend below do not depend on the frame.
const Eigen::Vector3d kOrthonormal(1.0, std::sqrt(2.0), 1.0);

// A height direction for the quadratic map at `vertex`: `n` if every face of the star has
// a positive projected area on the plane of n; else the direction b that maximises the
// smallest cosine between b and the unit face normals of the star, found as the point p
// of least norm in the convex hull of those normals (then b = p / |p| and every cosine is
// at least |p|); false if that hull contains the origin (no direction unfolds the star) or
// a face has no normal. The point is found by Frank-Wolfe steps with exact line search
// (Gilbert's algorithm); the stars are small, so a fixed number of steps suffices.
bool unfolded_direction(const Mesh& mesh, const Vec3* positions, int vertex, Vec3& n) {
  constexpr int kSteps = 2000;
  Vec3 small[32];
  std::vector<Vec3> large;
  Vec3* normals = small;
  const int valence = mesh.valence(vertex);
  if (valence > 32) {
    large.resize(valence);
    normals = large.data();
  }
  int k = 0;
  double lowest = INFINITY;
  for (int h : mesh.vertex_out_halfedges(vertex)) {
    const int f = mesh.face(h);
    if (f < 0) return false;
    const Vec3 a = face_vector_area2(mesh, positions, f);
    const double length = a.norm();
    if (!(length > 0) || !std::isfinite(length)) return false;
    normals[k] = a / length;
    lowest = std::min(lowest, normals[k].dot(n));
    ++k;
  }
  if (lowest > 0) return true;
  Vec3 p = Vec3::Zero();
  for (int i = 0; i < k; ++i) p += normals[i];
  p /= k;
  for (int step = 0; step < kSteps; ++step) {
    int worst = 0;
    for (int i = 1; i < k; ++i)
      if (normals[i].dot(p) < normals[worst].dot(p)) worst = i;
    const Vec3 d = normals[worst] - p;
    const double dd = d.squaredNorm();
    if (!(dd > 1e-30)) break;
    p += std::clamp(-p.dot(d) / dd, 0.0, 1.0) * d;
  }
  if (!(p.norm() > 1e-9)) return false;
  const Vec3 b = p.normalized();
  for (int i = 0; i < k; ++i)
    if (!(normals[i].dot(b) > 0)) return false;
  n = b;
  return true;
}

}  // namespace

ShapeOperatorCalibrationRows shape_operator_calibration(const Mesh& mesh, const Vec3* positions, int vertex,
                                                        double area, const Vec3& t1, const Vec3& t2, const Vec3& n,
                                                        ShapeOperatorCalibration calibration) {
  ShapeOperatorCalibrationRows r;
  r.lhs = area * Eigen::Matrix3d::Identity();
  r.rhs = Eigen::Matrix3d::Identity();
  r.t1 = t1;
  r.t2 = t2;
  r.normal = n;
  if (calibration == ShapeOperatorCalibration::area) return r;
  Vec3 height = n;
  if (!(area > 0) || !is_interior_vertex(mesh, vertex) || !unfolded_direction(mesh, positions, vertex, height)) {
    r.area_fallback = true;
    return r;
  }
  if (height != n) {
    r.tilted = true;
    r.normal = height;
    tangent_basis(height, r.t1, r.t2);
  }
  Eigen::Matrix3d m;
  if (!shape_operator_quadratic_map(mesh, positions, vertex, r.t1, r.t2, r.normal, m)) {
    r.area_fallback = true;
    r.tilted = false;
    r.t1 = t1;
    r.t2 = t2;
    r.normal = n;
    return r;
  }
  // In orthonormal coordinates: mo = D m D^-1, D = diag(kOrthonormal), and its singular
  // value decomposition mo = U diag(s) V^T.
  const Eigen::Matrix3d d = kOrthonormal.asDiagonal(), d_inv = kOrthonormal.cwiseInverse().asDiagonal();
  const Eigen::Matrix3d mo = d * m * d_inv;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd;
  svd.compute(mo, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();  // descending
  r.smallest_singular_value = s(2) / area;
  // W_t = P N_t + Q T_t with P = sum_k f_k / s_k v_k u_k^T and Q = sum_k (1 - f_k) v_k v_k^T:
  // the exact solution mo^-1 N in every direction the star sees well (s_k >= tau A: f_k =
  // 1) and, below that, a blend with the target T of the same component, f_k = (s_k / (tau
  // A))^2, so that a direction the star cannot see at all (s_k = 0: a valence-4 star has
  // one, a valence-3 star two) takes the target's value. Continuous in m. The target is
  // the neighbours' mean operator: the area value N_t / A (the rule before) is off by
  // O(1) in such a direction whatever the resolution, the neighbours' operator by O(h)
  // (docs/curvature.md, "Weak and folded stars").
  const double tau = kShapeOperatorWeakStar * area;
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero(), q = Eigen::Matrix3d::Zero();
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = svd.matrixU().col(k), v = svd.matrixV().col(k);
    if (s(k) >= tau) {
      p += v * u.transpose() / s(k);
    } else {
      const double f = (s(k) / tau) * (s(k) / tau);
      p += (s(k) / (tau * tau)) * v * u.transpose();
      q += (1 - f) * v * v.transpose();
    }
  }
  // Rows A W_t = A P N_t + A Q T_t, back in the (xx, xy, yy) entries: a regular star
  // (m = A I) gives P = I / A, Q = 0, the area rows.
  Eigen::Matrix3d rhs = area * d_inv * p * d, blend = d_inv * q * d;
  bool has_target = false;
  for (int j : mesh.vertex_neighbors(vertex)) has_target = has_target || is_interior_vertex(mesh, j);
  if (!has_target) {  // no neighbour operator: the area value N_t / A as the target
    rhs += blend;
    blend.setZero();
  }
  if (!rhs.allFinite() || !blend.allFinite()) {
    r.area_fallback = true;
    r.tilted = false;
    r.t1 = t1;
    r.t2 = t2;
    r.normal = n;
    return r;
  }
  r.rhs = rhs;
  r.blend = blend;
  if (calibration == ShapeOperatorCalibration::cubic) {
    Eigen::Vector3d cubic, fitted;
    if (shape_operator_cubic_response(mesh, positions, vertex, r.t1, r.t2, r.normal, cubic, &fitted)) {
      // The correction is a first-order term: on a star that resolves the surface it is a
      // few percent of N_t at most (under 2% on the generated meshes of kappa bench
      // curvature from 2k vertices), while on stars that do not (thin features of coarse
      // meshes) the cubic fit extrapolates. Cap it at kShapeOperatorCubicCap of |N_t|
      // (orthonormal coordinates), scaling it down continuously.
      const Eigen::Matrix3d n = shape_operator_numerator(mesh, positions, vertex);
      const Eigen::Vector3d nt(r.t1.dot(n * r.t1), r.t1.dot(n * r.t2), r.t2.dot(n * r.t2));
      const double nt_norm = nt.cwiseProduct(kOrthonormal).norm();
      const double c_norm = cubic.cwiseProduct(kOrthonormal).norm();
      const double limit = kShapeOperatorCubicCap * nt_norm;
      if (c_norm > limit) {
        cubic *= c_norm > 0 ? limit / c_norm : 0.0;
        r.cubic_capped = true;
      }
      r.cubic = cubic;
      r.has_cubic = true;
      // Where the star resolves the surface (the correction not capped), the fit's own
      // operator is a second-order target for the directions a weak star cannot see; the
      // neighbours' mean is only first order there (docs/curvature.md, "The cubic
      // correction").
      if (!r.cubic_capped && !r.blend.isZero(0)) {
        r.fit_target = fitted;
        r.has_fit_target = true;
      }
    }
  }
  return r;
}

bool shape_operator_blend_target(const Mesh& mesh, const double* w, int vertex, Eigen::Matrix3d& target) {
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero();
  int count = 0;
  for (int j : mesh.vertex_neighbors(vertex)) {
    if (!is_interior_vertex(mesh, j)) continue;
    sum += Eigen::Map<const Eigen::Matrix<double, 6, 1>>(w + 6 * static_cast<size_t>(j));
    ++count;
  }
  if (count == 0) return false;
  sum /= count;
  target << sum(0), sum(3), sum(4), sum(3), sum(1), sum(5), sum(4), sum(5), sum(2);
  return true;
}

int shape_operator_blend_fixed_point(const Mesh& mesh, const std::vector<int>& weak, double* w,
                                     const std::function<void(int, const Eigen::Matrix3d&)>& solve) {
  constexpr int kSweeps = 200;
  constexpr double kTolerance = 1e-12;
  if (weak.empty()) return 0;
  double scale = 0;
  for (int v = 0; v < mesh.num_vertices(); ++v)
    for (int i = 0; i < 6; ++i) scale = std::max(scale, std::abs(w[6 * static_cast<size_t>(v) + i]));
  int sweep = 0;
  while (sweep < kSweeps) {
    ++sweep;
    double change = 0;
    for (int v : weak) {
      Eigen::Matrix3d target;
      if (!shape_operator_blend_target(mesh, w, v, target)) continue;
      double* wv = w + 6 * static_cast<size_t>(v);
      const Eigen::Matrix<double, 6, 1> before = Eigen::Map<const Eigen::Matrix<double, 6, 1>>(wv);
      solve(v, target);
      change = std::max(change, (Eigen::Map<const Eigen::Matrix<double, 6, 1>>(wv) - before).cwiseAbs().maxCoeff());
    }
    if (!(change > kTolerance * scale)) break;
  }
  return sweep;
}

std::vector<VertexCurvature> curvature_shape_operator(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                      ShapeOperatorCalibration calibration,
                                                      ShapeOperatorCalibrationStats* stats) {
  const int nv = mesh.num_vertices();
  if (static_cast<int>(positions.size()) != nv)
    throw InputError("curvature_shape_operator: positions and mesh differ in vertex count");
  GeometryCache g;
  g.update(mesh, positions.data());
  std::vector<VertexCurvature> out(nv);
  std::vector<unsigned char> fallback(nv, 0), weak(nv, 0), tilted(nv, 0), estimated(nv, 0), no_cubic(nv, 0),
      capped(nv, 0);
  // Per vertex: the calibration rows, N_i in their frame (r1, r2, r3), and W (6 entries,
  // the shape_operator block's order) solved from them for a given blend target.
  std::vector<ShapeOperatorCalibrationRows> rows(nv);
  std::vector<Eigen::Matrix3d> frames(nv), nfs(nv);
  std::vector<double> w(6 * static_cast<size_t>(nv), 0.0);
  // N_i = 1/2 sym(sum_e c_e (v_i - v_j)^T) = A_i times the area-calibrated operator. In the
  // calibration's frame: lhs W_t = rhs N_t + lhs blend T_t for the tangent entries (xx, xy,
  // yy), A_i W = N for the entries with r3; then W back in world coordinates.
  auto solve = [&](int v, const Eigen::Matrix3d& target_world) {
    const ShapeOperatorCalibrationRows& r = rows[v];
    const Eigen::Matrix3d& frame = frames[v];
    const Eigen::Matrix3d& nf = nfs[v];
    const double area = g.vertex_area[v];
    const Eigen::Matrix3d tf = frame.transpose() * target_world * frame;
    const Eigen::Vector3d nt(nf(0, 0), nf(0, 1), nf(1, 1));
    const Eigen::Vector3d tt = r.has_fit_target ? r.fit_target : Eigen::Vector3d(tf(0, 0), tf(0, 1), tf(1, 1));
    const Eigen::Vector3d wt = r.lhs.partialPivLu().solve(r.rhs * (nt - r.cubic) + r.lhs * (r.blend * tt));
    Eigen::Matrix3d wf = nf / area;
    wf(0, 0) = wt(0);
    wf(0, 1) = wf(1, 0) = wt(1);
    wf(1, 1) = wt(2);
    const Eigen::Matrix3d wm = frame * wf * frame.transpose();
    double* o = w.data() + 6 * static_cast<size_t>(v);
    o[0] = wm(0, 0), o[1] = wm(1, 1), o[2] = wm(2, 2), o[3] = wm(0, 1), o[4] = wm(0, 2), o[5] = wm(1, 2);
  };
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 256), [&](const tbb::blocked_range<int>& range) {
    for (int v = range.begin(); v != range.end(); ++v) {
      if (!is_interior_vertex(mesh, v)) continue;
      const Vec3 n = g.vertex_normal[v];
      const double area = g.vertex_area[v];
      if (n.squaredNorm() == 0 || !(area > 0)) continue;
      Vec3 t1, t2;
      tangent_basis(n, t1, t2);
      rows[v] = shape_operator_calibration(mesh, positions.data(), v, area, t1, t2, n, calibration);
      const ShapeOperatorCalibrationRows& r = rows[v];
      fallback[v] = r.area_fallback;
      tilted[v] = r.tilted;
      weak[v] = !r.area_fallback && calibration != ShapeOperatorCalibration::area &&
                r.smallest_singular_value < kShapeOperatorWeakStar;
      no_cubic[v] = calibration == ShapeOperatorCalibration::cubic && !r.area_fallback && !r.has_cubic;
      capped[v] = r.cubic_capped;
      estimated[v] = 1;
      frames[v] << r.t1, r.t2, r.normal;
      const Eigen::Matrix3d big_n = area * shape_operator(mesh, positions.data(), g, v);
      nfs[v] = frames[v].transpose() * big_n * frames[v];
      solve(v, big_n / area);  // first guess: the area value as the target
    }
  });
  // The weak stars' rows couple them to their neighbours' operators: solve them together.
  std::vector<int> blended;
  for (int v = 0; v < nv; ++v)
    if (estimated[v] && !rows[v].blend.isZero(0) && !rows[v].has_fit_target) blended.push_back(v);
  shape_operator_blend_fixed_point(mesh, blended, w.data(), solve);
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 256), [&](const tbb::blocked_range<int>& range) {
    for (int v = range.begin(); v != range.end(); ++v) {
      if (!estimated[v]) continue;
      VertexCurvature& c = out[v];
      const Vec3 n = g.vertex_normal[v];
      Vec3 t1, t2;
      tangent_basis(n, t1, t2);
      const double* o = w.data() + 6 * static_cast<size_t>(v);
      Eigen::Matrix3d wm;
      wm << o[0], o[3], o[4], o[3], o[1], o[5], o[4], o[5], o[2];
      // The tangent block of W in the plane of the vertex normal n.
      Eigen::Matrix2d m;
      m << t1.dot(wm * t1), t1.dot(wm * t2), t1.dot(wm * t2), t2.dot(wm * t2);
      if (!m.allFinite()) continue;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(m);
      if (es.info() != Eigen::Success) continue;
      // Eigenvalues ascending. W's eigenvector e of the larger eigenvalue lies along the
      // edges that carry that bending; the principal direction of k1 is across them.
      const Vec3 e_big = (es.eigenvectors()(0, 1) * t1 + es.eigenvectors()(1, 1) * t2).normalized();
      c.k1 = es.eigenvalues()(1);
      c.k2 = es.eigenvalues()(0);
      c.d1 = n.cross(e_big).normalized();
      c.d2 = n.cross(c.d1);
      c.normal = n;
      c.valid = std::isfinite(c.k1) && std::isfinite(c.k2);
    }
  });
  if (stats) {
    *stats = {};
    for (int v = 0; v < nv; ++v) {
      stats->interior += is_interior_vertex(mesh, v) ? 1 : 0;
      stats->area_fallback += fallback[v];
      stats->weak += weak[v];
      stats->tilted += tilted[v];
      stats->no_cubic += no_cubic[v];
      stats->cubic_capped += capped[v];
    }
  }
  return out;
}

}  // namespace kappa
