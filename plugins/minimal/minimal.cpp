// Plugin "minimal": minimal surfaces through the mean curvature vector (thesis 5.1,
// "Version H(v)"; thesis 2.31-2.33).
//
// For a face f with winding ... -> p -> k -> q -> ... the gradient of its area with
// respect to v_k is 1/2 n_f x (v_p - v_q) (exact for planar polygons, and for triangles
// 1/2 n_f x e with e the edge opposite v_k). Its sum over the faces around an interior
// vertex is the integrated mean curvature normal, zero exactly at a critical point of
// the area.
//   normal_cross_edge (hard): c_h - n_f x (v_p - v_q) = 0 per corner h of an interior
//     vertex (h the halfedge p -> k of f), block "normal_cross_edge" (halfedge, 3);
//     entries of other halfedges are fixed and unused. Needs "face_normal".
//   mean_curvature_vector (target): 1/2 sum over the corners at k of c_h = 0, 3 rows
//     per interior vertex k.
#include <kappa/kappa.h>
#include <kappa/autodiff.h>
#include <kappa/linearized_term.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

namespace {

using namespace kappa;

// ---------------------------------------------------------------------------------------
// area (energy, target): the area of every face (half the norm of its Newell vector), one
// energy element per face with its exact gradient and Hessian, so that the optimizer takes
// Newton steps on the total area. With "H" != 0 it is the CMC energy
//   A - 2 H V,
// V the signed volume enclosed by the surface and the cone from `origin` over its boundary
// (the boundary's centroid at initialisation; the centroid of the mesh if it is closed):
// its critical points with the boundary fixed have mean curvature H everywhere (DESIGN
// sign: H > 0 bends away from the normal, a sphere with outward normals has H = 1/R).
// H in model units; normalised internally.
class AreaEnergy final : public Term {
 public:
  // `volume` > 0: the enclosed volume is prescribed (model units^3) and H, now the
  // Lagrange multiplier of that constraint (2H = lambda), starts from `mean_curvature`.
  AreaEnergy(double mean_curvature, double volume) : mean_curvature_(mean_curvature), volume_(volume) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<int> support;
    for (int f = 0; f < m.num_faces(); ++f) {
      support.clear();
      for (int v : m.face_vertices(f))
        for (int c = 0; c < 3; ++c) support.push_back(3 * v + c);
      s.add_element(support, m.face_vertices(f)[0]);
    }
  }
  void initialize(const Context& c, std::span<double> x) override {
    const Mesh& m = *c.mesh;
    const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
    origin_.setZero();
    int count = 0;
    for (const auto& loop : m.boundary_loops())
      for (int v : loop) {
        origin_ += p[v];
        ++count;
      }
    if (count == 0)
      for (int v = 0; v < m.num_vertices(); ++v)
        if (!m.is_isolated_vertex(v)) {
          origin_ += p[v];
          ++count;
        }
    if (count > 0) origin_ /= count;
    scale_ = c.length_scale;
    two_h_ = 2.0 * mean_curvature_ * c.length_scale;
    if (volume_ > 0) {
      target_ = volume_ / (scale_ * scale_ * scale_);
      double area = 0.0;
      for (int f = 0; f < m.num_faces(); ++f) area += c.geometry->face_area[f];
      // The penalty of the augmented Lagrangian: (rho / 2) (V - V0)^2 with rho such that a
      // volume error of 1% costs 1% of the area.
      rho_ = 2.0 * area / (1e-2 * target_ * target_);
      refresh_volume(c, p);
    }
  }
  void refresh(const Context& c) override {
    if (volume_ > 0) refresh_volume(c, c.positions());
  }
  void accept(const Context& c) override {
    if (volume_ > 0) two_h_ -= rho_ * (volume_now_ - target_);  // lambda <- lambda - rho c
  }
  bool rank_one(const Context& c, double& weight, std::vector<std::pair<int, double>>& u) const override {
    if (!(volume_ > 0)) return false;
    const Mesh& m = *c.mesh;
    const Vec3* x = c.positions();
    std::vector<Vec3> p;
    std::vector<double> g;
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      p.assign(fv.size(), Vec3::Zero());
      for (size_t k = 0; k < fv.size(); ++k) p[k] = x[fv[k]];
      g.resize(3 * fv.size());
      polygon_cone_volume_derivatives(p, origin_, g.data(), nullptr);
      for (size_t k = 0; k < fv.size(); ++k)
        for (int i = 0; i < 3; ++i) u.emplace_back(3 * fv[k] + i, g[3 * k + i]);
    }
    weight = rho_;
    return true;
  }
  void evaluate_elements(const Context& c, int begin, int end, const ElementOutput& out) const override {
    const Mesh& m = *c.mesh;
    const Vec3* x = c.positions();
    std::array<Vec3, 16> small;
    std::vector<Vec3> large;
    std::array<double, 48> g_small;
    std::vector<double> g_large, h_large;
    std::array<double, 48 * 48> h_small;
    // Energy A_f - lambda V_f; its derivatives use lambda - rho (V - V0), the derivative of
    // the augmented Lagrangian's (rho / 2)(V - V0)^2 + lambda V0, whose value element 0 carries.
    const double lambda = two_h_;
    const double slope = volume_ > 0 ? lambda - rho_ * (volume_now_ - target_) : lambda;
    for (int f = begin; f < end; ++f) {
      const auto fv = m.face_vertices(f);
      const size_t d = fv.size();
      std::span<Vec3> p;
      if (d <= small.size()) {
        p = std::span<Vec3>(small.data(), d);
      } else {
        large.resize(d);
        p = std::span<Vec3>(large);
      }
      for (size_t k = 0; k < d; ++k) p[k] = x[fv[k]];
      double e = polygon_area_derivatives(p, out.gradient(f), out.hessian(f));
      if (slope != 0.0 || lambda != 0.0) {
        const int n = static_cast<int>(3 * d);
        double* gv = g_small.data();
        double* hv = h_small.data();
        if (n > 48) {
          g_large.resize(n);
          h_large.resize(n * n);
          gv = g_large.data();
          hv = h_large.data();
        }
        e -= lambda * polygon_cone_volume_derivatives(p, origin_, gv, hv);
        double* g = out.gradient(f);
        double* h = out.hessian(f);
        for (int i = 0; i < n; ++i) g[i] -= slope * gv[i];
        for (int i = 0; i < n * n; ++i) h[i] -= slope * hv[i];
      }
      if (f == 0 && volume_ > 0) {
        const double cv = volume_now_ - target_;
        e += lambda * target_ + 0.5 * rho_ * cv * cv;
      }
      out.energy(f) = e;
    }
  }
  void metrics(const Context& c, std::vector<Metric>& out) const override {
    double area = 0;
    for (double a : c.geometry->face_area) area += a;
    const double s2 = c.length_scale * c.length_scale;
    out.push_back({"area", area * s2});
    if (volume_ > 0) {
      out.push_back({"volume", volume_now_ * s2 * c.length_scale});
      out.push_back({"volume_error", (volume_now_ - target_) / target_});
      out.push_back({"H_multiplier", 0.5 * two_h_ / c.length_scale});
    }
  }

 private:
  void refresh_volume(const Context& c, const Vec3* x) {
    const Mesh& m = *c.mesh;
    std::vector<Vec3> p;
    double v = 0.0;
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      p.assign(fv.size(), Vec3::Zero());
      for (size_t k = 0; k < fv.size(); ++k) p[k] = x[fv[k]];
      v += polygon_cone_volume_derivatives(p, origin_, nullptr, nullptr);
    }
    volume_now_ = v;
  }
  double mean_curvature_, volume_, two_h_ = 0.0;
  double scale_ = 1.0, target_ = 0.0, rho_ = 0.0, volume_now_ = 0.0;
  Vec3 origin_ = Vec3::Zero();
};

