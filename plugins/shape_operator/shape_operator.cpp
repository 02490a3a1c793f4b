// Plugin "shape_operator": the discrete extended shape operator, its eigen-decomposition
// into principal curvatures and directions, curvature targets and the surface classes of
// thesis chapter 5.1-5.4 built on them. See README.md beside this file.
//
// Conventions (docs/architecture.md, Conventions, docs/numerics.md, N1-N2, 5)
// - All unknowns in normalised units (unit mean edge length); curvatures reported in
//   fields() are converted back to model units (k_model = k / length_scale).
// - Sign: a sphere with outward normals has H = (k1 + k2) / 2 = +1/R.
// - For an interior edge e with halfedge h = 2e, c_e = n_face(h) x n_face(twin h). The
//   halfedge g running v_j -> v_i carries c_g = +c_e if g == 2e, else -c_e. With it
//       A_i W_i = 1/2 sym( sum_{g: v_j -> v_i} c_g (v_i - v_j)^T )      (thesis 4.5)
//   where A_i is the barycentric cell area (sum of area(f)/deg(f)) and the factor 1/2 is
//   the half edge length inside the cell (normal cycle, thesis 2.2.2). A fine sphere of
//   radius R gives the tangent eigenvalues 1/R, a cylinder 1/R and 0.
// - W is the *swapped* operator: its eigenvector along an edge carries the bending across
//   it. Principal directions reported to users are rotated by 90 degrees in the tangent
//   plane (d = n x a).
// - Eigen relations on M_i = P W_i P + mu_i n_i n_i^T with P = I - n_i n_i^T, n_i the
//   per-iteration vertex normal and mu_i = 1 + 2 max(|k1|, |k2|) frozen per iteration, so
//   that the near-zero normal eigenvalue of W never mixes with a principal curvature.
//
// Blocks (boundary and isolated vertices carry none: their entries are fixed at 0)
//   "normal_cross_normal"  edge,   3: c_e (edges with two faces and an interior end)
//   "shape_operator"       vertex, 6: W as (xx, yy, zz, xy, xz, yz)
//   "principal_curvature"  vertex, 2: (k1, k2), k1 >= k2 at initialisation
//   "principal_direction"  vertex, 6: (a1, a2), eigenvectors of the swapped operator
#include <kappa/curvature.h>
#include <kappa/kappa.h>

#include <nlohmann/json.hpp>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <cmath>

namespace {

using namespace kappa;
using Mat3 = Eigen::Matrix3d;

constexpr int kSymRow[6] = {0, 1, 2, 0, 0, 1};
constexpr int kSymCol[6] = {0, 1, 2, 1, 2, 2};

int sym_index(int a, int b) {
  if (a == b) return a;
  if (a > b) std::swap(a, b);
  return a == 0 ? (b == 1 ? 3 : 4) : 5;
}

Mat3 sym_matrix(const double* w) {
  Mat3 m;
  m << w[0], w[3], w[4], w[3], w[1], w[5], w[4], w[5], w[2];
  return m;
}


void fix_other_vertices(VariableSetup& s, int block) {
  const Mesh& m = s.mesh();
  const VariableBlock& b = s.variables().block(block);
  for (int v = 0; v < m.num_vertices(); ++v)
    if (!is_interior_vertex(m, v))
      for (int i = 0; i < b.dimension; ++i) s.fix(b.index(v, i));
}


// Eigen-decomposition of the 2x2 projection of w onto the tangent plane of the unit n:
// k[0] >= k[1] and unit tangent eigenvectors a[0], a[1] (thesis 4.1, docs/numerics.md, N2).
void tangent_eigen(const Mat3& w, const Vec3& n, double k[2], Vec3 a[2]) {
  Vec3 t[2];
  tangent_basis(n, t[0], t[1]);
  Eigen::Matrix2d b;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) b(i, j) = t[i].dot(w * t[j]);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(b);
  for (int which = 0; which < 2; ++which) {
    const int col = 1 - which;  // ascending eigenvalues
    k[which] = es.eigenvalues()(col);
    a[which] = (es.eigenvectors()(0, col) * t[0] + es.eigenvectors()(1, col) * t[1]).normalized();
  }
}

