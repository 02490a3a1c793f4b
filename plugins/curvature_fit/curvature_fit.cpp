// Plugin "curvature_fit": curvature energies on the osculating-paraboloid shape operator
// (kappa/paraboloid_fit.h), differentiated exactly with respect to every position of the
// vertex's neighbourhood (kappa/autodiff.h), the vertex positions the only unknowns. See
// README.md beside this file.
//
// curvature_fit_energy (target), per interior vertex i with fitted S_i (k1 >= k2 its
// eigenvalues) and barycentric area A_i, both functions of the positions:
//   kind "total"     sqrt(A_i) (S00, sqrt2 S01, S11)        sum (k1^2 + k2^2) A
//   kind "umbilic"   sqrt(A_i) (S00 - S11, 2 S01)           sum (k1 - k2)^2 A
//   kind "gaussian"  sqrt(A_i) (det S_i - K) / k_ref        sum (K_i - K)^2 A / k_ref^2
//   kind "mean"      sqrt(A_i) (trace S_i / 2 - H)          sum (H_i - H)^2 A
//   kind "absolute"  sqrt(A_i / (|k_m'| + delta)) k_m, m = 1, 2, k_m' of the iterate:
//                    reweighted each iteration, sum (|k1| + |k2|) A at a fixed point
// k_ref = max(median (|k1| + |k2|) / 2 of the input, sqrt|K|, 1e-3) (normalised units):
// Gaussian-curvature rows are second order in curvature, too small to move the mesh without
// it. Curvature parameters in model units. Rows linearised exactly at every refresh.
#include <kappa/autodiff.h>
#include <kappa/kappa.h>
#include <kappa/linearized_term.h>
#include <kappa/paraboloid_fit.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>

namespace {

using namespace kappa;

enum class Kind { total, umbilic, gaussian, mean, absolute };

int rows_of(Kind k) {
  switch (k) {
    case Kind::total: return 3;
    case Kind::umbilic: return 2;
    case Kind::absolute: return 2;
    default: return 1;
  }
}

class CurvatureFitEnergy final : public LinearizedTerm {
 public:
  CurvatureFitEnergy(Kind kind, double target, double delta) : kind_(kind), target_(target), delta_(delta) {}

  bool linearized() const override { return kind_ != Kind::absolute; }

  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    std::vector<int> vertices, fit, support;
    std::vector<std::array<int, 3>> fan;
    for (int v = 0; v < m.num_vertices(); ++v) {
      if (!paraboloid_neighbourhood(m, v, 1, vertices, fan, fit)) continue;
      if (vertices.size() > 32) continue;  // never on manifold meshes of sane valence
      Hood h;
      h.vertex = v;
      h.vertices = vertices;
      h.fan = fan;
      h.fit = fit;
      support.clear();
      for (int u : vertices)
        for (int c = 0; c < 3; ++c) support.push_back(3 * u + c);
      add_linearized_group(s, support, rows_of(kind_), v);
      hoods_.push_back(std::move(h));
    }
    weight_.assign(2 * hoods_.size(), 1.0);
  }

  void initialize(const Context& c, std::span<double> x) override {
    scale_ = c.length_scale;
    if (kind_ == Kind::gaussian && !have_reference_) {
      std::vector<double> k;
      const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
      for (const Hood& h : hoods_) {
        const auto s = evaluate_double(h, p);
        if (!s.valid) continue;
        const double half = 0.5 * (s.s00 - s.s11), root = std::sqrt(half * half + s.s01 * s.s01);
        const double m = 0.5 * (s.s00 + s.s11);
        k.push_back(0.5 * (std::abs(m + root) + std::abs(m - root)));
      }
      double median = 0;
      if (!k.empty()) {
        std::nth_element(k.begin(), k.begin() + k.size() / 2, k.end());
        median = k[k.size() / 2];
      }
      reference_ = std::max({median, std::sqrt(std::abs(target_)) * scale_, 1e-3});
      have_reference_ = true;
    }
    LinearizedTerm::initialize(c, x);
  }

  void prepare(const Context& c) override {
    scale_ = c.length_scale;
    if (kind_ != Kind::absolute) return;
    const Vec3* p = c.positions();
    for (size_t i = 0; i < hoods_.size(); ++i) {
      const auto s = evaluate_double(hoods_[i], p);
      double k[2] = {0, 0};
      if (s.valid) eigen(s.s00, s.s01, s.s11, k);
      for (int m = 0; m < 2; ++m) weight_[2 * i + m] = 1.0 / std::sqrt(std::abs(k[m]) + delta_);
    }
  }

