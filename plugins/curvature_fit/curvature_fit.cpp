// Plugin "curvature_fit": curvature energies on the osculating-paraboloid shape operator
// (kappa/fitted_curvature_term.h), differentiated exactly with respect to every position
// of the vertex's neighbourhood, the vertex positions the only unknowns. See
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
#include <kappa/fitted_curvature_term.h>
#include <kappa/kappa.h>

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

class CurvatureFitEnergy final : public FittedCurvatureTerm<CurvatureFitEnergy> {
 public:
  CurvatureFitEnergy(Kind kind, double target, double delta)
      : FittedCurvatureTerm(rows_of(kind)), kind_(kind), target_(target), delta_(delta) {}

  bool linearized() const override { return kind_ != Kind::absolute; }

  void declare_rows(RowSetup& s) override {
    FittedCurvatureTerm::declare_rows(s);
    weight_.assign(2 * num_vertices(), 1.0);
  }

  void initialize(const Context& c, std::span<double> x) override {
    if (kind_ == Kind::gaussian && !have_reference_) {
      std::vector<double> k;
      const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
      for (int g = 0; g < num_vertices(); ++g) {
        const auto s = fit(g, p);
        if (!s.valid) continue;
        const auto kk = principal(s);
        k.push_back(0.5 * (std::abs(kk[0]) + std::abs(kk[1])));
      }
      double median = 0;
      if (!k.empty()) {
        std::nth_element(k.begin(), k.begin() + k.size() / 2, k.end());
        median = k[k.size() / 2];
      }
      reference_ = std::max({median, std::sqrt(std::abs(target_)) * c.length_scale, 1e-3});
      have_reference_ = true;
    }
    FittedCurvatureTerm::initialize(c, x);
  }

  void prepare(const Context& c) override {
    FittedCurvatureTerm::prepare(c);
    if (kind_ != Kind::absolute) return;
    const Vec3* p = c.positions();
    for (int g = 0; g < num_vertices(); ++g) {
      const auto s = fit(g, p);
      const auto k = s.valid ? principal(s) : std::array<double, 2>{0, 0};
      for (int m = 0; m < 2; ++m) weight_[2 * g + m] = 1.0 / std::sqrt(std::abs(k[m]) + delta_);
    }
  }

  template <class T>
  void residual(const FittedShapeOperator<T>& s, const T& ra, int group, std::array<T, kMaxRows>& r) const {
    const double scale = length_scale();
    switch (kind_) {
      case Kind::total:
        r = {ra * s.s00, ra * (std::sqrt(2.0) * s.s01), ra * s.s11};
        break;
      case Kind::umbilic:
        r = {ra * (s.s00 - s.s11), ra * (2.0 * s.s01), T(0)};
        break;
      case Kind::gaussian:
        r = {ra * (s.det() - target_ * scale * scale) / reference_, T(0), T(0)};
        break;
      case Kind::mean:
        r = {ra * (0.5 * s.trace() - target_ * scale), T(0), T(0)};
        break;
      case Kind::absolute: {
        const T half = 0.5 * (s.s00 - s.s11);
        const T root = sqrt(half * half + s.s01 * s.s01 + 1e-30), mid = 0.5 * s.trace();
        r = {ra * weight_[2 * group] * (mid + root), ra * weight_[2 * group + 1] * (mid - root), T(0)};
        break;
      }
    }
  }

  void metrics(const Context& c, std::vector<Metric>& out) const override {
    const Vec3* p = c.positions();
    double sum = 0, k_lo = INFINITY, k_hi = -INFINITY;
    int invalid = 0;
    const double s = 1.0 / c.length_scale;
    for (int g = 0; g < num_vertices(); ++g) {
      const auto f = fit(g, p);
      if (!f.valid) {
        ++invalid;
        continue;
      }
      const auto k = principal(f);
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
  Kind kind_;
  double target_, delta_;
  double reference_ = 1.0;
  bool have_reference_ = false;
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
                  "start": "dome",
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
