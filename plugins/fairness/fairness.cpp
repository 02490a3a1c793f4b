// Plugin "fairness": vertex fairness energies (thesis 4.3), each scaled by 1/A_i with the
// per-iteration barycentric vertex area A_i.
//   fairness_laplacian  (linear midpoint):     (1/A_i) (v_i - mean of neighbours) -> 0, 3 rows
//   fairness_tangential (tangential midpoint): (1/A_i) t . (v_i - mean of neighbours) -> 0
//                        for t in an orthonormal basis of the tangent plane of the
//                        per-iteration vertex normal, 2 rows (docs/numerics.md, N4).
//   fairness_squared_midpoint: (1/A_i^2) ((v_i - mean)_c)^2 -> 0 per coordinate c (3 rows),
//                        or (1/A_i^2) |v_i - mean|^2 (1 row) with per_coordinate = false.
//   fairness_edge_length: (1/A_i) (|v_next - v_i|^2 - |v_prev - v_i|^2) -> 0 per face corner
//                        (equal edge lengths within faces).
//   fairness_edge_length_autodiff: the same rows written as a residual only
//                        (kappa/residual_term.h), for comparison.
//   fairness_gauss_image: n_f - mean of the normals of the faces across f's edges -> 0,
//                        3 rows per face with an interior edge (Gauss-image fairness of
//                        the face normals; needs "face_normal"; unitless, no area factor).
// Rows exist for interior vertices (boundary ones too with include_boundary).
#include <kappa/autodiff.h>
#include <kappa/kappa.h>
#include <kappa/linearized_term.h>
#include <kappa/residual_term.h>

#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <span>
#include <vector>

namespace {

using namespace kappa;

std::vector<int> fair_vertices(const Mesh& m, bool include_boundary) {
  std::vector<int> v;
  for (int i = 0; i < m.num_vertices(); ++i)
    if (!m.is_isolated_vertex(i) && (include_boundary || !m.is_boundary_vertex(i)) && m.valence(i) > 0)
      v.push_back(i);
  return v;
}


// v - the mean of its ring, and 1 / |ring|.
Vec3 ring_offset(const Vec3* p, int v, std::span<const int> ring, double& inv_deg) {
  inv_deg = 1.0 / static_cast<double>(ring.size());
  Vec3 mean = Vec3::Zero();
  for (int u : ring) mean += p[u];
  return p[v] - mean * inv_deg;
}

// Appends coordinate c of v, then coordinate c of every ring vertex.
void append_ring_coordinate(std::vector<int>& support, int v, std::span<const int> ring, int c) {
  support.push_back(3 * v + c);
  for (int u : ring) support.push_back(3 * u + c);
}

class MidpointFairness final : public Term {
 public:
  MidpointFairness(bool tangential, bool include_boundary)
      : tangential_(tangential), include_boundary_(include_boundary) {}

  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    vertices_ = fair_vertices(m, include_boundary_);
    std::vector<int> support;
    for (int v : vertices_) {
      const auto ring = m.vertex_neighbors(v);
      if (tangential_) {
        support.clear();
        for (int c = 0; c < 3; ++c) support.push_back(3 * v + c);
        for (int u : ring)
          for (int c = 0; c < 3; ++c) support.push_back(3 * u + c);
        for (int k = 0; k < 2; ++k) s.add_row(support, v);
      } else {
        for (int c = 0; c < 3; ++c) {
          support.clear();
          append_ring_coordinate(support, v, ring, c);
          s.add_row(support, v);
        }
      }
    }
    inv_area_.assign(vertices_.size(), 1.0);
    tangent_.assign(2 * vertices_.size(), Vec3::Zero());
  }