// ---------------------------------------------------------------------------------------
// normal_cross_normal (hard): c_e - n_face(2e) x n_face(2e+1) = 0, 3 rows per used edge
// (thesis 4.4 and the cross-product constraint of 4.2; one unknown per edge, docs/numerics.md, N1).
class NormalCrossNormal final : public Term {
 public:
  void declare_variables(VariableSetup& s) override {
    const Mesh& m = s.mesh();
    block_ = s.create_block("normal_cross_normal", ElementKind::edge, 3);
    const VariableBlock& b = s.variables().block(block_);
    for (int e = 0; e < m.num_edges(); ++e) {
      const int h = m.edge_halfedge(e);
      const bool used = !m.is_boundary_edge(e) && (is_interior_vertex(m, m.from(h)) || is_interior_vertex(m, m.to(h)));
      if (used)
        edges_.push_back(e);
      else
        for (int i = 0; i < 3; ++i) s.fix(b.index(e, i));
    }
  }
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const VariableBlock& c = s.variables().block(block_);
    const VariableBlock& n = s.variables().block(s.require_block("face_normal"));
    offset_ = c.offset;
    normal_offset_ = n.offset;
    for (int e : edges_) {
      const int h = m.edge_halfedge(e);
      const int fl = m.face(h), fr = m.face(Mesh::twin(h));
      const int v = is_interior_vertex(m, m.to(h)) ? m.to(h) : m.from(h);
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, d = (k + 2) % 3;
        s.add_row({c.index(e, k), n.index(fl, a), n.index(fl, d), n.index(fr, a), n.index(fr, d)}, v);
      }
    }
  }
  void initialize(const Context& ctx, std::span<double> x) override {
    const Mesh& m = *ctx.mesh;
    for (int e : edges_) {
      const int h = m.edge_halfedge(e);
      const Eigen::Map<const Vec3> nl(x.data() + normal_offset_ + 3 * m.face(h));
      const Eigen::Map<const Vec3> nr(x.data() + normal_offset_ + 3 * m.face(Mesh::twin(h)));
      const Vec3 c = nl.cross(nr);
      for (int i = 0; i < 3; ++i) x[offset_ + 3 * e + i] = c[i];
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    const Mesh& m = *ctx.mesh;
    for (int r = begin; r < end; ++r) {
      const int e = edges_[r / 3], k = r % 3, a = (k + 1) % 3, d = (k + 2) % 3;
      const int h = m.edge_halfedge(e);
      const double* nl = ctx.x + normal_offset_ + 3 * m.face(h);
      const double* nr = ctx.x + normal_offset_ + 3 * m.face(Mesh::twin(h));
      out.residual(r) = ctx.x[offset_ + 3 * e + k] - (nl[a] * nr[d] - nl[d] * nr[a]);
      double* g = out.gradient(r);
      g[0] = 1.0;
      g[1] = -nr[d];
      g[2] = nr[a];
      g[3] = nl[d];
      g[4] = -nl[a];
    }
  }

 private:
  int block_ = -1, offset_ = 0, normal_offset_ = 0;
  std::vector<int> edges_;
};

