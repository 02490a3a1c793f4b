// Plugin "curvature_energies": energies of the principal curvatures (thesis 5.5, 5.6),
// curvature fairness between neighbours (thesis 4.3) and closeness to the input (for
// denoising). See README.md beside this file.
//
// Cooperates with plugin shape_operator only through the block "principal_curvature"
// (vertex, 2: k1 k2; boundary and isolated vertices fixed at 0 and without rows here) and
// with plugin normals only through the block "face_normal" (face, 3).
// All rows in normalised units (unit mean edge length); A_i is the barycentric vertex
// area of the per-iteration geometry (a constant of the iteration), so every row is
// linear in k for fixed per-iteration constants.
#include <kappa/kappa.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace {

using namespace kappa;


// ---------------------------------------------------------------------------------------
// Curvature energies, rows per interior vertex i (A_i per-iteration constant):
//   willmore                  sqrt(A_i) (k1 - k2)                      sum (k1 - k2)^2 A  (5.5)
//   total_curvature           sqrt(A_i) k1, sqrt(A_i) k2               sum (k1^2 + k2^2) A (5.5)
//   total_absolute_curvature  sqrt(A_i) k_m / sqrt(|k_m'| + delta)     sum (|k1| + |k2|) A (5.6)
// For the last, k_m' is k_m of the previous iterate (iteratively reweighted least squares,
// docs/numerics.md, N6): at a fixed point the squared row equals A |k| |k| / (|k| + delta) ~ A |k|,
// so the solve minimises the L1 energy itself, vertex by vertex, not a global row.
// metrics() (model units): willmore_energy = sum (k1 - k2)^2 A, total_curvature =
// sum (k1^2 + k2^2) A (both scale invariant) and total_absolute_curvature =
// sum (|k1| + |k2|) A (a length), all with the current vertex areas.
class CurvatureEnergy final : public Term {
 public:
  enum class Kind { willmore, total, total_absolute };
  CurvatureEnergy(Kind kind, double delta) : kind_(kind), delta_(delta) {}

  void declare_rows(RowSetup& s) override {
    const VariableBlock& k = s.variables().block(s.require_block("principal_curvature"));
    offset_ = k.offset;
    vertices_ = interior_vertices(s.mesh());
    for (int v : vertices_) {
      if (kind_ == Kind::willmore) {
        s.add_row({k.index(v, 0), k.index(v, 1)}, v);
      } else {
        s.add_row({k.index(v, 0)}, v);
        s.add_row({k.index(v, 1)}, v);
      }
    }
    scale_.assign(2 * vertices_.size(), 1.0);
  }
  void initialize(const Context& ctx, std::span<double>) override { refresh(ctx); }
  void refresh(const Context& ctx) override {
    for (size_t i = 0; i < vertices_.size(); ++i) {
      const int v = vertices_[i];
      const double root_area = std::sqrt(ctx.geometry->vertex_area[v]);
      for (int m = 0; m < 2; ++m) {
        double s = root_area;
        if (kind_ == Kind::total_absolute) s /= std::sqrt(std::abs(ctx.x[offset_ + 2 * v + m]) + delta_);
        scale_[2 * i + m] = s;
      }
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      double* g = out.gradient(r);
      if (kind_ == Kind::willmore) {
        const int v = vertices_[r];
        const double s = scale_[2 * r];
        out.residual(r) = s * (ctx.x[offset_ + 2 * v] - ctx.x[offset_ + 2 * v + 1]);
        g[0] = s;
        g[1] = -s;
      } else {
        const int v = vertices_[r / 2], m = r % 2;
        out.residual(r) = scale_[r] * ctx.x[offset_ + 2 * v + m];
        g[0] = scale_[r];
      }
    }
  }
  void metrics(const Context& ctx, std::vector<Metric>& out) const override {
    double willmore = 0, total = 0, absolute = 0;
    for (int v : vertices_) {
      const double a = ctx.geometry->vertex_area[v], k1 = ctx.x[offset_ + 2 * v], k2 = ctx.x[offset_ + 2 * v + 1];
      willmore += (k1 - k2) * (k1 - k2) * a;
      total += (k1 * k1 + k2 * k2) * a;
      absolute += (std::abs(k1) + std::abs(k2)) * a;
    }
    switch (kind_) {
      case Kind::willmore: out.push_back({"willmore_energy", willmore}); break;
      case Kind::total: out.push_back({"total_curvature", total}); break;
      case Kind::total_absolute: out.push_back({"total_absolute_curvature", absolute * ctx.length_scale}); break;
    }
  }