  void refresh(const Context& c) override {
    const auto& g = *c.geometry;
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const int v = vertices_[k];
      const double a = g.vertex_area[v];
      inv_area_[k] = a > 0 ? 1.0 / a : 0.0;
      if (tangential_) tangent_basis(g.vertex_normal[v], tangent_[2 * k], tangent_[2 * k + 1]);
    }
  }

  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    const int per = tangential_ ? 2 : 3;
    for (int r = begin; r < end; ++r) {
      const int k = r / per, comp = r % per;
      const int v = vertices_[k];
      const auto ring = m.vertex_neighbors(v);
      double inv_deg;
      const Vec3 d = ring_offset(p, v, ring, inv_deg);
      const double s = inv_area_[k];
      double* g = out.gradient(r);
      if (tangential_) {
        const Vec3& t = tangent_[2 * k + comp];
        out.residual(r) = s * t.dot(d);
        for (int i = 0; i < 3; ++i) g[i] = s * t[i];
        for (size_t j = 0; j < ring.size(); ++j)
          for (int i = 0; i < 3; ++i) g[3 + 3 * j + i] = -s * inv_deg * t[i];
      } else {
        out.residual(r) = s * d[comp];
        g[0] = s;
        for (size_t j = 0; j < ring.size(); ++j) g[1 + j] = -s * inv_deg;
      }
    }
  }

 private:
  bool tangential_, include_boundary_;
  std::vector<int> vertices_;
  std::vector<double> inv_area_;
  std::vector<Vec3> tangent_;
};

class SquaredMidpoint final : public Term {
 public:
  SquaredMidpoint(bool per_coordinate, bool include_boundary)
      : per_coordinate_(per_coordinate), include_boundary_(include_boundary) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    vertices_ = fair_vertices(m, include_boundary_);
    std::vector<int> support;
    for (int v : vertices_) {
      const auto ring = m.vertex_neighbors(v);
      const int rows = per_coordinate_ ? 3 : 1;
      for (int c = 0; c < rows; ++c) {
        support.clear();
        for (int k = per_coordinate_ ? c : 0; k < (per_coordinate_ ? c + 1 : 3); ++k)
          append_ring_coordinate(support, v, ring, k);
        s.add_row(support, v);
      }
    }
    inv_area2_.assign(vertices_.size(), 1.0);
  }
  void refresh(const Context& c) override {
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const double a = c.geometry->vertex_area[vertices_[k]];
      inv_area2_[k] = a > 0 ? 1.0 / (a * a) : 0.0;
    }
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    const int per = per_coordinate_ ? 3 : 1;
    for (int r = begin; r < end; ++r) {
      const int k = r / per, comp = r % per;
      const int v = vertices_[k];
      const auto ring = m.vertex_neighbors(v);
      double inv_deg;
      const Vec3 d = ring_offset(p, v, ring, inv_deg);
      const double s = inv_area2_[k];
      double* g = out.gradient(r);
      const int c0 = per_coordinate_ ? comp : 0, c1 = per_coordinate_ ? comp + 1 : 3;
      double res = 0;
      int o = 0;
      for (int cc = c0; cc < c1; ++cc) {
        res += d[cc] * d[cc];
        g[o++] = 2 * s * d[cc];
        for (size_t j = 0; j < ring.size(); ++j) g[o++] = -2 * s * d[cc] * inv_deg;
      }
      out.residual(r) = s * res;
    }
  }

 private:
  bool per_coordinate_, include_boundary_;
  std::vector<int> vertices_;
  std::vector<double> inv_area2_;
};

// 1 / A_v per vertex (0 where the area vanishes), A_v the per-iteration vertex area.
void inverse_vertex_areas(const Context& c, std::vector<double>& inv_area) {
  for (size_t v = 0; v < inv_area.size(); ++v) {
    const double a = c.geometry->vertex_area[v];
    inv_area[v] = a > 0 ? 1.0 / a : 0.0;
  }
}

// The corners of the faces as (vertex, next, prev) with their row support (x, y, z of each
// in that order), in face order: the rows of fairness_edge_length.
template <class Add>
void for_each_corner(const Mesh& m, Add add) {
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fv = m.face_vertices(f);
    const int d = static_cast<int>(fv.size());
    for (int k = 0; k < d; ++k) {
      const int i = fv[k], next = fv[(k + 1) % d], prev = fv[(k + d - 1) % d];
      const std::array<int, 9> support{3 * i, 3 * i + 1, 3 * i + 2, 3 * next, 3 * next + 1, 3 * next + 2, 3 * prev,
                                       3 * prev + 1, 3 * prev + 2};
      add(i, next, prev, std::span<const int>(support));
    }
  }
}