  void linearize(const Context& c, int group, std::span<double> values, double* jac) const override {
    const Hood& h = hoods_[group];
    const size_t n = h.vertices.size();
    if (n <= 8) return run<24>(c, group, values, jac);
    if (n <= 16) return run<48>(c, group, values, jac);
    return run<96>(c, group, values, jac);
  }

  void metrics(const Context& c, std::vector<Metric>& out) const override {
    const Vec3* p = c.positions();
    double sum = 0, k_lo = INFINITY, k_hi = -INFINITY;
    int invalid = 0;
    const double s = 1.0 / c.length_scale;
    for (const Hood& h : hoods_) {
      const auto f = evaluate_double(h, p);
      if (!f.valid) {
        ++invalid;
        continue;
      }
      double k[2];
      eigen(f.s00, f.s01, f.s11, k);
      switch (kind_) {
        case Kind::total: sum += (k[0] * k[0] + k[1] * k[1]) * f.area; break;
        case Kind::umbilic: sum += (k[0] - k[1]) * (k[0] - k[1]) * f.area; break;
        case Kind::absolute: sum += (std::abs(k[0]) + std::abs(k[1])) * f.area * c.length_scale; break;
        default: break;
      }
      const double q = kind_ == Kind::mean ? 0.5 * (k[0] + k[1]) * s : k[0] * k[1] * s * s;
      k_lo = std::min(k_lo, q);
      k_hi = std::max(k_hi, q);
    }
    out.push_back({"curvature_fit_invalid", static_cast<double>(invalid)});
    switch (kind_) {
      case Kind::total: out.push_back({"total_curvature", sum}); break;
      case Kind::umbilic: out.push_back({"willmore_umbilic", sum}); break;
      case Kind::absolute: out.push_back({"total_absolute_curvature", sum}); break;
      case Kind::gaussian:
        out.push_back({"K_min", k_lo});
        out.push_back({"K_max", k_hi});
        out.push_back({"curvature_reference", reference_ / c.length_scale});
        break;
      case Kind::mean:
        out.push_back({"H_min", k_lo});
        out.push_back({"H_max", k_hi});
        break;
    }
  }

 private:
  struct Hood {
    int vertex = -1;
    std::vector<int> vertices, fit;
    std::vector<std::array<int, 3>> fan;
  };

  static void eigen(double s00, double s01, double s11, double k[2]) {
    const double half = 0.5 * (s00 - s11), root = std::sqrt(half * half + s01 * s01), m = 0.5 * (s00 + s11);
    k[0] = m + root;
    k[1] = m - root;
  }

  FittedShapeOperator<double> evaluate_double(const Hood& h, const Vec3* p) const {
    std::vector<detail::V3<double>> q(h.vertices.size());
    for (size_t k = 0; k < q.size(); ++k) q[k] = {p[h.vertices[k]].x(), p[h.vertices[k]].y(), p[h.vertices[k]].z()};
    return fit_shape_operator<double>(q, h.fan, h.fit);
  }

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
    const int rows = rows_of(kind_);
    std::fill(jac, jac + rows * n, 0.0);
    std::fill(values.begin(), values.end(), 0.0);
    if (!s.valid || !(s.area.v > 0)) return;
    const D ra = sqrt(s.area);
    std::array<D, 3> r;
    switch (kind_) {
      case Kind::total:
        r = {ra * s.s00, ra * (std::sqrt(2.0) * s.s01), ra * s.s11};
        break;
      case Kind::umbilic:
        r = {ra * (s.s00 - s.s11), ra * (2.0 * s.s01), D(0)};
        break;
      case Kind::gaussian:
        r = {ra * (s.det() - target_ * scale_ * scale_) / reference_, D(0), D(0)};
        break;
      case Kind::mean:
        r = {ra * (0.5 * s.trace() - target_ * scale_), D(0), D(0)};
        break;
      case Kind::absolute: {
        const D half = 0.5 * (s.s00 - s.s11);
        const D root = sqrt(half * half + s.s01 * s.s01 + 1e-30), mid = 0.5 * s.trace();
        r = {ra * weight_[2 * group] * (mid + root), ra * weight_[2 * group + 1] * (mid - root), D(0)};
        break;
      }
    }
    for (int row = 0; row < rows; ++row) {
      values[row] = r[row].v;
      for (int k = 0; k < n; ++k) jac[row * n + k] = r[row].d[k];
    }
  }

  Kind kind_;
  double target_, delta_;
  double scale_ = 1.0, reference_ = 1.0;
  bool have_reference_ = false;
  std::vector<Hood> hoods_;
  std::vector<double> weight_;  // absolute: 1 / sqrt(|k_m| + delta) of the iterate, per vertex and m
};

