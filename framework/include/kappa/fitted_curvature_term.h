#pragma once
// A term whose rows at every interior vertex are functions of the vertex's
// osculating-paraboloid shape operator S_i and barycentric area A_i (kappa/paraboloid_fit.h,
// the one-ring widened to the two-ring where it has fewer than 5 vertices), both
// functions of the positions of the neighbourhood; the rows are linearised exactly at
// every refresh (kappa/linearized_term.h) with forward-mode duals (kappa/autodiff.h), the
// vertex positions the only unknowns. The plugins curvature_fit and examples/weingarten
// build their curvature energies on it: a term writes only its residual.
//
// Use (CRTP): class MyTerm final : public FittedCurvatureTerm<MyTerm> with
//   MyTerm() : FittedCurvatureTerm(rows) {}   // rows per vertex, 1 .. kMaxRows
//   template <class T>
//   void residual(const FittedShapeOperator<T>& s, const T& sqrt_area, int group,
//                 std::array<T, kMaxRows>& r) const;
// `s` (entries s00, s01, s11 in an orthonormal tangent frame, trace() = 2H, det() = K;
// a sphere with outward normals has S = I / R) and `sqrt_area` = sqrt(A_i) are in the
// normalised units of the positions: curvature parameters given in model units are
// multiplied by length_scale() (1/length) or its square (1/length^2). `group` is the
// vertex's index among vertices(): per-vertex data of the derived term (IRLS weights)
// is indexed by it. Rows where the fit fails (fewer than 5 independent points) are 0.
#include <kappa/autodiff.h>
#include <kappa/linearized_term.h>
#include <kappa/mesh.h>
#include <kappa/paraboloid_fit.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

namespace kappa {

template <class Derived>
class FittedCurvatureTerm : public LinearizedTerm {
 public:
  static constexpr int kMaxRows = 3;
  // Vertices whose neighbourhood exceeds this size get no rows (never on manifold meshes
  // of sane valence; it bounds the dual numbers' size).
  static constexpr int kMaxNeighbourhood = 32;

  explicit FittedCurvatureTerm(int rows) : rows_(std::clamp(rows, 1, kMaxRows)) {}

  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<int> vertices, fit, support;
    std::vector<std::array<int, 3>> fan;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (!paraboloid_neighbourhood(m, v, 1, vertices, fan, fit)) continue;
      if (vertices.size() > static_cast<size_t>(kMaxNeighbourhood)) continue;
      support.clear();
      for (int u : vertices)
        for (int c = 0; c < 3; ++c) support.push_back(3 * u + c);
      add_linearized_group(s, support, rows_, v);
      hoods_.push_back({v, vertices, fit, fan});
    }
  }

  void initialize(const Context& c, std::span<double> x) override {
    scale_ = c.length_scale;
    LinearizedTerm::initialize(c, x);
  }

 protected:
  // The vertex of each group (row group = one vertex), in the order of the rows.
  int num_vertices() const { return static_cast<int>(hoods_.size()); }
  int vertex(int group) const { return hoods_[group].vertex; }
  // Context::length_scale of the last initialize / refresh (model length per normalised unit).
  double length_scale() const { return scale_; }

  // The fitted shape operator of group g at positions p (doubles; for metrics and weights).
  FittedShapeOperator<double> fit(int group, const Vec3* p) const {
    const Hood& h = hoods_[group];
    std::vector<detail::V3<double>> q(h.vertices.size());
    for (size_t k = 0; k < q.size(); ++k) q[k] = {p[h.vertices[k]].x(), p[h.vertices[k]].y(), p[h.vertices[k]].z()};
    return fit_shape_operator<double>(q, h.fan, h.fit);
  }
  // Principal curvatures k1 >= k2 of a fitted S (normalised units).
  static std::array<double, 2> principal(const FittedShapeOperator<double>& s) {
    const double half = 0.5 * (s.s00 - s.s11), root = std::sqrt(half * half + s.s01 * s.s01), m = 0.5 * (s.s00 + s.s11);
    return {m + root, m - root};
  }

  void prepare(const Context& c) override { scale_ = c.length_scale; }

  void linearize(const Context& c, int group, std::span<double> values, double* jac) const override {
    const size_t n = hoods_[group].vertices.size();
    if (n <= 8) return run<24>(c, group, values, jac);
    if (n <= 16) return run<48>(c, group, values, jac);
    return run<3 * kMaxNeighbourhood>(c, group, values, jac);
  }

 private:
  struct Hood {
    int vertex = -1;
    std::vector<int> vertices, fit;
    std::vector<std::array<int, 3>> fan;
  };

  template <int N>
  void run(const Context& c, int group, std::span<double> values, double* jac) const {
    using D = Dual<N>;
    const Hood& h = hoods_[group];
    const Vec3* p = c.positions();
    const int n = static_cast<int>(3 * h.vertices.size());
    std::array<detail::V3<D>, N / 3> q;
    for (size_t k = 0; k < h.vertices.size(); ++k)
      for (int i = 0; i < 3; ++i) q[k][i] = D::variable(static_cast<int>(3 * k + i), p[h.vertices[k]][i]);
    const auto s = fit_shape_operator<D>(std::span<const detail::V3<D>>(q.data(), h.vertices.size()), h.fan, h.fit);
    std::fill(jac, jac + rows_ * n, 0.0);
    std::fill(values.begin(), values.end(), 0.0);
    if (!s.valid || !(s.area.v > 0)) return;
    std::array<D, kMaxRows> r{};
    static_cast<const Derived&>(*this).residual(s, sqrt(s.area), group, r);
    for (int row = 0; row < rows_; ++row) {
      values[row] = r[row].v;
      for (int k = 0; k < n; ++k) jac[row * n + k] = r[row].d[k];
    }
  }

  int rows_;
  double scale_ = 1.0;
  std::vector<Hood> hoods_;
};

}  // namespace kappa