class EdgeLength final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for_each_corner(m, [&](int i, int next, int prev, std::span<const int> support) {
      corners_.push_back({i, next, prev});
      s.add_row(support, i);
    });
    inv_area_.assign(m.num_vertices(), 1.0);
  }
  void refresh(const Context& c) override { inverse_vertex_areas(c, inv_area_); }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const auto& k = corners_[r];
      const Vec3 a = p[k.next] - p[k.vertex], b = p[k.prev] - p[k.vertex];
      const double s = inv_area_[k.vertex];
      out.residual(r) = s * (a.squaredNorm() - b.squaredNorm());
      double* g = out.gradient(r);
      for (int i = 0; i < 3; ++i) {
        g[i] = s * 2 * (b[i] - a[i]);
        g[3 + i] = s * 2 * a[i];
        g[6 + i] = -s * 2 * b[i];
      }
    }
  }

 private:
  struct CornerRef {
    int vertex, next, prev;
  };
  std::vector<CornerRef> corners_;
  std::vector<double> inv_area_;
};

// fairness_edge_length_autodiff: the rows of fairness_edge_length written as the residual
// only (kappa/residual_term.h), the gradient by dual numbers. Both are kept: the generic
// suite checks this one like the hand-written one, and `kappa bench autodiff` times the
// two (docs/plugins.md, "Residual-only terms").
class EdgeLengthAutodiff final : public QuadraticResidualTerm<EdgeLengthAutodiff, 9> {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for_each_corner(m, [&](int i, int, int, std::span<const int> support) {
      vertex_.push_back(i);
      add_residual_group(s, support, i);
    });
    inv_area_.assign(m.num_vertices(), 1.0);
  }
  void refresh(const Context& c) override { inverse_vertex_areas(c, inv_area_); }
  // in: the corner's vertex, its successor and its predecessor in the face (x, y, z each).
  template <class T>
  void residual(const Context&, int corner, const T* in, T* out) const {
    T next2 = 0.0, prev2 = 0.0;
    for (int i = 0; i < 3; ++i) {
      const T a = in[3 + i] - in[i], b = in[6 + i] - in[i];
      next2 += a * a;
      prev2 += b * b;
    }
    out[0] = inv_area_[vertex_[corner]] * (next2 - prev2);
  }

 private:
  std::vector<int> vertex_;  // per corner
  std::vector<double> inv_area_;
};

class GaussImage final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const auto& n = s.variables().block(s.require_block("face_normal"));
    offset_ = n.offset;
    std::vector<int> support;
    for (int f = 0; f < m.num_faces(); ++f) {
      const int first = static_cast<int>(neighbors_.size());
      int h = m.face_halfedge(f);
      for (int k = 0; k < m.face_degree(f); ++k, h = m.next(h)) {
        const int g = m.face(Mesh::twin(h));
        if (g >= 0) neighbors_.push_back(g);
      }
      if (static_cast<int>(neighbors_.size()) == first) continue;
      faces_.push_back(f);
      start_.push_back(first);
      for (int c = 0; c < 3; ++c) {
        support.assign(1, n.index(f, c));
        for (int i = first; i < static_cast<int>(neighbors_.size()); ++i) support.push_back(n.index(neighbors_[i], c));
        s.add_row(support);
      }
    }
    start_.push_back(static_cast<int>(neighbors_.size()));
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int k = r / 3, comp = r % 3;
      const int b = start_[k], e = start_[k + 1];
      const double inv = 1.0 / (e - b);
      double mean = 0;
      for (int i = b; i < e; ++i) mean += c.x[offset_ + 3 * neighbors_[i] + comp];
      out.residual(r) = c.x[offset_ + 3 * faces_[k] + comp] - inv * mean;
      double* g = out.gradient(r);
      g[0] = 1.0;
      for (int i = b; i < e; ++i) g[1 + i - b] = -inv;
    }
  }

 private:
  int offset_ = 0;
  std::vector<int> faces_, start_, neighbors_;
};