struct Corner {
  int halfedge, face, prev, next;
};

std::vector<Corner> interior_corners(const Mesh& m) {
  std::vector<Corner> c;
  for (int k = 0; k < m.num_vertices(); ++k) {
    if (m.is_boundary_vertex(k) || m.is_isolated_vertex(k)) continue;
    for (int out : m.vertex_out_halfedges(k)) {
      if (m.face(out) < 0) continue;
      const int h = m.prev(out);  // p -> k
      c.push_back({h, m.face(h), m.from(h), m.to(out)});
    }
  }
  return c;
}

class NormalCrossEdge final : public Term {
 public:
  void declare_variables(VariableSetup& s) override {
    block_ = s.create_block("normal_cross_edge", ElementKind::halfedge, 3);
    const Mesh& m = s.mesh();
    corners_ = interior_corners(m);
    std::vector<char> used(m.num_halfedges(), 0);
    for (const auto& c : corners_) used[c.halfedge] = 1;
    const auto& b = s.variables().block(block_);
    for (int h = 0; h < m.num_halfedges(); ++h)
      if (!used[h])
        for (int i = 0; i < 3; ++i) s.fix(b.index(h, i));
  }
  void declare_rows(RowSetup& s) override {
    const auto& b = s.variables().block(block_);
    const auto& n = s.variables().block(s.require_block("face_normal"));
    offset_ = b.offset;
    normal_offset_ = n.offset;
    for (const auto& c : corners_)
      for (int k = 0; k < 3; ++k) {
        const int a = (k + 1) % 3, d = (k + 2) % 3;
        s.add_row({b.index(c.halfedge, k), n.index(c.face, a), n.index(c.face, d), 3 * c.prev + a,
                   3 * c.prev + d, 3 * c.next + a, 3 * c.next + d},
                  s.mesh().to(c.halfedge));
      }
  }
  void initialize(const Context& ctx, std::span<double> x) override {
    const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
    for (const auto& c : corners_) {
      const Eigen::Map<const Vec3> n(x.data() + normal_offset_ + 3 * c.face);
      const Vec3 v = n.cross(p[c.prev] - p[c.next]);
      for (int i = 0; i < 3; ++i) x[offset_ + 3 * c.halfedge + i] = v[i];
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = ctx.positions();
    for (int r = begin; r < end; ++r) {
      const Corner& c = corners_[r / 3];
      const int k = r % 3, a = (k + 1) % 3, d = (k + 2) % 3;
      const double* n = ctx.x + normal_offset_ + 3 * c.face;
      const Vec3 e = p[c.prev] - p[c.next];
      // (n x e)_k = n_a e_d - n_d e_a
      out.residual(r) = ctx.x[offset_ + 3 * c.halfedge + k] - (n[a] * e[d] - n[d] * e[a]);
      double* g = out.gradient(r);
      g[0] = 1.0;
      g[1] = -e[d];
      g[2] = e[a];
      g[3] = n[d];   // d/d p_a
      g[4] = -n[a];  // d/d p_d
      g[5] = -n[d];  // d/d q_a
      g[6] = n[a];   // d/d q_d
    }
  }

 private:
  int block_ = -1, offset_ = 0, normal_offset_ = 0;
  std::vector<Corner> corners_;
};

class MeanCurvatureVector final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const auto& b = s.variables().block(s.require_block("normal_cross_edge"));
    std::vector<int> support;
    for (int k = 0; k < m.num_vertices(); ++k) {
      if (m.is_boundary_vertex(k) || m.is_isolated_vertex(k)) continue;
      const int first = static_cast<int>(corner_halfedges_.size());
      for (int out : m.vertex_out_halfedges(k))
        if (m.face(out) >= 0) corner_halfedges_.push_back(m.prev(out));
      vertex_start_.push_back(first);
      for (int c = 0; c < 3; ++c) {
        support.clear();
        for (int i = first; i < static_cast<int>(corner_halfedges_.size()); ++i)
          support.push_back(b.index(corner_halfedges_[i], c));
        s.add_row(support, k);
      }
    }
    vertex_start_.push_back(static_cast<int>(corner_halfedges_.size()));
    offset_ = b.offset;
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int k = r / 3, c = r % 3;
      double sum = 0.0;
      double* g = out.gradient(r);
      for (int i = vertex_start_[k], j = 0; i < vertex_start_[k + 1]; ++i, ++j) {
        sum += ctx.x[offset_ + 3 * corner_halfedges_[i] + c];
        g[j] = 0.5;
      }
      out.residual(r) = 0.5 * sum;
    }
  }

 private:
  int offset_ = 0;
  std::vector<int> corner_halfedges_, vertex_start_;
};