// ---------------------------------------------------------------------------------------
// shape_operator (hard): 6 rows per interior vertex linking W_i to
//   N_i = 1/4 sum_g (c_g e_g^T + e_g c_g^T),  e_g = v_i - v_j       (thesis 4.5, calibrated)
// calibration "area" (docs/curvature.md): A_i W_i - N_i = 0 entry by entry (world xx, yy, zz,
//   xy, xz, yz).
// calibration "quadratic" (docs/curvature.md): in the per-iteration frame (t1, t2, n_i)
//   of the vertex normal, the tangent block (xx, xy, yy) obeys w W_t - n N_t = 0 with the
//   rows of shape_operator_calibration (kappa/curvature.h: the response M_i of N_i to
//   quadratic surfaces sampled by the current star, in least squares regularised towards
//   the area rows), the normal entries (nn, t1 n, t2 n) keep A_i W - N = 0. Exact on
//   quadratic surfaces at stars that see them all; equal to "area" on regular stars
//   (M_i = A_i I). Where the star folds over in the plane of n_i, the frame is tilted until
//   it does not; stars without such a direction fall back to "area" for that iteration.
//   In a direction a weak star does not see, the tangent rows take the neighbours' mean
//   operator as their target (shape_operator_blend_target), evaluated at the refresh: a
//   per-iteration constant b, so that at convergence W solves the same coupled rows as
//   curvature_shape_operator() (`kappa curvature`), and the support stays the one-ring.
// calibration "cubic" (default, docs/curvature.md "The cubic correction"): "quadratic" with
//   the star's response to the cubic part of a 2-ring fit (shape_operator_cubic_response)
//   taken off N_t, evaluated at the refresh like M_i: one more per-iteration constant in b;
//   a weak star whose correction is not capped takes the same fit's operator as its blend
//   target (a constant too, no coupling to the neighbours).
// Either way each row is  sum_s Cw(j, s) W_s - 1/4 sum_g sign_g c_g^T B_j e_g - b_j  with
// per-iteration constants Cw (6 x 6), symmetric B_j and b (0 but at weak stars).
class ShapeOperator final : public Term {
 public:
  explicit ShapeOperator(ShapeOperatorCalibration calibration)
      : calibration_(calibration), quadratic_(calibration != ShapeOperatorCalibration::area) {}
  void declare_variables(VariableSetup& s) override {
    block_ = s.create_block("shape_operator", ElementKind::vertex, 6);
    fix_other_vertices(s, block_);
  }
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const VariableBlock& w = s.variables().block(block_);
    const VariableBlock& c = s.variables().block(s.require_block("normal_cross_normal"));
    offset_ = w.offset;
    cross_offset_ = c.offset;
    vertices_ = interior_vertices(m);
    row_of_vertex_.assign(m.num_vertices(), -1);
    for (size_t k = 0; k < vertices_.size(); ++k) row_of_vertex_[vertices_[k]] = static_cast<int>(k);
    std::vector<int> support;
    for (int v : vertices_) {
      for (int k = 0; k < 6; ++k) {
        support.clear();
        for (int i = 0; i < 6; ++i) support.push_back(w.index(v, i));
        for (int i = 0; i < 3; ++i) support.push_back(3 * v + i);
        for (int out : m.vertex_out_halfedges(v)) {
          const int e = Mesh::edge(out), j = m.to(out);
          for (int i = 0; i < 3; ++i) support.push_back(c.index(e, i));
          for (int i = 0; i < 3; ++i) support.push_back(3 * j + i);
        }
        s.add_row(support, v);
      }
    }
    rows_.clear();
    rows_.resize(vertices_.size());
    for (auto& r : rows_) set_area_rows(r, 1.0);
  }
  void refresh(const Context& ctx) override {
    refresh_from(ctx, ctx.positions());
    for (size_t k = 0; k < vertices_.size(); ++k) set_target(k, ctx.x + offset_);
  }
  // W from the rows: first with the targets b = 0, then the weak stars' fixed point with
  // their neighbours (shape_operator_blend_fixed_point, as curvature_shape_operator()).
  void initialize(const Context& ctx, std::span<double> x) override {
    const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
    refresh_from(ctx, p);
    const Mesh& m = *ctx.mesh;
    auto solve = [&](size_t k) {
      const int v = vertices_[k];
      const Rows& r = rows_[k];
      Eigen::Matrix<double, 6, 1> rhs;
      for (int j = 0; j < 6; ++j) {
        double sum = 0.0;
        for (int out : m.vertex_out_halfedges(v)) {
          const Vec3 c = cross_of(x.data(), Mesh::twin(out));
          sum += c.dot(r.b[j] * (p[v] - p[m.to(out)]));
        }
        rhs[j] = 0.25 * sum + r.target_offset[j];
      }
      const Eigen::Matrix<double, 6, 1> w = r.cw.colPivHouseholderQr().solve(rhs);
      for (int i = 0; i < 6; ++i) x[offset_ + 6 * v + i] = w[i];
    };
    std::vector<int> weak;
    for (size_t k = 0; k < vertices_.size(); ++k) {
      rows_[k].target_offset = rows_[k].cubic_offset;
      solve(k);
      if (rows_[k].blended) weak.push_back(vertices_[k]);
    }
    shape_operator_blend_fixed_point(m, weak, x.data() + offset_, [&](int v, const Eigen::Matrix3d& target) {
      const size_t k = static_cast<size_t>(row_of_vertex_[v]);
      rows_[k].target_offset = rows_[k].cubic_offset + rows_[k].target_map * sym_entries(target);
      solve(k);
    });
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    const Mesh& m = *ctx.mesh;
    const Vec3* p = ctx.positions();
    for (int r = begin; r < end; ++r) {
      const int k = r / 6, row = r % 6, v = vertices_[k];
      const Mat3& b = rows_[k].b[row];
      double* g = out.gradient(r);
      double value = 0.0;
      for (int i = 0; i < 6; ++i) {
        g[i] = rows_[k].cw(row, i);
        value += g[i] * ctx.x[offset_ + 6 * v + i];
      }
      Eigen::Map<Vec3> gvi(g + 6);
      gvi.setZero();
      double sum = 0.0;
      int j = 9;
      for (int o : m.vertex_out_halfedges(v)) {
        const Vec3 c = cross_of(ctx.x, Mesh::twin(o));
        const Vec3 e = p[v] - p[m.to(o)];
        const Vec3 be = b * e, bc = b * c;
        sum += c.dot(be);
        const double sign = (Mesh::twin(o) & 1) ? -1.0 : 1.0;  // d c_g / d c_e
        Eigen::Map<Vec3>(g + j) = -0.25 * sign * be;
        Eigen::Map<Vec3>(g + j + 3) = 0.25 * bc;
        gvi -= 0.25 * bc;
        j += 6;
      }
      out.residual(r) = value - 0.25 * sum - rows_[k].target_offset[row];
    }
  }
  void metrics(const Context&, std::vector<Metric>& out) const override {
    if (!quadratic_) return;
    int fallback = 0, no_cubic = 0;
    for (const auto& r : rows_) {
      fallback += r.quadratic ? 0 : 1;
      no_cubic += r.quadratic && !r.cubic ? 1 : 0;
    }
    out.push_back({"shape_operator_area_fallback", static_cast<double>(fallback)});
    if (calibration_ == ShapeOperatorCalibration::cubic)
      out.push_back({"shape_operator_no_cubic", static_cast<double>(no_cubic)});
  }

  // k1 >= k2, H, K (model units) and the un-swapped principal directions d1 = n x a1,
  // d2 = n x a2 of the 2x2 tangent-plane projection of W (the values principal_curvature
  // initialises and, at convergence, holds).
  void fields(const Context& ctx, Fields& out) const override {
    const int nv = ctx.mesh->num_vertices();
    const double s = 1.0 / ctx.length_scale;
    std::vector<double> k1(nv, 0.0), k2(nv, 0.0), h(nv, 0.0), kg(nv, 0.0);
    std::vector<std::vector<double>> d(6, std::vector<double>(nv, 0.0));
    for (int v : vertices_) {
      const Vec3& n = ctx.geometry->vertex_normal[v];
      double k[2];
      Vec3 a[2];
      tangent_eigen(sym_matrix(ctx.x + offset_ + 6 * v), n, k, a);
      k1[v] = k[0] * s;
      k2[v] = k[1] * s;
      h[v] = 0.5 * (k1[v] + k2[v]);
      kg[v] = k1[v] * k2[v];
      for (int which = 0; which < 2; ++which) {
        const Vec3 dir = n.cross(a[which]).normalized();
        for (int i = 0; i < 3; ++i) d[3 * which + i][v] = dir[i];
      }
    }
    out.add_vertex("k1", std::move(k1));
    out.add_vertex("k2", std::move(k2));
    out.add_vertex("H", std::move(h));
    out.add_vertex("K", std::move(kg));
    const char* names[6] = {"d1x", "d1y", "d1z", "d2x", "d2y", "d2z"};
    for (int i = 0; i < 6; ++i) out.add_vertex(names[i], std::move(d[i]));
  }

 private:
  struct Rows {
    Eigen::Matrix<double, 6, 6> cw;  // row j: coefficients of the 6 entries of W
    Mat3 b[6];                       // row j: N-part c^T B_j e per halfedge, B_j symmetric
    bool quadratic = false;          // this iteration uses the quadratic map
    bool blended = false;            // a weak star: the rows have a blend target
    bool cubic = false;              // this iteration has the cubic correction
    Eigen::Matrix<double, 6, 6> target_map = Eigen::Matrix<double, 6, 6>::Zero();  // b = target_map T
    Eigen::Matrix<double, 6, 1> target_offset = Eigen::Matrix<double, 6, 1>::Zero();  // b
    // The constant part of b: the cubic correction and, at a weak star that takes the fit's
    // operator as its target, that target's part.
    Eigen::Matrix<double, 6, 1> cubic_offset = Eigen::Matrix<double, 6, 1>::Zero();
  };
  // The 6 entries (xx, yy, zz, xy, xz, yz) of a symmetric matrix.
  static Eigen::Matrix<double, 6, 1> sym_entries(const Mat3& t) {
    Eigen::Matrix<double, 6, 1> e;
    for (int j = 0; j < 6; ++j) e[j] = t(kSymRow[j], kSymCol[j]);
    return e;
  }
  // b of row set k from the neighbours' current operators (6 per vertex at w); 0 where
  // the star is not weak or has no interior neighbour.
  void set_target(size_t k, const double* w) {
    Rows& r = rows_[k];
    r.target_offset = r.cubic_offset;
    Mat3 target;
    if (r.blended && shape_operator_blend_target(*mesh_, w, vertices_[k], target))
      r.target_offset += r.target_map * sym_entries(target);
  }
  // The world-entry rows A W_ab - N_ab.
  static void set_area_rows(Rows& r, double area) {
    r.cw = area * Eigen::Matrix<double, 6, 6>::Identity();
    for (int j = 0; j < 6; ++j) {
      r.b[j].setZero();
      r.b[j](kSymRow[j], kSymCol[j]) += 1.0;
      r.b[j](kSymCol[j], kSymRow[j]) += 1.0;
    }
    r.quadratic = false;
    r.blended = false;
    r.cubic = false;
    r.target_map.setZero();
    r.cubic_offset.setZero();
  }
  void refresh_from(const Context& ctx, const Vec3* p) {
    const Mesh& m = *ctx.mesh;
    mesh_ = &m;
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const int v = vertices_[k];
      const double area = ctx.geometry->vertex_area[v];
      Rows& r = rows_[k];
      set_area_rows(r, area);
      if (!quadratic_) continue;
      const Vec3& n = ctx.geometry->vertex_normal[v];
      Vec3 q[3];
      tangent_basis(n, q[0], q[1]);
      q[2] = n;
      const ShapeOperatorCalibrationRows cal =
          shape_operator_calibration(m, p, v, area, q[0], q[1], n, calibration_);
      if (cal.area_fallback) continue;
      q[0] = cal.t1;  // the calibration's frame: tilted where the star folds in the plane of n
      q[1] = cal.t2;
      q[2] = cal.normal;
      // Frame entries in the order of kSymRow/kSymCol: (t1 t1, t2 t2, n n, t1 t2, t1 n, t2 n);
      // W'_ab = q_a^T W q_b as coefficients of the world entries.
      Eigen::Matrix<double, 6, 6> frame;
      for (int j = 0; j < 6; ++j) {
        const Mat3 t = q[kSymRow[j]] * q[kSymCol[j]].transpose();
        r.b[j] = t + t.transpose();
        for (int s = 0; s < 6; ++s) {
          const int a = kSymRow[s], b = kSymCol[s];
          frame(j, s) = a == b ? t(a, a) : t(a, b) + t(b, a);
        }
      }
      // Tangent rows (frame entries 0 = xx, 3 = xy, 1 = yy) are cal.lhs W_t = cal.rhs N_t in
      // the calibration's (xx, xy, yy) order; normal rows (2, 4, 5) the area.
      constexpr int kTangent[3] = {0, 3, 1};
      const Mat3 b_frame[3] = {r.b[0], r.b[3], r.b[1]};
      for (int j = 0; j < 6; ++j) r.cw.row(j) = area * frame.row(j);
      // The blend part: b = (lhs blend) T_t, T_t the target's frame entries (frame rows).
      const Mat3 lhs_blend = cal.lhs * cal.blend;
      for (int a = 0; a < 3; ++a) {
        r.cw.row(kTangent[a]).setZero();
        r.b[kTangent[a]].setZero();
        for (int c = 0; c < 3; ++c) {
          r.cw.row(kTangent[a]) += cal.lhs(a, c) * frame.row(kTangent[c]);
          r.b[kTangent[a]] += cal.rhs(a, c) * b_frame[c];
          r.target_map.row(kTangent[a]) += lhs_blend(a, c) * frame.row(kTangent[c]);
        }
      }
      // The cubic correction: cal.lhs W_t = cal.rhs (N_t - cubic) + ..., so b gains -cal.rhs cubic.
      const Eigen::Vector3d cubic_rhs = -(cal.rhs * cal.cubic);
      for (int a = 0; a < 3; ++a) r.cubic_offset[kTangent[a]] = cubic_rhs[a];
      r.cubic = cal.has_cubic;
      r.blended = !cal.blend.isZero(0);
      if (cal.has_fit_target) {
        // A weak star whose target is the fit's own operator: a constant, no coupling to
        // the neighbours.
        const Eigen::Vector3d fit = lhs_blend * cal.fit_target;
        for (int a = 0; a < 3; ++a) r.cubic_offset[kTangent[a]] += fit[a];
        r.target_map.setZero();
        r.blended = false;
      }
      r.quadratic = true;
    }
  }
  // c of halfedge g (sign convention above).
  Vec3 cross_of(const double* x, int g) const {
    const Eigen::Map<const Vec3> c(x + cross_offset_ + 3 * Mesh::edge(g));
    return (g & 1) ? Vec3(-c) : Vec3(c);
  }
  ShapeOperatorCalibration calibration_;
  bool quadratic_;
  int block_ = -1, offset_ = 0, cross_offset_ = 0;
  const Mesh* mesh_ = nullptr;
  std::vector<int> vertices_, row_of_vertex_;
  std::vector<Rows> rows_;
};