// ---------------------------------------------------------------------------------------
// dirichlet_step (damping): the Dirichlet energy of the linear map from each triangle of
// the current iterate x0 (the reference, refreshed every iteration) to its image under x,
//   E = sum_t A0_t / 2 |D_t|^2,   D_t = [x_b - x_a, x_c - x_a] M0_t^-1   (3 x 2),
// M0_t the triangle's edge matrix in an orthonormal frame of its own plane at x0; six rows
// sqrt(A0_t / 2) D_t per triangle (polygons: a fan from their first corner), linear in x.
// E(x0) is the area of x0, its gradient there the area gradient, and E(x) >= area(x) for
// every x (|D|^2 / 2 >= det): minimising it alone is the Pinkall-Polthier step, which
// never raises the area. With `majorize` false the rows measure the displacement,
// sqrt(A0_t / 2) (D_t(x) - D_t(x0)): a step metric that is zero at x0 (Dirichlet
// energy of the step; rigid translations are free).
class DirichletStep final : public Term {
 public:
  explicit DirichletStep(bool majorize) : majorize_(majorize) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      for (size_t k = 1; k + 1 < fv.size(); ++k) {
        const int a = fv[0], b = fv[k], c = fv[k + 1];
        triangles_.push_back({a, b, c});
        for (int col = 0; col < 2; ++col)
          for (int i = 0; i < 3; ++i) s.add_row({3 * a + i, 3 * b + i, 3 * c + i}, a);
      }
    }
    frames_.assign(triangles_.size(), Frame{});
  }
  void initialize(const Context& c, std::span<double>) override { refresh(c); }
  void refresh(const Context& c) override {
    const Vec3* p = c.positions();
    for (size_t t = 0; t < triangles_.size(); ++t) {
      const auto& tr = triangles_[t];
      Frame& fr = frames_[t];
      const Vec3 e1 = p[tr[1]] - p[tr[0]], e2 = p[tr[2]] - p[tr[0]];
      const double l1 = e1.norm();
      const Vec3 u = l1 > 0 ? Vec3(e1 / l1) : Vec3::UnitX();
      const Vec3 w = e2 - e2.dot(u) * u;
      const double l2 = w.norm();
      const double area = 0.5 * l1 * l2;
      if (!(area > 1e-300)) {
        fr.scale = 0.0;
        fr.inv.setZero();
        fr.d0.setZero();
        continue;
      }
      Eigen::Matrix2d m0;
      m0 << l1, e2.dot(u), 0.0, l2;
      fr.inv = m0.inverse();
      fr.scale = std::sqrt(0.5 * area);
      Eigen::Matrix<double, 3, 2> e;
      e << e1, e2;
      fr.d0 = e * fr.inv;
    }
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const int t = r / 6, col = (r % 6) / 3, i = r % 3;
      const auto& tr = triangles_[t];
      const Frame& fr = frames_[t];
      const double cb = fr.scale * fr.inv(0, col), cc = fr.scale * fr.inv(1, col);
      double* g = out.gradient(r);
      g[0] = -(cb + cc);
      g[1] = cb;
      g[2] = cc;
      double v = cb * (p[tr[1]][i] - p[tr[0]][i]) + cc * (p[tr[2]][i] - p[tr[0]][i]);
      if (!majorize_) v -= fr.scale * fr.d0(i, col);
      out.residual(r) = v;
    }
  }

 private:
  struct Frame {
    Eigen::Matrix2d inv = Eigen::Matrix2d::Zero();
    Eigen::Matrix<double, 3, 2> d0 = Eigen::Matrix<double, 3, 2>::Zero();
    double scale = 0.0;
  };
  bool majorize_;
  std::vector<std::array<int, 3>> triangles_;
  std::vector<Frame> frames_;
};

// ---------------------------------------------------------------------------------------
// laplace_step (damping): sum over interior edges of w_e |x_i - x_j|^2 with the cotangent
// weight of the current iterate clamped from below, w_e = max((cot a + cot b) / 4,
// 1e-2 of the mean), a per-iteration constant; three rows sqrt(w_e) (x_i - x_j) per edge.
// Its minimiser with the boundary fixed is a harmonic map with positive weights: by the
// maximum principle it stays inside the boundary's convex hull and, for a planar convex
// boundary, folds no face (Tutte). With positive cotangent weights it is dirichlet_step.
class LaplaceStep final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int e = 0; e < m.num_edges(); ++e) {
      const int h = m.edge_halfedge(e);
      const int a = m.from(h), b = m.to(h);
      edges_.push_back({a, b, h});
      for (int i = 0; i < 3; ++i) s.add_row({3 * a + i, 3 * b + i}, a);
    }
    weight_.assign(edges_.size(), 0.0);
  }
  void initialize(const Context& c, std::span<double>) override { refresh(c); }
  void refresh(const Context& c) override {
    const Mesh& m = *c.mesh;
    const Vec3* p = c.positions();
    auto cot_opposite = [&](int h) {  // cotangent at the corner opposite halfedge h (triangles)
      const int f = m.face(h);
      if (f < 0 || m.face_degree(f) != 3) return 0.0;
      const Vec3 o = p[m.to(m.next(h))];
      const Vec3 u = p[m.from(h)] - o, w = p[m.to(h)] - o;
      const double cr = u.cross(w).norm();
      return cr > 0 ? u.dot(w) / cr : 0.0;
    };
    double sum = 0.0;
    for (size_t k = 0; k < edges_.size(); ++k) {
      const int h = edges_[k].halfedge;
      weight_[k] = 0.25 * (cot_opposite(h) + cot_opposite(Mesh::twin(h)));
      sum += std::abs(weight_[k]);
    }
    const double floor = edges_.empty() ? 0.0 : 1e-2 * sum / static_cast<double>(edges_.size());
    for (double& w : weight_) w = std::sqrt(std::max(w, floor));
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const auto& e = edges_[r / 3];
      const int i = r % 3;
      const double w = weight_[r / 3];
      out.residual(r) = w * (p[e.a][i] - p[e.b][i]);
      double* g = out.gradient(r);
      g[0] = w;
      g[1] = -w;
    }
  }

 private:
  struct Edge {
    int a, b, halfedge;
  };
  std::vector<Edge> edges_;
  std::vector<double> weight_;  // sqrt of the clamped weight
};