// ---------------------------------------------------------------------------------------
// mean_curvature_energy (target): per interior vertex i the three rows
//   g_i / (2 sqrt(A_i)),   g_i = d area / d x_i,
// g_i the area gradient (the integrated mean curvature normal, 2 H n A_i on a smooth
// surface; the cotangent formula for triangles) and A_i the vertex area (param `area`,
// below). The sum of squares is sum |H|^2 A_i: the Willmore energy as Surface Evolver's
// sq_mean_curvature defines it (H = (k1 + k2) / 2 from the area gradient; its tangential
// part, which vanishes on a well-spaced mesh, counts too and keeps vertices spaced). Rows
// linearised exactly at every refresh (kappa/linearized_term.h). Scale invariant.
// The Gauss-Bonnet part of the total curvature sum (k1^2 + k2^2) A = sum (4 H^2 - 2 K) A:
// with K A the angle defect, sum_interior K A = 2 pi chi - sum_b (pi - theta_b) (theta_b
// the angle sum at boundary vertex b) on a triangle mesh, so -2 sum K A equals
//     -4 pi chi + 2 sum_b (pi - theta_b),
// a function of the corner angles at the boundary only (a constant on closed meshes: there
// total curvature and Willmore energy have the same minimisers). One element per face: the
// face's share of the constant and 2 (pi / faces(b) - angle) per corner at a boundary
// vertex; exact gradient and Hessian by second-order dual numbers (kappa/autodiff.h).
// On non-planar polygons the identity is approximate (their angle sums are not (d - 2) pi).
class GaussBonnetEnergy final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<int> support;
    for (int f = 0; f < m.num_faces(); ++f) {
      support.clear();
      for (int v : m.face_vertices(f))
        for (int c = 0; c < 3; ++c) support.push_back(3 * v + c);
      s.add_element(support, m.face_vertices(f)[0]);
    }
  }
  void initialize(const Context& c, std::span<double>) override {
    const Mesh& m = *c.mesh;
    const int chi = m.num_vertices() - m.num_edges() + m.num_faces();
    face_constant_ = m.num_faces() > 0 ? -4.0 * std::numbers::pi * chi / m.num_faces() : 0.0;
    faces_at_.assign(m.num_vertices(), 0);
    for (int f = 0; f < m.num_faces(); ++f)
      for (int v : m.face_vertices(f)) ++faces_at_[v];
  }
  void evaluate_elements(const Context& c, int begin, int end, const ElementOutput& out) const override {
    const Mesh& m = *c.mesh;
    const Vec3* x = c.positions();
    for (int f = begin; f < end; ++f) {
      const auto fv = m.face_vertices(f);
      const int d = static_cast<int>(fv.size()), n = 3 * d;
      double* g = out.gradient(f);
      double* h = out.hessian(f);
      std::fill(g, g + n, 0.0);
      std::fill(h, h + n * n, 0.0);
      double e = face_constant_;
      for (int k = 0; k < d; ++k) {
        if (!m.is_boundary_vertex(fv[k])) continue;
        const int corner[3] = {(k + d - 1) % d, k, (k + 1) % d};
        std::array<Dual2<9>, 9> q;
        for (int a = 0; a < 3; ++a)
          for (int i = 0; i < 3; ++i) q[3 * a + i] = Dual2<9>::variable(3 * a + i, x[fv[corner[a]]][i]);
        std::array<Dual2<9>, 3> u, w;
        for (int i = 0; i < 3; ++i) {
          u[i] = q[i] - q[3 + i];
          w[i] = q[6 + i] - q[3 + i];
        }
        const Dual2<9> dot = u[0] * w[0] + u[1] * w[1] + u[2] * w[2];
        const Dual2<9> cx = u[1] * w[2] - u[2] * w[1], cy = u[2] * w[0] - u[0] * w[2], cz = u[0] * w[1] - u[1] * w[0];
        const Dual2<9> angle = atan2(sqrt(cx * cx + cy * cy + cz * cz), dot);
        e += 2.0 * (std::numbers::pi / faces_at_[fv[k]] - angle.v);
        for (int a = 0; a < 3; ++a)
          for (int i = 0; i < 3; ++i) {
            const int ra = 3 * corner[a] + i;
            g[ra] -= 2.0 * angle.g[3 * a + i];
            for (int b = 0; b < 3; ++b)
              for (int j = 0; j < 3; ++j) h[ra * n + 3 * corner[b] + j] -= 2.0 * angle.h[(3 * a + i) * 9 + 3 * b + j];
          }
      }
      out.energy(f) = e;
    }
  }

 private:
  double face_constant_ = 0.0;
  std::vector<int> faces_at_;
};