// ---------------------------------------------------------------------------------------
// principal_curvature (hard): M_i a - k a = 0 for (a1, k1) and (a2, k2), 6 rows per
// interior vertex (thesis 4.7 on the projected operator, docs/numerics.md, N2). Owns the blocks
// "principal_curvature" and "principal_direction" and initialises them from the 2x2
// tangent-plane projection of W (thesis 4.1). fields(): k1, k2, H, K (model units) and
// the un-swapped principal directions d1 = n x a1, d2 = n x a2 (components d1x ... d2z).
class PrincipalCurvature final : public Term {
 public:
  void declare_variables(VariableSetup& s) override {
    k_block_ = s.create_block("principal_curvature", ElementKind::vertex, 2);
    a_block_ = s.create_block("principal_direction", ElementKind::vertex, 6);
    fix_other_vertices(s, k_block_);
    fix_other_vertices(s, a_block_);
  }
  void declare_rows(RowSetup& s) override {
    const VariableBlock& w = s.variables().block(s.require_block("shape_operator"));
    const VariableBlock& k = s.variables().block(k_block_);
    const VariableBlock& a = s.variables().block(a_block_);
    w_offset_ = w.offset;
    k_offset_ = k.offset;
    a_offset_ = a.offset;
    vertices_ = interior_vertices(s.mesh());
    std::vector<int> support;
    for (int v : vertices_)
      for (int which = 0; which < 2; ++which)
        for (int comp = 0; comp < 3; ++comp) {
          support.clear();
          for (int i = 0; i < 6; ++i) support.push_back(w.index(v, i));
          for (int i = 0; i < 3; ++i) support.push_back(a.index(v, 3 * which + i));
          support.push_back(k.index(v, which));
          s.add_row(support, v);
        }
    normal_.assign(vertices_.size(), Vec3::UnitZ());
    mu_.assign(vertices_.size(), 1.0);
  }
  void refresh(const Context& ctx) override { refresh_from(ctx, ctx.x); }
  void initialize(const Context& ctx, std::span<double> x) override {
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const int v = vertices_[k];
      double kk[2];
      Vec3 a[2];
      tangent_eigen(sym_matrix(x.data() + w_offset_ + 6 * v), ctx.geometry->vertex_normal[v], kk, a);
      for (int which = 0; which < 2; ++which) {
        x[k_offset_ + 2 * v + which] = kk[which];
        for (int i = 0; i < 3; ++i) x[a_offset_ + 6 * v + 3 * which + i] = a[which][i];
      }
    }
    refresh_from(ctx, x.data());
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int k = r / 6, which = (r % 6) / 3, row = r % 3, v = vertices_[k];
      const Vec3& n = normal_[k];
      const Mat3 p = Mat3::Identity() - n * n.transpose();
      const Mat3 w = sym_matrix(ctx.x + w_offset_ + 6 * v);
      const Eigen::Map<const Vec3> a(ctx.x + a_offset_ + 6 * v + 3 * which);
      const double kappa = ctx.x[k_offset_ + 2 * v + which];
      const Vec3 q = p * a;
      const Mat3 m = p * w * p + mu_[k] * n * n.transpose();
      out.residual(r) = m.row(row).dot(a) - kappa * a[row];
      double* g = out.gradient(r);
      for (int s = 0; s < 6; ++s) {
        const int c = kSymRow[s], d = kSymCol[s];
        g[s] = c == d ? p(row, c) * q[c] : p(row, c) * q[d] + p(row, d) * q[c];
      }
      for (int i = 0; i < 3; ++i) g[6 + i] = m(row, i) - (i == row ? kappa : 0.0);
      g[9] = -a[row];
    }
  }
  void metrics(const Context& ctx, std::vector<Metric>& out) const override {
    if (vertices_.empty()) return;
    double hmin = INFINITY, hmax = -INFINITY, kmin = INFINITY, kmax = -INFINITY;
    const double s = 1.0 / ctx.length_scale;
    for (int v : vertices_) {
      const double k1 = ctx.x[k_offset_ + 2 * v] * s, k2 = ctx.x[k_offset_ + 2 * v + 1] * s;
      hmin = std::min(hmin, 0.5 * (k1 + k2));
      hmax = std::max(hmax, 0.5 * (k1 + k2));
      kmin = std::min(kmin, k1 * k2);
      kmax = std::max(kmax, k1 * k2);
    }
    out.push_back({"H_min", hmin});
    out.push_back({"H_max", hmax});
    out.push_back({"K_min", kmin});
    out.push_back({"K_max", kmax});
  }
 private:
  void refresh_from(const Context& ctx, const double* x) {
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const int v = vertices_[k];
      normal_[k] = ctx.geometry->vertex_normal[v];
      mu_[k] = 1.0 + 2.0 * std::max(std::abs(x[k_offset_ + 2 * v]), std::abs(x[k_offset_ + 2 * v + 1]));
    }
  }
  int k_block_ = -1, a_block_ = -1, w_offset_ = 0, k_offset_ = 0, a_offset_ = 0;
  std::vector<int> vertices_;
  std::vector<Vec3> normal_;
  std::vector<double> mu_;
};