// Per-triangle linearised rows: one group of `rows` rows for each triangle of every face's
// fan from its first corner (faces where `keep` is 0 skipped; empty: all), in triangles_.
class FanTriangleTerm : public LinearizedTerm {
 protected:
  void declare_fan_triangles(RowSetup& s, int rows, const std::vector<char>& keep = {}) {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f) {
      if (!keep.empty() && !keep[f]) continue;
      const auto fv = m.face_vertices(f);
      for (size_t k = 1; k + 1 < fv.size(); ++k) {
        const std::array<int, 3> t{fv[0], fv[k], fv[k + 1]};
        std::array<int, 9> support;
        for (int j = 0; j < 3; ++j)
          for (int c = 0; c < 3; ++c) support[3 * j + c] = 3 * t[j] + c;
        add_linearized_group(s, support, rows, t[0]);
        triangles_.push_back(t);
      }
    }
  }
  std::vector<std::array<int, 3>> triangles_;
};

// ---------------------------------------------------------------------------------------
// conformal_distortion (fairness): per triangle (polygons: a fan from the first corner)
// the two rows sqrt(A_t) (G00 - G11, 2 G01) / sqrt(det G), G = D^T D the metric of the
// map D from the input triangle (its own orthonormal frame, area A_t) to the current one.
// The squared rows are A_t (s1 / s2 + s2 / s1 - 2), s1, s2 the eigenvalues of G (the
// conformal, "MIPS", distortion): zero exactly when the triangle is similar to its input,
// invariant under rigid motions and scaling, and unbounded as a triangle collapses to a
// needle or a cap (a barrier). It keeps triangle shapes through large deformations
// without resisting a change of size. Rows linearised exactly (kappa/autodiff.h).
class ConformalDistortion final : public FanTriangleTerm {
 public:
  // The reference triangles: the input's; the current iterate's, refreshed every
  // iteration (a step metric: zero at the iterate, it penalises the shear of a step, not
  // its size or bend); or the equilateral triangle (a shape-quality measure that does not
  // remember the input, zero exactly for equilateral triangles).
  enum class Reference { input, step, equilateral };
  explicit ConformalDistortion(Reference reference) : of_step_(reference == Reference::step),
                                                      equilateral_(reference == Reference::equilateral) {}
  // The step variant's reference moves with every refresh: not one fixed function.
  bool linearized() const override { return !of_step_; }
  void declare_rows(RowSetup& s) override {
    declare_fan_triangles(s, 2);
    reference_.assign(triangles_.size(), Metric{});
  }
  void initialize(const Context& c, std::span<double> x) override {
    set_reference(reinterpret_cast<const Vec3*>(x.data()));
    LinearizedTerm::initialize(c, x);
  }
  void prepare(const Context& c) override {
    if (of_step_) set_reference(c.positions());
  }
  void set_reference(const Vec3* p) {
    for (size_t k = 0; k < triangles_.size(); ++k) {
      const auto& t = triangles_[k];
      const Vec3 e1 = p[t[1]] - p[t[0]], e2 = p[t[2]] - p[t[0]];
      double l1 = e1.norm();
      Metric& r = reference_[k];
      if (!(l1 > 0)) continue;
      const Vec3 u = e1 / l1;
      double a = e2.dot(u), h = (e2 - a * u).norm();
      if (!(h > 0)) continue;
      r.weight = std::sqrt(0.5 * l1 * h);
      // The conformal distortion does not depend on the reference's size: the unit
      // equilateral triangle serves every face.
      if (equilateral_) {
        a = 0.5;
        h = 0.5 * std::sqrt(3.0);
        l1 = 1.0;
      }
      // M = [[l1, a], [0, h]], inverse [[1/l1, -a/(l1 h)], [0, 1/h]].
      r.inv << 1.0 / l1, -a / (l1 * h), 0.0, 1.0 / h;
    }
  }
  void linearize(const Context& c, int g, std::span<double> values, double* jac) const override {
    const auto& t = triangles_[g];
    const Metric& r = reference_[g];
    const Vec3* p = c.positions();
    using D = Dual<9>;
    std::array<D, 9> q;
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) q[3 * j + k] = D::variable(3 * j + k, p[t[j]][k]);
    std::array<D, 3> e1, e2, c0, c1;
    for (int k = 0; k < 3; ++k) {
      e1[k] = q[3 + k] - q[k];
      e2[k] = q[6 + k] - q[k];
    }
    for (int k = 0; k < 3; ++k) {
      c0[k] = e1[k] * r.inv(0, 0) + e2[k] * r.inv(1, 0);
      c1[k] = e1[k] * r.inv(0, 1) + e2[k] * r.inv(1, 1);
    }
    D g00 = c0[0] * c0[0] + c0[1] * c0[1] + c0[2] * c0[2];
    D g11 = c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2];
    D g01 = c0[0] * c1[0] + c0[1] * c1[1] + c0[2] * c1[2];
    const D det = g00 * g11 - g01 * g01;
    if (!(det.v > 0) || r.weight == 0.0) {
      values[0] = values[1] = 0.0;
      std::fill(jac, jac + 18, 0.0);
      return;
    }
    const D root = sqrt(det);
    const D r0 = r.weight * (g00 - g11) / root, r1 = r.weight * 2.0 * g01 / root;
    values[0] = r0.v;
    values[1] = r1.v;
    for (int k = 0; k < 9; ++k) {
      jac[k] = r0.d[k];
      jac[9 + k] = r1.d[k];
    }
  }

 private:
  struct Metric {
    Eigen::Matrix2d inv = Eigen::Matrix2d::Zero();
    double weight = 0.0;  // sqrt of the reference triangle's area
  };
  bool of_step_, equilateral_;
  std::vector<Metric> reference_;
};