// The vertex area A_i of mean_curvature_energy, two ways. Barycentric: sum A_f / d_f over
// the star (each face's area shared equally among its corners). Effective: |S|, the length
// of S = sum a_f / d_f of the faces' vector areas a_f = 1/2 sum_k p_k x p_(k+1), i.e. the
// star's area projected onto the plane orthogonal to S. On a smooth, finely meshed surface
// the two agree to O(h^2); a spike (a vertex pulled out of its link) grows the barycentric
// area with its height, which lowers g^2 / 4A, but not the effective one, which depends on
// the link alone (a vector area depends only on its boundary). docs/numerics.md, F10.
class MeanCurvatureEnergy final : public LinearizedTerm {
 public:
  explicit MeanCurvatureEnergy(bool effective_area) : effective_(effective_area) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<int> support;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (!is_interior_vertex(m, v)) continue;
      Star star;
      star.vertex = v;
      star.local.push_back(v);
      for (int f : m.vertex_faces(v)) {
        star.faces.push_back(f);
        for (int u : m.face_vertices(f))
          if (std::find(star.local.begin(), star.local.end(), u) == star.local.end()) star.local.push_back(u);
      }
      for (int f : star.faces)
        for (int u : m.face_vertices(f))
          star.corner.push_back(static_cast<int>(std::find(star.local.begin(), star.local.end(), u) - star.local.begin()));
      support.clear();
      for (int u : star.local)
        for (int c = 0; c < 3; ++c) support.push_back(3 * u + c);
      add_linearized_group(s, support, 3, v);
      stars_.push_back(std::move(star));
    }
  }
  void linearize(const Context& c, int group, std::span<double> values, double* jac) const override {
    const Mesh& m = *c.mesh;
    const Vec3* x = c.positions();
    const Star& st = stars_[group];
    const int n = static_cast<int>(3 * st.local.size());
    std::vector<double> jg(3 * n, 0.0), darea(n, 0.0), fg, fh;  // d g_i / d x, d A_i / d x
    Vec3 g = Vec3::Zero();
    double area = 0.0;
    std::vector<Vec3> p;
    const int* at = st.corner.data();  // local index of each face corner, face after face
    for (int f : st.faces) {
      const auto fv = m.face_vertices(f);
      const int d = static_cast<int>(fv.size());
      p.resize(d);
      int me = 0;
      for (int k = 0; k < d; ++k) {
        p[k] = x[fv[k]];
        if (fv[k] == st.vertex) me = k;
      }
      fg.resize(3 * d);
      fh.resize(9 * d * d);
      const double a = polygon_area_derivatives(p, fg.data(), fh.data());
      area += a / d;
      for (int i = 0; i < 3; ++i) g[i] += fg[3 * me + i];
      for (int k = 0; k < d; ++k)
        for (int cc = 0; cc < 3; ++cc) {
          if (!effective_) darea[3 * at[k] + cc] += fg[3 * k + cc] / d;
          for (int i = 0; i < 3; ++i) jg[i * n + 3 * at[k] + cc] += fh[(3 * me + i) * (3 * d) + 3 * k + cc];
        }
      at += d;
    }
    if (effective_) area = effective_area(m, x, st, darea.data());
    if (!(area > 0)) {
      std::fill(values.begin(), values.end(), 0.0);
      std::fill(jac, jac + 3 * n, 0.0);
      return;
    }
    const double s = std::sqrt(area), inv = 0.5 / s, corr = 0.25 / (area * s);
    for (int i = 0; i < 3; ++i) {
      values[i] = g[i] * inv;
      for (int k = 0; k < n; ++k) jac[i * n + k] = jg[i * n + k] * inv - g[i] * darea[k] * corr;
    }
  }
  void metrics(const Context& c, std::vector<Metric>& out) const override {
    // sum |H|^2 A over the rows' vertices (scale invariant), as the rows measure it.
    const Mesh& m = *c.mesh;
    const Vec3* x = c.positions();
    double sum = 0.0;
    std::vector<Vec3> p;
    std::vector<double> fg;
    for (const Star& st : stars_) {
      Vec3 g = Vec3::Zero();
      double area = 0.0;
      for (int f : st.faces) {
        const auto fv = m.face_vertices(f);
        p.assign(fv.size(), Vec3::Zero());
        int me = 0;
        for (size_t k = 0; k < fv.size(); ++k) {
          p[k] = x[fv[k]];
          if (fv[k] == st.vertex) me = static_cast<int>(k);
        }
        fg.resize(3 * fv.size());
        area += polygon_area_derivatives(p, fg.data(), nullptr) / fv.size();
        g += Vec3(fg[3 * me], fg[3 * me + 1], fg[3 * me + 2]);
      }
      if (effective_) area = effective_area(m, x, st, nullptr);
      if (area > 0) sum += g.squaredNorm() / (4 * area);
    }
    out.push_back({"willmore_energy_h2", sum});
  }

 private:
  struct Star {
    int vertex = -1;
    std::vector<int> faces, local;  // the faces around the vertex; the support's vertices (vertex first)
    std::vector<int> corner;        // the local index of each corner of `faces`, face after face
  };

  // |S|, S = sum over the star's faces of a_f / d_f; with `gradient` (3 per local vertex,
  // overwritten) d|S| / dp = sum_f (1 / d_f) (1/2) s x (p_prev - p_next) over the faces at
  // each vertex, s = S / |S| (d (a_f . s) / d p_k = 1/2 s x (p_(k-1) - p_(k+1))).
  static double effective_area(const Mesh& m, const Vec3* x, const Star& st, double* gradient) {
    Vec3 S = Vec3::Zero();
    for (int f : st.faces) {
      const auto fv = m.face_vertices(f);
      const size_t d = fv.size();
      Vec3 a = Vec3::Zero();
      for (size_t k = 0; k < d; ++k) a += x[fv[k]].cross(x[fv[(k + 1) % d]]);
      S += 0.5 * a / static_cast<double>(d);
    }
    const double norm = S.norm();
    if (gradient == nullptr || !(norm > 0)) return norm;
    const Vec3 unit = S / norm;
    std::fill(gradient, gradient + 3 * st.local.size(), 0.0);
    const int* at = st.corner.data();
    for (int f : st.faces) {
      const auto fv = m.face_vertices(f);
      const size_t d = fv.size();
      for (size_t k = 0; k < d; ++k) {
        const Vec3 dk = 0.5 / static_cast<double>(d) * unit.cross(x[fv[(k + d - 1) % d]] - x[fv[(k + 1) % d]]);
        for (int c = 0; c < 3; ++c) gradient[3 * at[k] + c] += dk[c];
      }
      at += d;
    }
    return norm;
  }

  bool effective_ = false;
  std::vector<Star> stars_;
};