Kind parse_kind(const std::string& k) {
  if (k == "total") return Kind::total;
  if (k == "umbilic") return Kind::umbilic;
  if (k == "gaussian") return Kind::gaussian;
  if (k == "mean") return Kind::mean;
  if (k == "absolute") return Kind::absolute;
  throw RecipeError("curvature_fit_energy: kind must be total, umbilic, gaussian, mean or absolute, not '" + k + "'");
}

void register_curvature_fit(Registry* r) {
  r->add_term({"curvature_fit_energy", RowClass::target,
               "curvature energy of the osculating-paraboloid shape operator per interior vertex (kind: total "
               "k1^2 + k2^2, umbilic (k1 - k2)^2, gaussian (K - K0)^2, mean (H - H0)^2, absolute |k1| + |k2|), "
               "times the vertex area; exact derivatives in the positions",
               {{"kind", "total", "total, umbilic, gaussian, mean or absolute"},
                {"K", 0.0, "kind gaussian: target Gaussian curvature (model units; unit sphere: 1)"},
                {"H", 0.0, "kind mean: target mean curvature (model units; sphere with outward normals: 1/R)"},
                {"delta", 1e-3, "kind absolute: IRLS regularisation of |k| (normalised units)"}},
               [](const nlohmann::json& p) {
                 const Kind kind = parse_kind(p.at("kind").get<std::string>());
                 const double target = kind == Kind::gaussian ? p.at("K").get<double>() : p.at("H").get<double>();
                 const double delta = p.at("delta").get<double>();
                 if (!(delta > 0)) throw RecipeError("curvature_fit_energy: param delta must be > 0");
                 return std::make_unique<CurvatureFitEnergy>(kind, target, delta);
               }});
  // Surface classes, built on developable (docs/recipes.md, "Classes built on classes"):
  // the boundary fixed, the energy as the target, the Dirichlet energy of the step as its
  // metric (damping; it does not bias the result), Levenberg-Marquardt. Shape energies
  // (total, umbilic) of closed or strongly curved meshes collapse triangles without the
  // conformal distortion barrier, which fades to 1e-2 (as for willmore); zero-residual
  // targets (developable, cgc) take normal steps.
  r->add_class({"developable", "developable surface K = 0 on the fitted shape operator, boundary fixed",
                nlohmann::json::parse(R"({
                  "terms": [
                    {"term": "fixed_boundary"},
                    {"term": "dirichlet_step", "weight": 1, "params": {"majorize": false}},
                    {"term": "curvature_fit_energy", "weight": 1, "params": {"kind": "gaussian", "K": 0.0}}
                  ],
                  "solver": {"eps": 1e-6, "damping": "adaptive", "motion": "normal"},
                  "stop": {"max_iterations": 100, "energy_rtol": 1e-10, "step_tol": 1e-10, "fold_angle": 120,
                           "max_retries": 12},
                  "estimate": {"quantity": "K"}
                })"),
                {}});
  r->add_class({"cgc", "constant Gaussian curvature K = c on the fitted shape operator, boundary fixed",
                nlohmann::json::parse(R"({
                  "base": "developable",
                  "estimate": {"quantity": "K-c", "parameter_from": "K"}
                })"),
                {{"K", 0.0, "target Gaussian curvature (model units; unit sphere: K = 1)"}}});
  r->add_class({"total-curvature-fit", "total curvature sum (k1^2 + k2^2) A on the fitted shape operator",
                nlohmann::json::parse(R"({
                  "base": "developable",
                  "terms": [
                    {"term": "curvature_fit_energy", "params": {"kind": "total"}},
                    {"term": "conformal_distortion", "weight": {"from": 1, "to": 1e-2, "iterations": 60, "ramp": "log"}}
                  ],
                  "solver": {"motion": "full"},
                  "stop": {"max_iterations": 300},
                  "estimate": {"quantity": "willmore"}
                })"),
                {}});
  r->add_class({"willmore-umbilic", "sum (k1 - k2)^2 A (the thesis's Willmore energy) on the fitted shape operator",
                nlohmann::json::parse(R"({
                  "base": "total-curvature-fit",
                  "terms": [{"term": "curvature_fit_energy", "params": {"kind": "umbilic"}}]
                })"),
                {}});
}

}  // namespace

KAPPA_PLUGIN("curvature_fit", "0.1.0", register_curvature_fit)