// ---------------------------------------------------------------------------------------
// area_distortion (fairness): per triangle (polygons: a fan from the first corner) the row
// sqrt(A0) log(A / A0), A0 the input triangle's area, A the current one's: the squared rows
// are sum A0 log^2(A / A0), zero where every triangle keeps its size, cheap for a change of
// a few times and unbounded as a triangle shrinks to nothing. conformal_distortion holds
// shapes and lets sizes go, so under a flow that absorbs a protrusion (a tail, a finger:
// the conformal maps of such regions shrink them exponentially) a shape-keeping triangle
// can shrink to 1e-8 of the mean and jam every later step; this term holds the sizes. Not
// scale invariant: on a closed mesh it also fixes the scale that a Willmore energy leaves
// free. With `closed_only`, rows only on the connected components without a boundary: there
// a scale-invariant energy (sum H^2 A) leaves the size free, a null direction of its model
// that the flow drifts along; on a component with a boundary the boundary fixes the size
// and the areas must change (a head shrinking toward the disc over its neck). Rows
// linearised exactly (first derivatives by kappa/autodiff.h).
// area_floor (fairness), the same class with a floor r: the row sqrt(A0) max(0, r A0 / A - 1),
// nothing while a triangle keeps r of its input area, then a barrier growing as 1 / A (the
// log above grows too slowly to stop a collapse; docs/numerics.md F12).
class AreaDistortion final : public FanTriangleTerm {
 public:
  // floor > 0: the one-sided barrier of area_floor instead, sqrt(A0) max(0, floor A0 / A - 1).
  explicit AreaDistortion(bool closed_only, double floor = 0.0) : closed_only_(closed_only), floor_(floor) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<char> keep(m.num_faces(), 1);
    if (closed_only_) {
      // Components by faces sharing a vertex; a component with a boundary vertex is dropped.
      std::vector<int> component(m.num_faces(), -1), stack;
      for (int f0 = 0; f0 < m.num_faces(); ++f0) {
        if (component[f0] >= 0) continue;
        std::vector<int> members;
        bool open = false;
        component[f0] = f0;
        stack.push_back(f0);
        while (!stack.empty()) {
          const int f = stack.back();
          stack.pop_back();
          members.push_back(f);
          for (int v : m.face_vertices(f)) {
            open = open || m.is_boundary_vertex(v);
            for (int g : m.vertex_faces(v))
              if (component[g] < 0) {
                component[g] = f0;
                stack.push_back(g);
              }
          }
        }
        if (open)
          for (int f : members) keep[f] = 0;
      }
    }
    declare_fan_triangles(s, 1, keep);
    reference_.assign(triangles_.size(), 0.0);
  }
  void initialize(const Context& c, std::span<double> x) override {
    const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
    for (size_t k = 0; k < triangles_.size(); ++k) {
      const auto& t = triangles_[k];
      reference_[k] = 0.5 * (p[t[1]] - p[t[0]]).cross(p[t[2]] - p[t[0]]).norm();
    }
    LinearizedTerm::initialize(c, x);
  }
  void linearize(const Context& c, int g, std::span<double> values, double* jac) const override {
    const auto& t = triangles_[g];
    const double a0 = reference_[g];
    const Vec3* p = c.positions();
    using D = Dual<9>;
    std::array<D, 9> q;
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) q[3 * j + k] = D::variable(3 * j + k, p[t[j]][k]);
    std::array<D, 3> e1, e2;
    for (int k = 0; k < 3; ++k) {
      e1[k] = q[3 + k] - q[k];
      e2[k] = q[6 + k] - q[k];
    }
    const D cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
    const D twice = cx * cx + cy * cy + cz * cz;  // (2 A)^2
    if (!(a0 > 0) || !(twice.v > 0)) {
      values[0] = 0.0;
      std::fill(jac, jac + 9, 0.0);
      return;
    }
    const double w = std::sqrt(a0);
    if (floor_ > 0) {
      // floor A0 / A - 1 = 2 floor A0 / sqrt((2A)^2) - 1 where positive; d u^(-1/2) = -du / (2 u^(3/2)).
      const double q = 2.0 * floor_ * a0 / std::sqrt(twice.v);
      values[0] = q > 1.0 ? w * (q - 1.0) : 0.0;
      for (int k = 0; k < 9; ++k) jac[k] = q > 1.0 ? -w * q * 0.5 * twice.d[k] / twice.v : 0.0;
      return;
    }
    // log(A / A0) = 1/2 log((2A)^2) - log(2 A0); d log u = du / u.
    values[0] = w * (0.5 * std::log(twice.v) - std::log(2.0 * a0));
    for (int k = 0; k < 9; ++k) jac[k] = w * 0.5 * twice.d[k] / twice.v;
  }

 private:
  bool closed_only_ = false;
  double floor_ = 0.0;
  std::vector<double> reference_;  // the input triangles' areas
};