 private:
  Kind kind_;
  double delta_;
  int offset_ = 0;
  std::vector<int> vertices_;
  std::vector<double> scale_;  // per row (two slots per vertex)
};

// ---------------------------------------------------------------------------------------
// normal_variation_energy (target): total absolute curvature of a polyhedral surface. Its
// curvature sits on the edges: rounding an edge of dihedral angle theta_e over a strip of
// width w gives one principal curvature theta_e / w on an area l_e w, so
// int (|k1| + |k2|) dA -> sum_e l_e |theta_e| as w -> 0 (the vertex caps vanish). With the
// face normals as unknowns (block "face_normal" of plugin normals), |n_f - n_g| =
// 2 sin(theta_e / 2) ~ |theta_e|, and per interior edge e between faces f and g the three
// rows
//   s_e (n_f - n_g),   s_e = sqrt(l_e / (|n_f' - n_g'| + delta))
// (l_e the edge length and n' the normals of the previous iterate: per-iteration constants,
// the reweighting of docs/numerics.md, N6) square to l_e |dn|^2 / (|dn'| + delta) ~ l_e |dn| at a
// fixed point: the L1 energy itself (a total variation of the normal field), edge by
// edge, linear in n. Normalised units; delta is an angle in radians.
// metrics() (model units): edge_total_absolute_curvature = sum_e l_e theta_e with theta_e
// the angle between the current geometric face normals (what the mesh has, not the
// unknowns).
class NormalVariationEnergy final : public Term {
 public:
  explicit NormalVariationEnergy(double delta) : delta_(delta) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const VariableBlock& n = s.variables().block(s.require_block("face_normal"));
    offset_ = n.offset;
    for (int e = 0; e < m.num_edges(); ++e) {
      if (m.is_boundary_edge(e)) continue;
      const int h = m.edge_halfedge(e), f = m.face(h), g = m.face(Mesh::twin(h));
      edges_.push_back({f, g, m.from(h), m.to(h)});
      for (int c = 0; c < 3; ++c) s.add_row({n.index(f, c), n.index(g, c)});
    }
    scale_.assign(edges_.size(), 1.0);
  }
  void initialize(const Context& ctx, std::span<double>) override { refresh(ctx); }
  void refresh(const Context& ctx) override {
    const Vec3* p = ctx.positions();
    for (size_t i = 0; i < edges_.size(); ++i) {
      const EdgeRef& e = edges_[i];
      const double length = (p[e.b] - p[e.a]).norm();
      scale_[i] = std::sqrt(length / ((normal(ctx, e.f) - normal(ctx, e.g)).norm() + delta_));
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int i = r / 3, c = r % 3;
      const EdgeRef& e = edges_[i];
      const double s = scale_[i];
      out.residual(r) = s * (ctx.x[offset_ + 3 * e.f + c] - ctx.x[offset_ + 3 * e.g + c]);
      double* g = out.gradient(r);
      g[0] = s;
      g[1] = -s;
    }
  }
  void metrics(const Context& ctx, std::vector<Metric>& out) const override {
    const Vec3* p = ctx.positions();
    double sum = 0;
    for (const EdgeRef& e : edges_) {
      const Vec3& nf = ctx.geometry->face_normal[e.f];
      const Vec3& ng = ctx.geometry->face_normal[e.g];
      sum += (p[e.b] - p[e.a]).norm() * std::atan2(nf.cross(ng).norm(), nf.dot(ng));
    }
    out.push_back({"edge_total_absolute_curvature", sum * ctx.length_scale});
  }

 private:
  struct EdgeRef {
    int f, g, a, b;  // the two faces and the two end vertices
  };
  Eigen::Map<const Vec3> normal(const Context& ctx, int f) const {
    return Eigen::Map<const Vec3>(ctx.x + offset_ + 3 * f);
  }
  double delta_;
  int offset_ = 0;
  std::vector<EdgeRef> edges_;
  std::vector<double> scale_;  // per edge
};

