// Plugin "boundary": boundary conditions on vertex positions (thesis 4.2.1).
//   fixed_boundary, mode "eliminate" (method 1): the chosen vertices' coordinates are
//     removed from the unknowns of the linear solve; no rows.
//   fixed_boundary, mode "weight" (method 2): rows strength * (v_i - v_i^0) = 0.
// Which vertices: all boundary vertices (default) or the list "vertices".
//   glide_boundary (thesis 4.2.1, method 3): boundary = "glide": every boundary vertex
//     stays on the tangent line of the input's boundary polyline at its closest point
//     c (refreshed each iteration): u_k . (v - c) = 0 for the two unit vectors u_1, u_2
//     orthogonal to the tangent (2 rows per vertex); corners (boundary vertices of
//     valence 2, or the list "corners") are eliminated. boundary = "fixed": every
//     boundary vertex eliminated. boundary = "free": nothing.
//   closeness_reference (thesis 4.2.1, method 4): strength * n_c . (v - c) = 0 per
//     vertex, with c the closest point of v on a reference surface (the input mesh as
//     loaded, or the file "reference") and n_c the normal of the triangle containing
//     it, both refreshed each iteration from a CGAL AABB tree. Row class fairness: it is
//     a soft guide (a vertex may leave the reference where the hard constraints need
//     it), which keeps it from making the hard system inconsistent; its weight does not
//     fade, so the result stays close.
#include <kappa/closest_point.h>
#include <kappa/kappa.h>
#include <kappa/mesh_io.h>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace {

using namespace kappa;

class FixedBoundary final : public Term {
 public:
  explicit FixedBoundary(const nlohmann::json& p)
      : eliminate_(p.at("mode").get<std::string>() == "eliminate"),
        strength_(p.at("strength").get<double>()),
        listed_(p.at("vertices").get<std::vector<int>>()) {
    const auto mode = p.at("mode").get<std::string>();
    if (mode != "eliminate" && mode != "weight")
      throw RecipeError("fixed_boundary: mode must be 'eliminate' or 'weight', not '" + mode + "'");
  }
  void declare_variables(VariableSetup& s) override {
    const Mesh& m = s.mesh();
    if (listed_.empty()) {
      for (int v = 0; v < m.num_vertices(); ++v)
        if (m.is_boundary_vertex(v)) vertices_.push_back(v);
    } else {
      for (int v : listed_) {
        if (v < 0 || v >= m.num_vertices())
          throw RecipeError(fmt::format("fixed_boundary: vertex {} is out of range (the mesh has {})", v,
                                        m.num_vertices()));
        vertices_.push_back(v);
      }
    }
    if (eliminate_)
      for (int v : vertices_)
        for (int c = 0; c < 3; ++c) s.fix(s.variables().block(Variables::kVertexBlock).index(v, c));
  }
  void declare_rows(RowSetup& s) override {
    if (eliminate_) return;
    for (int v : vertices_)
      for (int c = 0; c < 3; ++c) s.add_row({3 * v + c}, v);
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    for (int r = begin; r < end; ++r) {
      const int i = 3 * vertices_[r / 3] + r % 3;
      out.residual(r) = strength_ * (c.x[i] - c.x_initial[i]);
      out.gradient(r)[0] = strength_;
    }
  }

 private:
  bool eliminate_;
  double strength_;
  std::vector<int> listed_, vertices_;
};