// ---------------------------------------------------------------------------------------
// principal_direction (hard): |a1|^2 - 1, |a2|^2 - 1, a1 . a2, a1 . n_i, a2 . n_i = 0,
// 5 rows per interior vertex, n_i the per-iteration vertex normal (thesis 4.2).
class PrincipalDirection final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const VariableBlock& a = s.variables().block(s.require_block("principal_direction"));
    a_offset_ = a.offset;
    vertices_ = interior_vertices(s.mesh());
    for (int v : vertices_) {
      const int a1 = a.index(v, 0), a2 = a.index(v, 3);
      s.add_row({a1, a1 + 1, a1 + 2}, v);
      s.add_row({a2, a2 + 1, a2 + 2}, v);
      s.add_row({a1, a1 + 1, a1 + 2, a2, a2 + 1, a2 + 2}, v);
      s.add_row({a1, a1 + 1, a1 + 2}, v);
      s.add_row({a2, a2 + 1, a2 + 2}, v);
    }
    normal_.assign(vertices_.size(), Vec3::UnitZ());
  }
  void refresh(const Context& ctx) override {
    for (size_t k = 0; k < vertices_.size(); ++k) normal_[k] = ctx.geometry->vertex_normal[vertices_[k]];
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int k = r / 5, kind = r % 5, v = vertices_[k];
      const Eigen::Map<const Vec3> a1(ctx.x + a_offset_ + 6 * v), a2(ctx.x + a_offset_ + 6 * v + 3);
      const Vec3& n = normal_[k];
      double* g = out.gradient(r);
      switch (kind) {
        case 0:
        case 1: {
          const Eigen::Map<const Vec3>& a = kind == 0 ? a1 : a2;
          out.residual(r) = a.squaredNorm() - 1.0;
          for (int i = 0; i < 3; ++i) g[i] = 2.0 * a[i];
          break;
        }
        case 2:
          out.residual(r) = a1.dot(a2);
          for (int i = 0; i < 3; ++i) {
            g[i] = a2[i];
            g[3 + i] = a1[i];
          }
          break;
        default: {
          const Eigen::Map<const Vec3>& a = kind == 3 ? a1 : a2;
          out.residual(r) = a.dot(n);
          for (int i = 0; i < 3; ++i) g[i] = n[i];
        }
      }
    }
  }

 private:
  int a_offset_ = 0;
  std::vector<int> vertices_;
  std::vector<Vec3> normal_;
};