// The recipe of the bending classes: `scale` x (the Willmore energy, its barrier and its
// step metric), weights multiplying squared. Willmore flows of real meshes collapse
// triangles (the energy can be lowered by degenerating the discretisation); the conformal
// distortion of the input's triangles, a barrier against collapse, holds them, and fades
// to 1e-2 so that it does not decide the shape (docs/numerics.md, F6). Total curvature
// sum (k1^2 + k2^2) A = 4 sum H^2 A - 2 sum K A is scale 2 plus the Gauss-Bonnet part
// (F7): on closed meshes the same iterates as willmore. The classes report their own
// integrands (SurfaceClassInfo::estimate): H^2 and k1^2 + k2^2. They end on a plateau (the
// energy down by at most 1e-4 of it over 20 iterations): near the round sphere the flow
// crawls along nearly equal energies for hundreds of iterations (docs/surface-classes.md).
// On closed components the sizes are held too (area_distortion, 1 to 1e-4 over 120
// iterations: 1e-2 at 60 like the conformal barrier, then out of the way of the last
// rounding): the energy is scale invariant there, and without it the flows drift along
// that null direction and shrink protrusions (a tail, fingers) to jammed specks
// (docs/surface-classes.md, "The area barrier on closed meshes").
// Up to 30 damped retries per iteration: a heavily damped step can pass where shrinking
// regions (a tail's tip on its way into the sphere) collapse a face under lighter damping.
// Full motion, then normal motion (near the sphere full steps slide vertices and leave an
// ellipsoid), and an area floor on every mesh (docs/numerics.md F12).
nlohmann::json bending_recipe(double scale, bool gauss_bonnet) {
  nlohmann::json r = nlohmann::json::parse(R"({
    "terms": [{"term": "fixed_boundary"}],
    "stop": {"max_iterations": 300, "energy_rtol": 1e-9, "step_tol": 1e-10, "fold_angle": 120, "max_retries": 30,
             "plateau_iterations": 20, "plateau_rtol": 1e-4},
    "solver": {"eps": 1e-6, "damping": "adaptive", "motion": "full-then-normal"}
  })");
  r["terms"].push_back({{"term", "mean_curvature_energy"}, {"weight", scale}, {"params", {{"area", "effective"}}}});
  if (gauss_bonnet) r["terms"].push_back({{"term", "gauss_bonnet"}, {"weight", 1}});
  r["terms"].push_back({{"term", "conformal_distortion"},
                        {"weight", {{"from", scale}, {"to", 1e-2 * scale}, {"iterations", 60}, {"ramp", "log"}}}});
  r["terms"].push_back({{"term", "area_distortion"},
                        {"params", {{"closed_only", true}}},
                        {"weight", {{"from", scale}, {"to", 1e-4 * scale}, {"iterations", 120}, {"ramp", "log"}}}});
  // No triangle below 1e-4 of its input area for free, on every mesh: area_distortion fades
  // and its log grows too slowly anyway (armadillo's limbs and mannequin-devil's horns
  // otherwise shrink triangles to 1e-8 of the mean and every later step collapses one;
  // docs/numerics.md F12). It holds no size, so it needs no closed_only.
  r["terms"].push_back({{"term", "area_floor"},
                        {"params", {{"ratio", 1e-4}}},
                        {"weight", 1e-2 * scale}});
  r["terms"].push_back({{"term", "dirichlet_step"}, {"weight", scale}, {"params", {{"majorize", false}}}});
  return r;
}