class GlideBoundary final : public Term {
 public:
  explicit GlideBoundary(const nlohmann::json& p)
      : mode_(p.at("boundary").get<std::string>()), corners_(p.at("corners").get<std::vector<int>>()) {
    if (mode_ != "glide" && mode_ != "fixed" && mode_ != "free")
      throw RecipeError("glide_boundary: boundary must be 'glide', 'fixed' or 'free', not '" + mode_ + "'");
  }
  void declare_variables(VariableSetup& s) override {
    const Mesh& m = s.mesh();
    const auto& vb = s.variables().block(Variables::kVertexBlock);
    std::vector<char> corner(m.num_vertices(), 0);
    if (mode_ == "free") return;
    for (int v : corners_) {
      if (v < 0 || v >= m.num_vertices())
        throw RecipeError(
            fmt::format("glide_boundary: corner {} is out of range (the mesh has {} vertices)", v, m.num_vertices()));
      corner[v] = 1;
    }
    if (corners_.empty())
      for (int v = 0; v < m.num_vertices(); ++v)
        if (m.is_boundary_vertex(v) && m.valence(v) <= 2) corner[v] = 1;
    for (int l = 0; l < static_cast<int>(m.boundary_loops().size()); ++l) {
      const auto& loop = m.boundary_loops()[l];
      for (int i = 0; i < static_cast<int>(loop.size()); ++i) {
        const int v = loop[i];
        if (mode_ == "fixed" || corner[v] || loop.size() < 3) {
          for (int c = 0; c < 3; ++c) s.fix(vb.index(v, c));
        } else {
          gliders_.push_back({v, l, i});
        }
      }
    }
  }
  void declare_rows(RowSetup& s) override {
    for (const auto& g : gliders_)
      for (int k = 0; k < 2; ++k) s.add_row({3 * g.vertex, 3 * g.vertex + 1, 3 * g.vertex + 2}, g.vertex);
    point_.assign(gliders_.size(), Vec3::Zero());
    normal_.assign(2 * gliders_.size(), Vec3::Zero());
    distance_.assign(gliders_.size(), 0.0);
  }
  void initialize(const Context& c, std::span<double> x) override {
    if (!loops_.empty() || gliders_.empty()) return;  // the polylines are those of the input
    const Mesh& m = *c.mesh;
    for (const auto& loop : m.boundary_loops()) {
      std::vector<Vec3> pts;
      for (int v : loop) pts.emplace_back(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
      loops_.push_back(std::move(pts));
    }
    Vec3 lo = Vec3::Constant(INFINITY), hi = -lo;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (m.is_isolated_vertex(v)) continue;
      const Vec3 q(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    diagonal_ = (hi - lo).norm();
  }
  void refresh(const Context& c) override {
    const Vec3* p = c.positions();
    for (size_t k = 0; k < gliders_.size(); ++k) {
      auto& g = gliders_[k];
      const auto& L = loops_[g.loop];
      const int n = static_cast<int>(L.size());
      const Foot f = closest_on_loop(g, p[g.vertex]);
      const double best_t = f.t;
      g.segment = f.segment;
      const int i = f.segment;
      const Vec3 &a = L[i], &b = L[(i + 1) % n];
      point_[k] = a + best_t * (b - a);
      distance_[k] = (p[g.vertex] - point_[k]).norm();
      Vec3 t = (b - a).normalized();
      // At a polyline vertex the tangent is the mean of the two segments' directions.
      if (best_t <= 0.0) t = (t + (a - L[(i - 1 + n) % n]).normalized()).normalized();
      if (best_t >= 1.0) t = (t + (L[(i + 2) % n] - b).normalized()).normalized();
      if (!t.allFinite()) t = (b - a).normalized();
      tangent_basis(t, normal_[2 * k], normal_[2 * k + 1]);
    }
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const int k = r / 2;
      const Vec3& u = normal_[r];
      out.residual(r) = u.dot(p[gliders_[k].vertex] - point_[k]);
      double* g = out.gradient(r);
      for (int i = 0; i < 3; ++i) g[i] = u[i];
    }
  }
  // How far the gliding vertices are from the input's boundary polylines (the rows are
  // soft: where a face cannot become planar otherwise, a glider leaves its polyline).
  void metrics(const Context&, std::vector<Metric>& out) const override {
    if (gliders_.empty()) return;
    double dmax = 0;
    for (double d : distance_) dmax = std::max(dmax, d);
    out.push_back({"boundary_distance_max", diagonal_ > 0 ? dmax / diagonal_ : dmax});
  }
  void fields(const Context& c, Fields& out) const override {
    if (gliders_.empty()) return;
    std::vector<double> d(c.mesh->num_vertices(), 0.0);
    for (size_t k = 0; k < gliders_.size(); ++k) d[gliders_[k].vertex] = distance_[k] * c.length_scale;
    out.add_vertex("boundary_distance", std::move(d));
  }

 private:
  static constexpr int kWindow = 2;  // segments searched on either side of the last one
  struct Glider {
    int vertex, loop, segment;
  };
  struct Foot {
    int segment;
    double t;
  };
  // Closest point of p on the glider's polyline, searched around its last segment
  // (vertices move little per iteration).
  Foot closest_on_loop(const Glider& g, const Vec3& p) const {
    const auto& L = loops_[g.loop];
    const int n = static_cast<int>(L.size());
    double best = INFINITY;
    Foot foot{g.segment, 0.0};
    for (int d = -kWindow; d <= kWindow; ++d) {
      const int i = ((g.segment + d) % n + n) % n;
      const Vec3 &a = L[i], &b = L[(i + 1) % n];
      const Vec3 e = b - a;
      const double ee = e.squaredNorm();
      const double t = ee > 0 ? std::clamp((p - a).dot(e) / ee, 0.0, 1.0) : 0.0;
      const double dist = (p - (a + t * e)).squaredNorm();
      if (dist < best) best = dist, foot = {i, t};
    }
    return foot;
  }
  std::string mode_;
  std::vector<int> corners_;
  std::vector<Glider> gliders_;
  std::vector<std::vector<Vec3>> loops_;  // input boundary polylines (normalised units)
  std::vector<Vec3> point_, normal_;
  std::vector<double> distance_;  // of each glider to its closest point (normalised units)
  double diagonal_ = 0;           // of the input's bounding box (normalised units)
};

class ClosenessReference final : public Term {
 public:
  explicit ClosenessReference(const nlohmann::json& p)
      : path_(p.at("reference").get<std::string>()), strength_(p.at("strength").get<double>()) {
    if (!(strength_ > 0) || !std::isfinite(strength_))
      throw RecipeError(fmt::format("closeness_reference: strength must be positive, not {}", strength_));
    if (!path_.empty()) reference_ = std::make_unique<LoadedMesh>(read_mesh(path_));
  }
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (m.is_isolated_vertex(v)) continue;
      vertices_.push_back(v);
      s.add_row({3 * v, 3 * v + 1, 3 * v + 2}, v);
    }
    hits_.resize(vertices_.size());
    query_.resize(vertices_.size());
    direction_.assign(vertices_.size(), Vec3::UnitZ());
  }
  void initialize(const Context& c, std::span<double> x) override {
    if (tree_) return;  // built once, from the input as loaded
    const Mesh& m = *c.mesh;
    if (!reference_) {
      std::vector<Vec3> p(m.num_vertices());
      for (int v = 0; v < m.num_vertices(); ++v) p[v] = Vec3(x[3 * v], x[3 * v + 1], x[3 * v + 2]);
      tree_ = std::make_unique<ClosestPointTree>(m, p);
    } else {
      // Model units -> normalised units of this problem: p = (P - centre) / scale.
      const int v0 = vertices_.empty() ? 0 : vertices_[0];
      const Vec3 centre = m.position(v0) - c.length_scale * Vec3(x[3 * v0], x[3 * v0 + 1], x[3 * v0 + 2]);
      const Mesh& r = reference_->mesh;
      std::vector<Vec3> p(r.num_vertices());
      for (int v = 0; v < r.num_vertices(); ++v) p[v] = (r.position(v) - centre) / c.length_scale;
      tree_ = std::make_unique<ClosestPointTree>(r, p);
    }
  }
  void refresh(const Context& c) override {
    const Vec3* p = c.positions();
    for (size_t k = 0; k < vertices_.size(); ++k) query_[k] = p[vertices_[k]];
    tree_->closest(query_, hits_);
    // The row measures the distance along the surface normal at the foot; where the
    // vertex has moved past the reference's border (or round a sharp ridge), the offset
    // v - c is mostly tangential and the normal row would not see it: the row then
    // follows v - c, the gradient of the distance itself.
    for (size_t k = 0; k < vertices_.size(); ++k) {
      const Vec3 d = query_[k] - hits_[k].point;
      const double len = d.norm();
      direction_[k] = hits_[k].normal;
      if (len > 0 && std::abs(hits_[k].normal.dot(d)) < kTangentialCosine * len) direction_[k] = d / len;
    }
  }
  void evaluate(const Context& c, int begin, int end, const RowOutput& out) const override {
    const Vec3* p = c.positions();
    for (int r = begin; r < end; ++r) {
      const Vec3& n = direction_[r];
      out.residual(r) = strength_ * n.dot(p[vertices_[r]] - hits_[r].point);
      double* g = out.gradient(r);
      for (int i = 0; i < 3; ++i) g[i] = strength_ * n[i];
    }
  }
  void metrics(const Context& c, std::vector<Metric>& out) const override {
    double dmax = 0;
    for (const auto& h : hits_) dmax = std::max(dmax, h.distance);
    out.push_back({"reference_distance_max", dmax / tree_->bbox_diagonal()});
  }
  void fields(const Context& c, Fields& out) const override {
    std::vector<double> d(c.mesh->num_vertices(), 0.0);
    for (size_t k = 0; k < vertices_.size(); ++k) d[vertices_[k]] = hits_[k].distance * c.length_scale;
    out.add_vertex("reference_distance", std::move(d));
  }

 private:
  std::string path_;
  double strength_;
  std::unique_ptr<LoadedMesh> reference_;
  std::unique_ptr<ClosestPointTree> tree_;
  std::vector<int> vertices_;
  static constexpr double kTangentialCosine = 0.7;  // offsets over 45 degrees off the normal
  std::vector<Vec3> query_, direction_;
  std::vector<ClosestPoint> hits_;
};