// ---------------------------------------------------------------------------------------
// fairness_curvature (fairness): k_m,i - mean over the interior neighbours j of k_m,j,
// m = 1, 2, per interior vertex with at least one interior neighbour (thesis 4.3).
// Normalised units; linear in k.
class FairnessCurvature final : public Term {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    const VariableBlock& k = s.variables().block(s.require_block("principal_curvature"));
    offset_ = k.offset;
    start_.assign(1, 0);
    std::vector<int> support;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (!is_interior_vertex(m, v)) continue;
      std::vector<int> ring;
      for (int o : m.vertex_out_halfedges(v))
        if (is_interior_vertex(m, m.to(o))) ring.push_back(m.to(o));
      if (ring.empty()) continue;
      vertices_.push_back(v);
      neighbours_.insert(neighbours_.end(), ring.begin(), ring.end());
      start_.push_back(static_cast<int>(neighbours_.size()));
      for (int which = 0; which < 2; ++which) {
        support.assign({k.index(v, which)});
        for (int j : ring) support.push_back(k.index(j, which));
        s.add_row(support, v);
      }
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int i = r / 2, which = r % 2, v = vertices_[i];
      const int b = start_[i], e = start_[i + 1];
      const double w = 1.0 / (e - b);
      double mean = 0;
      double* g = out.gradient(r);
      g[0] = 1.0;
      for (int n = b; n < e; ++n) {
        mean += ctx.x[offset_ + 2 * neighbours_[n] + which];
        g[1 + n - b] = -w;
      }
      out.residual(r) = ctx.x[offset_ + 2 * v + which] - w * mean;
    }
  }

 private:
  int offset_ = 0;
  std::vector<int> vertices_, neighbours_, start_;
};

// ---------------------------------------------------------------------------------------
// closeness_initial (target): per vertex that is not fixed, d_i = v_i - v_i^0 (v^0 the
// positions after initialisation, normalised units) and n_i, t1_i, t2_i the per-iteration
// vertex normal and a tangent basis:
//   strength n_i . d_i,   strength tangential t1_i . d_i,   strength tangential t2_i . d_i
// Normal closeness holds the shape; the tangential part keeps vertices from drifting along
// the surface. Params `strength` (default 1) and `tangential` (default 0.1).
class ClosenessInitial final : public Term {
 public:
  ClosenessInitial(double strength, double tangential) : strength_(strength), tangential_(tangential) {}
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (m.is_isolated_vertex(v)) continue;
      vertices_.push_back(v);
      for (int k = 0; k < 3; ++k) s.add_row({3 * v, 3 * v + 1, 3 * v + 2}, v);
    }
    frame_.assign(3 * vertices_.size(), Vec3::UnitZ());
  }
  void initialize(const Context& ctx, std::span<double>) override { refresh(ctx); }
  void refresh(const Context& ctx) override {
    for (size_t i = 0; i < vertices_.size(); ++i) {
      const Vec3 n = ctx.geometry->vertex_normal[vertices_[i]].normalized();
      const Vec3 a = std::abs(n.x()) < 0.6 ? Vec3::UnitX() : (std::abs(n.y()) < 0.6 ? Vec3::UnitY() : Vec3::UnitZ());
      const Vec3 t1 = (a - a.dot(n) * n).normalized();
      frame_[3 * i] = strength_ * n;
      frame_[3 * i + 1] = strength_ * tangential_ * t1;
      frame_[3 * i + 2] = strength_ * tangential_ * n.cross(t1);
    }
  }
  void evaluate(const Context& ctx, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = ctx.positions();
    const Vec3* p0 = ctx.initial_positions();
    for (int r = begin; r < end; ++r) {
      const int v = vertices_[r / 3];
      const Vec3& f = frame_[r];
      out.residual(r) = f.dot(p[v] - p0[v]);
      double* g = out.gradient(r);
      for (int c = 0; c < 3; ++c) g[c] = f[c];
    }
  }

 private:
  double strength_, tangential_;
  std::vector<int> vertices_;
  std::vector<Vec3> frame_;
};