void register_minimal(Registry* r) {
  r->add_term({"mean_curvature_energy", RowClass::target,
               "area gradient / (2 sqrt(A_i)) per interior vertex: sum |H|^2 A, the Willmore energy of Surface "
               "Evolver's sq_mean_curvature (rows linearised exactly)",
               {{"area", "barycentric",
                 "the vertex area A_i: barycentric (sum A_f / d_f) or effective (the length of the star's vector "
                 "area, sum a_f / d_f: its area projected normal to it, which a spike does not grow)"}},
               [](const nlohmann::json& p) {
                 const std::string a = p.at("area").get<std::string>();
                 if (a != "barycentric" && a != "effective")
                   throw RecipeError("mean_curvature_energy: area must be 'barycentric' or 'effective', got '" + a + "'");
                 return std::make_unique<MeanCurvatureEnergy>(a == "effective");
               }});
  r->add_term({"gauss_bonnet", RowClass::target,
               "-2 sum K A by the discrete Gauss-Bonnet theorem: -4 pi chi + 2 sum over boundary vertices of (pi - "
               "angle sum) (energy elements, exact Hessian); with 4 x the Willmore energy the total curvature "
               "sum (k1^2 + k2^2) A",
               {}, [](const nlohmann::json&) { return std::make_unique<GaussBonnetEnergy>(); }});
  SurfaceClassInfo willmore{"willmore",
                            "Willmore energy sum H^2 A, H = (k1 + k2) / 2 from the area gradient over the star's "
                            "projected area (Surface Evolver's sq_mean_curvature, spike-proof), boundary fixed",
                            bending_recipe(1.0, false), {}};
  willmore.estimate = {"H^2", [](double k1, double k2, const auto&) { return 0.25 * (k1 + k2) * (k1 + k2); }};
  r->add_class(std::move(willmore));
  SurfaceClassInfo total{"total-curvature",
                         "total curvature sum (k1^2 + k2^2) A = 4 sum H^2 A - 2 sum K A (H from the area gradient, K "
                         "the angle defect, Gauss-Bonnet), boundary fixed",
                         bending_recipe(2.0, true), {}};
  total.estimate = {"k1^2+k2^2", [](double k1, double k2, const auto&) { return k1 * k1 + k2 * k2; }};
  r->add_class(std::move(total));
  r->add_term({"area", RowClass::target,
               "area of every face (energy element, exact gradient and Hessian: Newton steps); with H: A - 2 H V, "
               "the CMC energy",
               {{"H", 0.0, "mean curvature of the critical points (model units; 0: minimal surfaces); with volume: "
                           "the multiplier's start"},
                {"volume", 0.0, "prescribed enclosed volume (model units^3; 0: none): H becomes its Lagrange "
                                "multiplier (augmented Lagrangian, rank-one update)"}},
               [](const nlohmann::json& p) {
                 const double v = p.at("volume").get<double>();
                 if (v < 0 || !std::isfinite(v)) throw RecipeError("area: param volume must be >= 0 (0: none)");
                 return std::make_unique<AreaEnergy>(p.at("H").get<double>(), v);
               }});
  r->add_class({"cmc",
                "constant mean curvature H = c, boundary fixed: Newton steps on A - 2 c V (V the enclosed volume)",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "fixed_boundary"},
                    {"term": "area", "weight": 1},
                    {"term": "dirichlet_step", "weight": 1, "params": {"majorize": false}}
                  ],
                  "stop": {"max_iterations": 100, "energy_rtol": 1e-12, "step_tol": 1e-10, "fold_angle": 120},
                  "solver": {"eps": 1e-6, "damping": "adaptive", "motion": "normal"},
                  "estimate": {"quantity": "H-c", "parameter_from": "H"},
                  "start": "harmonic",
                  "polish": {"class": "developable", "when": {"volume": 0},
                             "terms": [{"term": "curvature_fit_energy", "params": {"kind": "mean"}}]}
                })"),
                {{"H", 0.0, "target mean curvature (model units; sphere with outward normals: H = 1/R)"},
                 {"volume", 0.0, "prescribed enclosed volume instead (model units^3; 0: none; H then starts the "
                                 "multiplier)"}}});
  r->add_class({"minimal", "minimal surface, boundary fixed: Newton steps on the area (Pinkall-Polthier steps first where they pay)",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "fixed_boundary"},
                    {"term": "area", "weight": 1},
                    {"term": "dirichlet_step", "weight": 1}
                  ],
                  "stop": {"max_iterations": 100, "energy_rtol": 1e-12, "step_tol": 1e-10},
                  "solver": {"eps": 1e-6, "damping": "adaptive", "motion": "full-then-normal"},
                  "estimate": {"quantity": "H"},
                  "start": "harmonic"
                })"),
                {}});
  r->add_term({"normal_cross_edge", RowClass::hard,
               "c_h = n_f x (v_prev - v_next) per corner of an interior vertex (thesis 4.9, 5.1)",
               {},
               [](const nlohmann::json&) { return std::make_unique<NormalCrossEdge>(); }});
  r->add_term({"mean_curvature_vector", RowClass::target,
               "integrated mean curvature normal 1/2 sum c_h = 0 per interior vertex (thesis 5.1, version H(v))",
               {},
               [](const nlohmann::json&) { return std::make_unique<MeanCurvatureVector>(); }});
  r->add_class({"minimal-thesis",
                "minimal surface with the boundary fixed: the mean curvature vector n x e vanishes (thesis 5.1, version H(v))",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "fixed_boundary"},
                    {"term": "face_normals", "weight": 1},
                    {"term": "normal_cross_edge", "weight": 1},
                    {"term": "mean_curvature_vector",
                     "weight": {"from": 1e-3, "to": 1, "iterations": 10, "ramp": "log"}},
                    {"term": "fairness_laplacian",
                     "weight": {"from": 1e-3, "to": 1e-5, "iterations": 10, "ramp": "log"}}
                  ],
                  "stop": {"max_iterations": 100, "energy_rtol": 1e-10, "step_tol": 1e-9},
                  "solver": {"eps": {"piecewise": [[0, 1e-3], [15, 1e-4], [25, 1e-5]]}}
                })"),
                {}});
}

}  // namespace

KAPPA_PLUGIN("minimal", "0.1.0", register_minimal)