// ---------------------------------------------------------------------------------------
// curvature_trace (hard, optional): k1 + k2 - trace W_i = 0 per interior vertex (thesis 4.2).
class CurvatureTrace final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const VariableBlock& w = s.variables().block(s.require_block("shape_operator"));
    const VariableBlock& k = s.variables().block(s.require_block("principal_curvature"));
    w_offset_ = w.offset;
    k_offset_ = k.offset;
    vertices_ = interior_vertices(s.mesh());
    for (int v : vertices_) s.add_row({k.index(v, 0), k.index(v, 1), w.index(v, 0), w.index(v, 1), w.index(v, 2)}, v);
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int v = vertices_[r];
      const double* w = ctx.x + w_offset_ + 6 * v;
      out.residual(r) = ctx.x[k_offset_ + 2 * v] + ctx.x[k_offset_ + 2 * v + 1] - (w[0] + w[1] + w[2]);
      double* g = out.gradient(r);
      g[0] = g[1] = 1.0;
      g[2] = g[3] = g[4] = -1.0;
    }
  }

 private:
  int w_offset_ = 0, k_offset_ = 0;
  std::vector<int> vertices_;
};

// shape_operator_normal (hard, optional): W_i n_i = 0, 3 rows per interior vertex, n_i the
// per-iteration vertex normal (thesis 4.2).
class ShapeOperatorNormal final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const VariableBlock& w = s.variables().block(s.require_block("shape_operator"));
    w_offset_ = w.offset;
    vertices_ = interior_vertices(s.mesh());
    for (int v : vertices_)
      for (int row = 0; row < 3; ++row) {
        const int c1 = sym_index(row, 0), c2 = sym_index(row, 1), c3 = sym_index(row, 2);
        s.add_row({w.index(v, c1), w.index(v, c2), w.index(v, c3)}, v);
      }
    normal_.assign(vertices_.size(), Vec3::UnitZ());
  }
  void refresh(const Context& ctx) override {
    for (size_t k = 0; k < vertices_.size(); ++k) normal_[k] = ctx.geometry->vertex_normal[vertices_[k]];
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int k = r / 3, row = r % 3, v = vertices_[k];
      const double* w = ctx.x + w_offset_ + 6 * v;
      const Vec3& n = normal_[k];
      double sum = 0.0;
      double* g = out.gradient(r);
      for (int c = 0; c < 3; ++c) {
        sum += w[sym_index(row, c)] * n[c];
        g[c] = n[c];
      }
      out.residual(r) = sum;
    }
  }

 private:
  int w_offset_ = 0;
  std::vector<int> vertices_;
  std::vector<Vec3> normal_;
};

// ---------------------------------------------------------------------------------------
// Targets: one row per interior vertex, scaled by the per-iteration cell area A_i.
//   mean_curvature_target     A_i (k1 + k2 - 2 H)                    (thesis 5.1, 5.2)
//   trace_target              A_i (trace W_i - 2 H)                  (thesis 5.1 trace(W), 5.2)
//   gaussian_curvature_target A_i (k1 k2 - K) / kappa_ref            (thesis 5.3, 5.4)
// H, K in model units (converted with length_scale); kappa_ref = max(median of
// (|k1| + |k2|) / 2 over the interior vertices of the input, sqrt|K|, 1e-3), normalised
// (docs/numerics.md, N5), taken at the first initialisation and kept.
class CurvatureTarget final : public Term {
 public:
  enum class Kind { mean, trace, gaussian };
  CurvatureTarget(Kind kind, double value) : kind_(kind), value_(value) {}