// Total absolute curvature of the polyhedral surface (normal_variation_energy on the face
// normals) against closeness to the input: the one term list of the classes
// total-absolute-curvature and denoise (README.md, "Classes"). `closeness_weight` (a number
// or a schedule) scales both closeness rows, `tangential` is the tangential rows' factor
// relative to the normal rows (too weak tangential rows let the vertices slide and the
// mesh degenerate); `face_normal_weight` (number or schedule) decides how closely the
// positions follow the reweighted normals. With `fix_boundary` the boundary is fixed (the
// thesis's boundary-value problems); without it closeness alone holds an open boundary.
nlohmann::json edge_tac_recipe(const nlohmann::json& closeness_weight, double tangential,
                               const nlohmann::json& face_normal_weight, bool fix_boundary, int max_iterations) {
  nlohmann::json terms = nlohmann::json::array();
  if (fix_boundary) terms.push_back({{"term", "fixed_boundary"}});
  terms.push_back({{"term", "face_normals"}, {"weight", face_normal_weight}});
  terms.push_back({{"term", "normal_variation_energy"}, {"weight", 1}});
  terms.push_back({{"term", "closeness_initial"},
                   {"weight", closeness_weight},
                   {"params", {{"strength", 1.0}, {"tangential", tangential}}}});
  return {{"terms", terms},
          {"stop", {{"max_iterations", max_iterations}, {"energy_rtol", 1e-8}, {"step_tol", 1e-9}}},
          {"solver", {{"eps", 1e-3}}},
          {"estimate", {{"quantity", "abs"}}}};
}

