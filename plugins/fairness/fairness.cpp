// Plugin "fairness": vertex fairness energies (thesis 4.3), each scaled by 1/A_i with the
// per-iteration barycentric vertex area A_i.
//   fairness_laplacian  (linear midpoint):     (1/A_i) (v_i - mean of neighbours) -> 0, 3 rows
//   fairness_tangential (tangential midpoint): (1/A_i) t . (v_i - mean of neighbours) -> 0
//                        for t in an orthonormal basis of the tangent plane of the
//                        per-iteration vertex normal, 2 rows (NUMERICS 4).
// Rows exist for interior vertices (boundary ones too with include_boundary).
#include <kappa/kappa.h>

#include <cmath>

namespace {

using namespace kappa;

std::vector<int> fair_vertices(const Mesh& m, bool include_boundary) {
  std::vector<int> v;
  for (int i = 0; i < m.num_vertices(); ++i)
    if (!m.is_isolated_vertex(i) && (include_boundary || !m.is_boundary_vertex(i)) && m.valence(i) > 0)
      v.push_back(i);
  return v;
}

// Orthonormal t1, t2 with n.
void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2) {
  const Vec3 a = std::abs(n.x()) < 0.6 ? Vec3::UnitX() : (std::abs(n.y()) < 0.6 ? Vec3::UnitY() : Vec3::UnitZ());
  t1 = (a - a.dot(n) * n).normalized();
  t2 = n.cross(t1);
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
          support.assign(1, 3 * v + c);
          for (int u : ring) support.push_back(3 * u + c);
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
      const double inv_deg = 1.0 / static_cast<double>(ring.size());
      Vec3 mean = Vec3::Zero();
      for (int u : ring) mean += p[u];
      mean *= inv_deg;
      const Vec3 d = p[v] - mean;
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
}

}  // namespace

KAPPA_PLUGIN("fairness", "0.1.0", register_fairness)