  void declare_rows(RowSetup& s) override {
    vertices_ = interior_vertices(s.mesh());
    if (kind_ == Kind::trace) {
      const VariableBlock& w = s.variables().block(s.require_block("shape_operator"));
      offset_ = w.offset;
      for (int v : vertices_) s.add_row({w.index(v, 0), w.index(v, 1), w.index(v, 2)}, v);
    } else {
      const VariableBlock& k = s.variables().block(s.require_block("principal_curvature"));
      offset_ = k.offset;
      for (int v : vertices_) s.add_row({k.index(v, 0), k.index(v, 1)}, v);
    }
    area_.assign(vertices_.size(), 1.0);
  }
  void initialize(const Context& ctx, std::span<double> x) override {
    if (kind_ != Kind::gaussian) target_ = 2.0 * value_ * ctx.length_scale;
    if (kind_ == Kind::gaussian) {
      target_ = value_ * ctx.length_scale * ctx.length_scale;
      if (!have_reference_) {
        std::vector<double> k;
        for (int v : vertices_) k.push_back(0.5 * (std::abs(x[offset_ + 2 * v]) + std::abs(x[offset_ + 2 * v + 1])));
        double median = 0.0;
        if (!k.empty()) {
          std::nth_element(k.begin(), k.begin() + k.size() / 2, k.end());
          median = k[k.size() / 2];
        }
        reference_ = std::max({median, std::sqrt(std::abs(target_)), 1e-3});
        have_reference_ = true;
      }
    }
    refresh(ctx);
  }
  void refresh(const Context& ctx) override {
    for (size_t k = 0; k < vertices_.size(); ++k) area_[k] = ctx.geometry->vertex_area[vertices_[k]];
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int v = vertices_[r];
      const double a = area_[r];
      double* g = out.gradient(r);
      switch (kind_) {
        case Kind::trace: {
          const double* w = ctx.x + offset_ + 6 * v;
          out.residual(r) = a * (w[0] + w[1] + w[2] - target_);
          g[0] = g[1] = g[2] = a;
          break;
        }
        case Kind::mean: {
          const double* k = ctx.x + offset_ + 2 * v;
          out.residual(r) = a * (k[0] + k[1] - target_);
          g[0] = g[1] = a;
          break;
        }
        case Kind::gaussian: {
          const double* k = ctx.x + offset_ + 2 * v;
          const double s = a / reference_;
          out.residual(r) = s * (k[0] * k[1] - target_);
          g[0] = s * k[1];
          g[1] = s * k[0];
          break;
        }
      }
    }
  }
  void metrics(const Context& ctx, std::vector<Metric>& out) const override {
    if (kind_ == Kind::gaussian) out.push_back({"curvature_reference", reference_ / ctx.length_scale});
  }

 private:
  Kind kind_;
  double value_, target_ = 0.0, reference_ = 1.0;
  bool have_reference_ = false;
  int offset_ = 0;
  std::vector<int> vertices_;
  std::vector<double> area_;
};

