// Plugin "fairness": vertex fairness energies (thesis 4.3), each scaled by 1/A_i with the
// per-iteration barycentric vertex area A_i.
//   fairness_laplacian  (linear midpoint):     (1/A_i) (v_i - mean of neighbours) -> 0, 3 rows
//   fairness_tangential (tangential midpoint): (1/A_i) t . (v_i - mean of neighbours) -> 0
//                        for t in an orthonormal basis of the tangent plane of the
//                        per-iteration vertex normal, 2 rows (NUMERICS 4).
//   fairness_squared_midpoint: (1/A_i^2) ((v_i - mean)_c)^2 -> 0 per coordinate c (3 rows),
//                        or (1/A_i^2) |v_i - mean|^2 (1 row) with per_coordinate = false.
//   fairness_edge_length: (1/A_i) (|v_next - v_i|^2 - |v_prev - v_i|^2) -> 0 per face corner
//                        (equal edge lengths within faces).
//   fairness_gauss_image: n_f - mean of the normals of the faces across f's edges -> 0,
//                        3 rows per face with an interior edge (Gauss-image fairness of
//                        the face normals; needs "face_normal"; unitless, no area factor).
// Rows exist for interior vertices (boundary ones too with include_boundary).
#include <kappa/kappa.h>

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

class EdgeLength final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      const int d = static_cast<int>(fv.size());
      for (int k = 0; k < d; ++k) {
        const int i = fv[k], next = fv[(k + 1) % d], prev = fv[(k + d - 1) % d];
        corners_.push_back({i, next, prev});
        s.add_row({3 * i, 3 * i + 1, 3 * i + 2, 3 * next, 3 * next + 1, 3 * next + 2, 3 * prev, 3 * prev + 1,
                   3 * prev + 2},
                  i);
      }
    }
    inv_area_.assign(m.num_vertices(), 1.0);
  }
  void refresh(const Context& c) override {
    for (size_t v = 0; v < inv_area_.size(); ++v) {
      const double a = c.geometry->vertex_area[v];
      inv_area_[v] = a > 0 ? 1.0 / a : 0.0;
    }
  }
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

void register_fairness(Registry* r) {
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
  r->add_term({"fairness_gauss_image", RowClass::fairness,
               "Gauss-image fairness: each face normal near the mean of its neighbours' (thesis 4.3, [36])",
               {},
               [](const nlohmann::json&) { return std::make_unique<GaussImage>(); }});
}

}  // namespace

KAPPA_PLUGIN("fairness", "0.1.0", register_fairness)
