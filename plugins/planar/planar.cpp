// Plugin "planar": planar quad and polygon meshes for architecture (thesis 5.7, figure
// 5.19; Tang et al. 2014).
//   planarity (no rows): the planarity measure of planarity.h per face as metrics
//     planarity_max / planarity_mean (over faces of degree >= 4) and the face field
//     "planarity"; at set-up it refuses faces that cannot become planar because all
//     their vertices are fixed.
//   fairness_polyline (fairness): second differences along the mesh polylines of a
//     quad net: for an interior vertex of valence 4 whose four faces are quads, the
//     opposite neighbour pairs (a, b) around the ring give (1/A_i)(v_i - (a + b)/2) = 0
//     (3 rows per pair); a boundary vertex of valence 3 whose two faces are quads gives
//     the pair of its two boundary neighbours. A_i is the per-iteration vertex area.
//   class planar: face normals (hard), gliding boundary, closeness to the input,
//     fading polyline and Laplacian fairness.
#include <kappa/kappa.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <string>

#include "planarity.h"

namespace {

using namespace kappa;

class Planarity final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const auto& vars = s.variables();
    std::vector<int> stuck;
    double worst = 0;
    for (int f = 0; f < m.num_faces(); ++f) {
      const auto fv = m.face_vertices(f);
      if (fv.size() <= 3) continue;
      const bool all_fixed = std::all_of(fv.begin(), fv.end(), [&](int v) {
        return vars.is_fixed(3 * v) && vars.is_fixed(3 * v + 1) && vars.is_fixed(3 * v + 2);
      });
      if (!all_fixed) continue;
      const double pl = planar::face_planarity(m, m.positions().data(), f);
      if (pl > kStuckTolerance) {
        stuck.push_back(f);
        worst = std::max(worst, pl);
      }
    }
    if (!stuck.empty()) {
      std::string list;
      for (size_t i = 0; i < stuck.size() && i < 10; ++i) list += (i ? ", " : "") + std::to_string(stuck[i]);
      if (stuck.size() > 10) list += fmt::format(" and {} more", stuck.size() - 10);
      throw InputError(fmt::format(
          "{} face(s) cannot become planar: all their vertices are fixed (boundary mode 'fixed' or fixed corners) "
          "and they are not planar (planarity up to {:.3e}): faces {}; use --boundary glide or free, or fix fewer "
          "vertices (glide_boundary param 'corners')",
          stuck.size(), worst, list));
    }
  }
  void refresh(const Context& c) override {
    const Mesh& m = *c.mesh;
    values_.resize(m.num_faces());
    const Vec3* p = c.positions();
    for (int f = 0; f < m.num_faces(); ++f) values_[f] = planar::face_planarity(m, p, f);
  }
  void evaluate(const Context&, int, int, const RowOutput&) const override {}
  void metrics(const Context& c, std::vector<Metric>& out) const override {
    const Mesh& m = *c.mesh;
    double mx = 0, sum = 0;
    int n = 0;
    for (int f = 0; f < m.num_faces() && f < static_cast<int>(values_.size()); ++f) {
      if (m.face_degree(f) <= 3) continue;
      mx = std::max(mx, values_[f]);
      sum += values_[f];
      ++n;
    }
    out.push_back({"planarity_max", mx});
    out.push_back({"planarity_mean", n ? sum / n : 0.0});
  }
  void fields(const Context& c, Fields& out) const override { out.add_face("planarity", values_); }

 private:
  static constexpr double kStuckTolerance = 1e-6;
  std::vector<double> values_;
};

class PolylineFairness final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    auto quad = [&](int f) { return f >= 0 && m.face_degree(f) == 4; };
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (m.is_isolated_vertex(v)) continue;
      const auto ring = m.vertex_neighbors(v);
      const auto faces = m.vertex_faces(v);
      if (!std::all_of(faces.begin(), faces.end(), quad)) continue;
      if (!m.is_boundary_vertex(v) && ring.size() == 4 && faces.size() == 4) {
        pairs_.push_back({v, ring[0], ring[2]});
        pairs_.push_back({v, ring[1], ring[3]});
      } else if (m.is_boundary_vertex(v) && ring.size() == 3 && faces.size() == 2) {
        pairs_.push_back({v, ring[0], ring[2]});
      }
    }
    for (const auto& p : pairs_)
      for (int c = 0; c < 3; ++c) s.add_row({3 * p.v + c, 3 * p.a + c, 3 * p.b + c}, p.v);
    inv_area_.assign(pairs_.size(), 1.0);
  }
  void refresh(const Context& c) override {
    for (size_t k = 0; k < pairs_.size(); ++k) {
      const double a = c.geometry->vertex_area[pairs_[k].v];
      inv_area_[k] = a > 0 ? 1.0 / a : 0.0;
    }
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const auto& p = pairs_[r / 3];
      const int comp = r % 3;
      const double s = inv_area_[r / 3];
      out.residual(r) = s * (c.x[3 * p.v + comp] - 0.5 * (c.x[3 * p.a + comp] + c.x[3 * p.b + comp]));
      double* g = out.gradient(r);
      g[0] = s;
      g[1] = g[2] = -0.5 * s;
    }
  }

 private:
  struct Pair {
    int v, a, b;
  };
  std::vector<Pair> pairs_;
  std::vector<double> inv_area_;
};

void register_planar(Registry* r) {

  r->add_term({"planarity", RowClass::hard,
               "no rows: face planarity (diagonal distance / mean diagonal) as metrics and field (thesis 5.7)",
               {},
               [](const nlohmann::json&) { return std::make_unique<Planarity>(); }});
  r->add_term({"fairness_polyline", RowClass::fairness,
               "second differences along quad-net polylines (1/A_i)(v_i - (a+b)/2) (thesis 4.3, 5.7)",
               {},
               [](const nlohmann::json&) { return std::make_unique<PolylineFairness>(); }});
  r->add_class({"planar",
                "planar faces (quads, polygons) close to the input, boundary gliding on the input's boundary "
                "(thesis 5.7, figure 5.19)",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "glide_boundary", "weight": {"from": 1, "to": 0.1, "iterations": 20}},
                    {"term": "face_normals", "weight": 3},
                    {"term": "planarity"},
                    {"term": "closeness_reference", "weight": {"from": 0.1, "to": 1e-3, "iterations": 20}},
                    {"term": "fairness_polyline", "weight": {"from": 1e-3, "to": 1e-5, "iterations": 15}},
                    {"term": "fairness_laplacian", "weight": {"from": 1e-4, "to": 1e-6, "iterations": 15}}
                  ],
                  "stop": {"max_iterations": 30, "energy_rtol": 1e-12, "step_tol": 1e-10,
                           "metrics": {"planarity_max": 1e-4}, "min_area_ratio": 1e-2},
                  "solver": {"eps": {"from": 0.3, "to": 1e-3, "iterations": 3}, "damping": "adaptive",
                             "ordering": "metis", "reuse": false}
                })"),
                {{"boundary", "glide", "'glide' (default), 'fixed' or 'free' (term glide_boundary)"},
                 {"reference", "", "reference surface file; empty: the input mesh (term closeness_reference)", true},
                 {"corners", nlohmann::json::array(), "boundary vertices fixed in mode glide; empty: valence 2"},
                 {"strength", 1.0, "row factor of closeness_reference"}}});
}

}  // namespace

KAPPA_PLUGIN("planar", "0.1.0", register_planar)