void register_shape_operator(Registry* r) {
  r->add_term({"normal_cross_normal", RowClass::hard,
               "c_e = n_left x n_right per interior edge (thesis 4.4, one unknown per edge)", {},
               [](const nlohmann::json&) { return std::make_unique<NormalCrossNormal>(); }});
  r->add_term({"shape_operator", RowClass::hard,
               "A_i W_i = 1/2 sym(sum c_g (v_i - v_j)^T), barycentric A_i (thesis 4.5, calibrated; H > 0 on spheres)",
               {{"calibration", "cubic",
                 "area: A_i W_i = N_i (thesis 4.5 with docs/architecture.md, Conventions); quadratic: the tangent block solved with the "
                 "star's response to quadratic surfaces (exact on them for any star, docs/curvature.md); cubic: quadratic with "
                 "the response to the surface's cubic part (a 2-ring fit) taken off first (second order on irregular meshes)"}},
               [](const nlohmann::json& p) {
                 const std::string c = p.at("calibration").get<std::string>();
                 if (c != "area" && c != "quadratic" && c != "cubic")
                   throw RecipeError("shape_operator: calibration must be 'cubic', 'quadratic' or 'area', got '" + c +
                                     "'");
                 return std::make_unique<ShapeOperator>(c == "area"        ? ShapeOperatorCalibration::area
                                                        : c == "quadratic" ? ShapeOperatorCalibration::quadratic
                                                                           : ShapeOperatorCalibration::cubic);
               }});
  r->add_term({"principal_curvature", RowClass::hard,
               "(P W P + mu n n^T) a = k a for (a1, k1), (a2, k2) (thesis 4.7, docs/numerics.md, N2)", {},
               [](const nlohmann::json&) { return std::make_unique<PrincipalCurvature>(); }});
  r->add_term({"principal_direction", RowClass::hard,
               "|a1| = |a2| = 1, a1 . a2 = 0, a . n_i = 0 (thesis 4.2)", {},
               [](const nlohmann::json&) { return std::make_unique<PrincipalDirection>(); }});
  r->add_term({"curvature_trace", RowClass::hard, "k1 + k2 = trace W_i (thesis 4.2, optional)", {},
               [](const nlohmann::json&) { return std::make_unique<CurvatureTrace>(); }});
  r->add_term({"shape_operator_normal", RowClass::hard, "W_i n_i = 0 (thesis 4.2, optional)", {},
               [](const nlohmann::json&) { return std::make_unique<ShapeOperatorNormal>(); }});
  r->add_term({"mean_curvature_target", RowClass::target,
               "A_i (k1 + k2 - 2 H) per interior vertex (thesis 5.1 version k1 + k2, 5.2)",
               {{"H", 0.0, "target mean curvature (model units; sphere with outward normals: H = 1/R)"}},
               [](const nlohmann::json& p) {
                 return std::make_unique<CurvatureTarget>(CurvatureTarget::Kind::mean, p.at("H").get<double>());
               }});
  r->add_term({"trace_target", RowClass::target,
               "A_i (trace W_i - 2 H) per interior vertex (thesis 5.1 version trace(W), 5.2)",
               {{"H", 0.0, "target mean curvature (model units; sphere with outward normals: H = 1/R)"}},
               [](const nlohmann::json& p) {
                 return std::make_unique<CurvatureTarget>(CurvatureTarget::Kind::trace, p.at("H").get<double>());
               }});
  r->add_term({"gaussian_curvature_target", RowClass::target,
               "A_i (k1 k2 - K) / kappa_ref per interior vertex (thesis 5.3, 5.4; docs/numerics.md, N5)",
               {{"K", 0.0, "target Gaussian curvature (model units; unit sphere: K = 1)"}},
               [](const nlohmann::json& p) {
                 return std::make_unique<CurvatureTarget>(CurvatureTarget::Kind::gaussian, p.at("K").get<double>());
               }});

  // Surface classes (thesis 5.1-5.4), each built on one before it (docs/recipes.md,
  // "Classes built on classes"); the curvature_energies plugin builds on them too.
  // developable-thesis holds the shape-operator recipe. Weights follow docs/numerics.md,
  // N7: hard rows 1, the shape-operator and eigen rows 1/2; the target ramps geometrically
  // 1e-5 -> 1e-2 over 30 iterations; Laplacian fairness 1e-3 -> 1e-5 over 30 iterations;
  // tangential fairness 1e-2 constant (docs/numerics.md, N4); eps held at 1e-3
  // (docs/numerics.md, N3). Classes whose target is a function of W alone (trace) drop
  // the eigen rows.
  r->add_class({"developable-thesis", "developable surface, boundary fixed: k1 k2 = 0 on the shape-operator eigenvalues (thesis 5.3)",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "fixed_boundary"},
                    {"term": "face_normals", "weight": 1},
                    {"term": "normal_cross_normal", "weight": 1},
                    {"term": "shape_operator", "weight": 0.5},
                    {"term": "principal_curvature", "weight": 0.5},
                    {"term": "principal_direction", "weight": 1},
                    {"term": "gaussian_curvature_target", "params": {"K": 0.0},
                     "weight": {"from": 1e-5, "to": 1e-2, "iterations": 30, "ramp": "log"}},
                    {"term": "fairness_laplacian", "weight": {"from": 1e-3, "to": 1e-5, "iterations": 30, "ramp": "log"}},
                    {"term": "fairness_tangential", "weight": 1e-2}
                  ],
                  "stop": {"max_iterations": 70, "energy_rtol": 1e-10, "step_tol": 1e-9},
                  "solver": {"eps": 1e-3},
                  "estimate": {"quantity": "K"}
                })"),
                {}});
  r->add_class({"cgc-thesis", "constant Gaussian curvature k1 k2 = K on the shape-operator eigenvalues, boundary fixed (thesis 5.4)",
                nlohmann::json::parse(R"({
                  "base": "developable-thesis",
                  "reweight": {"fairness_laplacian": {"from": 1e-3, "to": 1e-4, "iterations": 30, "ramp": "log"}},
                  "stop": {"max_iterations": 80},
                  "estimate": {"quantity": "K-c", "parameter_from": "K"}
                })"),
                {{"K", 0.0, "target Gaussian curvature (model units; unit sphere: K = 1)"}}});
  r->add_class({"minimal-curvature",
                "minimal surface, boundary fixed: (k1 + k2) A_i = 0 per interior vertex (thesis 5.1, version k1 + k2)",
                nlohmann::json::parse(R"({
                  "base": "developable-thesis",
                  "replace": {"gaussian_curvature_target": {"term": "mean_curvature_target", "params": {"H": 0.0}}},
                  "stop": {"max_iterations": 60},
                  "estimate": {"quantity": "H"}
                })"),
                {}});
  r->add_class({"minimal-trace",
                "minimal surface, boundary fixed: A_i trace W_i = 0 per interior vertex (thesis 5.1, version trace(W))",
                nlohmann::json::parse(R"({
                  "base": "minimal-curvature",
                  "drop": ["principal_curvature", "principal_direction"],
                  "replace": {"mean_curvature_target": {"term": "trace_target", "params": {"H": 0.0}}}
                })"),
                {}});
  r->add_class({"cmc-thesis", "constant mean curvature H = c, boundary fixed: A_i (trace W_i - 2c) = 0 (thesis 5.2)",
                nlohmann::json::parse(R"({
                  "base": "minimal-trace",
                  "reweight": {"fairness_laplacian": {"from": 1e-3, "to": 1e-4, "iterations": 30, "ramp": "log"}},
                  "stop": {"max_iterations": 120},
                  "estimate": {"quantity": "H-c", "parameter_from": "H"}
                })"),
                {{"H", 0.0, "target mean curvature (model units; sphere with outward normals: H = 1/R)"}}});
}

}  // namespace

KAPPA_PLUGIN("shape_operator", "0.1.0", register_shape_operator)