void register_fairness(Registry* r) {
  r->add_term({"conformal_distortion", RowClass::fairness,
               "sqrt(A) (G00 - G11, 2 G01) / sqrt(det G) per triangle, G the metric of the map from the input "
               "triangle: the conformal distortion s1/s2 + s2/s1 - 2, a barrier against collapse that keeps shapes, "
               "not sizes",
               {}, [](const nlohmann::json&) { return std::make_unique<ConformalDistortion>(ConformalDistortion::Reference::input); }});
  r->add_term({"area_distortion", RowClass::fairness,
               "sqrt(A0) log(A / A0) per triangle, A0 its input area: sum A0 log^2(A / A0), a barrier against "
               "collapse that keeps sizes (conformal_distortion keeps shapes)",
               {{"closed_only", false,
                 "rows only on the connected components without a boundary (where a scale-invariant energy leaves "
                 "the size free)"}},
               [](const nlohmann::json& p) { return std::make_unique<AreaDistortion>(p.at("closed_only").get<bool>()); }});
  r->add_term({"area_floor", RowClass::fairness,
               "sqrt(A0) max(0, ratio A0 / A - 1) per triangle, A0 its input area: free above ratio A0, a barrier "
               "growing as 1 / A below (area_distortion's log barrier is too weak to stop a collapse)",
               {{"ratio", 1e-2, "the fraction of its input area a triangle may shrink to freely, in (0, 1]"},
                {"closed_only", false,
                 "rows only on the connected components without a boundary (where a scale-invariant energy leaves "
                 "the size free)"}},
               [](const nlohmann::json& p) {
                 const double ratio = p.at("ratio").get<double>();
                 if (!(ratio > 0 && ratio <= 1)) throw RecipeError("area_floor: param ratio must be in (0, 1]");
                 return std::make_unique<AreaDistortion>(p.at("closed_only").get<bool>(), ratio);
               }});
  r->add_term({"shape_regularity", RowClass::fairness,
               "sqrt(A) (G00 - G11, 2 G01) / sqrt(det G) per triangle, G the metric of the map from the "
               "equilateral triangle: s1/s2 + s2/s1 - 2, zero for equilateral triangles; keeps triangles shaped "
               "without remembering the input (spikes and slivers cost, any shape change does not)",
               {}, [](const nlohmann::json&) { return std::make_unique<ConformalDistortion>(ConformalDistortion::Reference::equilateral); }});
  r->add_term({"conformal_step", RowClass::damping,
               "conformal_distortion of the step: the map from the current iterate's triangles (a step metric "
               "that lets triangles grow, shrink and bend, not shear)",
               {}, [](const nlohmann::json&) { return std::make_unique<ConformalDistortion>(ConformalDistortion::Reference::step); }});
  r->add_term({"laplace_step", RowClass::damping,
               "sum of max(cotangent weight, 1e-2 mean) |x_i - x_j|^2 over the edges, weights of the current "
               "iterate: a positive harmonic-map step (no folds for planar convex boundaries)",
               {}, [](const nlohmann::json&) { return std::make_unique<LaplaceStep>(); }});
  r->add_term({"dirichlet_step", RowClass::damping,
               "Dirichlet energy of the map from the current iterate's triangles to the step's (Pinkall-Polthier); "
               "majorize: of the positions (>= area, equal at the iterate), else of the displacement",
               {{"majorize", true, "rows of the positions (a majoriser of the area) rather than of the step"}},
               [](const nlohmann::json& p) { return std::make_unique<DirichletStep>(p.at("majorize").get<bool>()); }});
  const std::vector<ParamSpec> params = {
      {"include_boundary", false, "also fair boundary vertices (their neighbours are along the boundary and inside)"}};
  r->add_term({"fairness_laplacian", RowClass::fairness,
               "linear midpoint fairness (1/A_i)(v_i - mean of neighbours) (thesis 4.3)", params,
               [](const nlohmann::json& p) {
                 return std::make_unique<MidpointFairness>(false, p.at("include_boundary").get<bool>());
               }});
  r->add_term({"fairness_tangential", RowClass::fairness,
               "tangential midpoint fairness (1/A_i) P_i (v_i - mean of neighbours) (thesis 4.3)", params,
               [](const nlohmann::json& p) {
                 return std::make_unique<MidpointFairness>(true, p.at("include_boundary").get<bool>());
               }});
  r->add_term({"fairness_squared_midpoint", RowClass::fairness,
               "squared midpoint fairness (1/A_i^2)(v_i - mean of neighbours)^2, per coordinate (thesis 4.3)",
               {params[0], {"per_coordinate", true, "one row per coordinate (the thesis found it better) or one for |.|^2"}},
               [](const nlohmann::json& p) {
                 return std::make_unique<SquaredMidpoint>(p.at("per_coordinate").get<bool>(),
                                                          p.at("include_boundary").get<bool>());
               }});
  r->add_term({"fairness_edge_length", RowClass::fairness,
               "edge lengths equal within faces: (1/A_i)(|v_next - v_i|^2 - |v_prev - v_i|^2) per corner (thesis 4.3)",
               {},
               [](const nlohmann::json&) { return std::make_unique<EdgeLength>(); }});
  r->add_term({"fairness_edge_length_autodiff", RowClass::fairness,
               "fairness_edge_length with the gradient by dual numbers (kappa/residual_term.h): the same rows, for "
               "comparison (kappa bench autodiff)",
               {},
               [](const nlohmann::json&) { return std::make_unique<EdgeLengthAutodiff>(); }});
  r->add_term({"fairness_gauss_image", RowClass::fairness,
               "Gauss-image fairness: each face normal near the mean of its neighbours' (thesis 4.3, [36])",
               {},
               [](const nlohmann::json&) { return std::make_unique<GaussImage>(); }});
}

}  // namespace

KAPPA_PLUGIN("fairness", "0.1.0", register_fairness)