void register_curvature_energies(Registry* r) {
  using Kind = CurvatureEnergy::Kind;
  r->add_term({"willmore_energy", RowClass::target,
               "sqrt(A_i) (k1 - k2) per interior vertex: sum (k1 - k2)^2 A (thesis 5.5)", {},
               [](const nlohmann::json&) { return std::make_unique<CurvatureEnergy>(Kind::willmore, 0.0); }});
  r->add_term({"total_curvature_energy", RowClass::target,
               "sqrt(A_i) k1, sqrt(A_i) k2 per interior vertex: sum (k1^2 + k2^2) A (thesis 5.5)", {},
               [](const nlohmann::json&) { return std::make_unique<CurvatureEnergy>(Kind::total, 0.0); }});
  r->add_term({"total_absolute_curvature_energy", RowClass::target,
               "sqrt(A_i) k / sqrt(|k_prev| + delta) per eigenvalue and interior vertex, reweighted each "
               "iteration: sum (|k1| + |k2|) A (thesis 5.6, docs/numerics.md, N6)",
               {{"delta", 1e-3, "IRLS regularisation of |k| (normalised units, unit mean edge length)"}},
               [](const nlohmann::json& p) {
                 const double delta = p.at("delta").get<double>();
                 if (!(delta > 0)) throw RecipeError("total_absolute_curvature_energy: param delta must be > 0");
                 return std::make_unique<CurvatureEnergy>(Kind::total_absolute, delta);
               }});
  r->add_term({"fairness_curvature", RowClass::fairness,
               "k_m,i - mean of the interior neighbours' k_m, m = 1, 2 (thesis 4.3)", {},
               [](const nlohmann::json&) { return std::make_unique<FairnessCurvature>(); }});
  r->add_term({"closeness_initial", RowClass::target,
               "strength n_i . (v_i - v_i^0) and strength tangential t_i . (v_i - v_i^0), n_i the "
               "per-iteration vertex normal",
               {{"strength", 1.0, "row factor"}, {"tangential", 0.1, "relative weight of the two tangential rows"}},
               [](const nlohmann::json& p) {
                 const double strength = p.at("strength").get<double>(), tangential = p.at("tangential").get<double>();
                 if (!(strength > 0)) throw RecipeError("closeness_initial: param strength must be > 0");
                 if (!(tangential >= 0)) throw RecipeError("closeness_initial: param tangential must be >= 0");
                 return std::make_unique<ClosenessInitial>(strength, tangential);
               }});
  r->add_term({"normal_variation_energy", RowClass::target,
               "sqrt(l_e / (|n_f' - n_g'| + delta)) (n_f - n_g) per interior edge, reweighted each iteration: "
               "sum_e l_e |theta_e|, the total absolute curvature of a polyhedral surface (thesis 5.6, docs/numerics.md, N6)",
               {{"delta", 1e-3, "IRLS regularisation of |n_f - n_g| (radians)"}},
               [](const nlohmann::json& p) {
                 const double delta = p.at("delta").get<double>();
                 if (!(delta > 0)) throw RecipeError("normal_variation_energy: param delta must be > 0");
                 return std::make_unique<NormalVariationEnergy>(delta);
               }});

  // Surface classes (thesis 5.5, 5.6) on the shape-operator recipe: built on the
  // shape_operator plugin's developable-thesis (docs/recipes.md, "Classes built on
  // classes"), one of the energies above replacing its target (the weight ramp 1e-5 ->
  // 1e-2 over 30 iterations kept), each estimating its own target.
  r->add_class({"willmore-thesis", "the thesis's Willmore energy sum (k1 - k2)^2 A on the shape-operator eigenvalues, boundary fixed (thesis 5.5)",
                nlohmann::json::parse(R"({
                  "base": "developable-thesis",
                  "replace": {"gaussian_curvature_target": {"term": "willmore_energy"}},
                  "stop": {"max_iterations": 80},
                  "estimate": {"quantity": "willmore"}
                })"),
                {}});
  // Its own target as the estimate (the class's quantity, not the base's).
  SurfaceClassInfo total{"total-curvature-thesis", "total curvature sum (k1^2 + k2^2) A on the shape-operator eigenvalues, boundary fixed (thesis 5.5)",
                         nlohmann::json::parse(R"({
                           "base": "willmore-thesis",
                           "replace": {"willmore_energy": {"term": "total_curvature_energy"}},
                           "stop": {"max_iterations": 60},
                           "estimate": null
                         })"),
                         {}};
  total.estimate = {"k1^2+k2^2", [](double k1, double k2, const auto&) { return k1 * k1 + k2 * k2; }};
  r->add_class(std::move(total));
  // total-absolute-curvature and denoise share edge_tac_recipe. The shape-operator energy
  // total_absolute_curvature_energy is the class total-absolute-curvature-shape-operator
  // (the thesis's route), not the default: on noisy meshes its eigen rows leave their
  // linear range, and it costs 3.6 x the unknowns (README.md, "Why the edge
  // discretisation").
  auto ramp = [](double from, double to) {
    return nlohmann::json{{"from", from}, {"to", to}, {"iterations", 20}, {"ramp", "log"}};
  };
  r->add_class({"total-absolute-curvature",
                "total absolute curvature of the polyhedral surface, sum l_e |theta_e| (the limit of "
                "sum (|k1| + |k2|) A), by reweighted rows on the face normals, with soft closeness to the "
                "input (normal rows 1 -> 0.5, tangential 2 -> 1) and the boundary fixed: flattens bumps, "
                "keeps creases, denoises (thesis 5.6)",
                edge_tac_recipe(ramp(1, 0.5), 2.0, ramp(1, 10), true, 30),
                {{"delta", 1e-3, "IRLS regularisation of |n_f - n_g| (radians)"},
                 {"strength", 1.0, "row factor of closeness_initial (times its weight schedule 1 -> 0.5)"},
                 {"tangential", 2.0, "tangential closeness rows relative to the normal rows"}}});
  r->add_class({"total-absolute-curvature-shape-operator",
                "total absolute curvature sum (|k1| + |k2|) A on the shape-operator eigenvalues by reweighted "
                "rows, boundary fixed: the thesis's route (5.6, docs/numerics.md, N6); for clean meshes (noisy input "
                "leaves its linear range: use total-absolute-curvature)",
                nlohmann::json::parse(R"({
                  "base": "total-curvature-thesis",
                  "replace": {"total_curvature_energy": {"term": "total_absolute_curvature_energy"}},
                  "estimate": {"quantity": "abs"}
                })"),
                {{"delta", 1e-3, "IRLS regularisation of |k| (normalised units)"}}});
  r->add_class({"denoise",
                "denoising: total-absolute-curvature's terms with closeness 1 (normal and tangential), the "
                "face-normal weight 1 and nothing fixed (keeps low-frequency shape such as bumps; noisy "
                "boundaries move)",
                edge_tac_recipe(1.0, 1.0, 1.0, false, 30),
                {{"delta", 1e-3, "IRLS regularisation of |n_f - n_g| (radians)"},
                 {"strength", 1.0, "row factor of closeness_initial"},
                 {"tangential", 1.0, "relative weight of the tangential closeness rows"}}});
}

}  // namespace

KAPPA_PLUGIN("curvature_energies", "0.1.0", register_curvature_energies)