void register_boundary(Registry* r) {
  r->add_term({"fixed_boundary", RowClass::hard,
               "boundary vertices stay where they are: eliminated or held by strong rows (thesis 4.2.1)",
               {{"mode", "eliminate", "'eliminate' (removed from the unknowns) or 'weight' (rows strength*(v - v0))"},
                {"strength", 100.0, "row factor in mode 'weight'"},
                {"vertices", nlohmann::json::array(), "vertex indices to fix; empty: all boundary vertices"}},
               [](const nlohmann::json& p) { return std::make_unique<FixedBoundary>(p); }});
  r->add_term({"glide_boundary", RowClass::hard,
               "boundary vertices glide on the input's boundary polylines, corners fixed (thesis 4.2.1, method 3)",
               {{"boundary", "glide", "'glide' (on the input boundary polylines, corners fixed), 'fixed' (all "
                                      "boundary vertices eliminated) or 'free'"},
                {"corners", nlohmann::json::array(), "boundary vertices to fix in mode glide; empty: valence 2"}},
               [](const nlohmann::json& p) { return std::make_unique<GlideBoundary>(p); }});
  r->add_term({"closeness_reference", RowClass::fairness,
               "strength * n_c.(v - c) = 0, c the closest point on a reference surface (thesis 4.2.1, method 4)",
               {{"reference", "", "reference mesh file (.obj, .off, .ply, .stl, or gzip-compressed; relative to the recipe's folder); empty: the input mesh as loaded", true},
                {"strength", 1.0, "row factor"}},
               [](const nlohmann::json& p) { return std::make_unique<ClosenessReference>(p); }});
}

}  // namespace

KAPPA_PLUGIN("boundary", "0.1.0", register_boundary)
