// Plugin "weingarten" (an example built out of tree against an installed kappa, README.md
// beside this file): two Weingarten conditions on the principal curvatures k1 >= k2 of
// the osculating paraboloid (kappa/fitted_curvature_term.h), the vertex positions the only
// unknowns, H = (k1 + k2) / 2, K = k1 k2, with the sign of kappa/curvature.h (a sphere of
// radius R with outward normals: k1 = k2 = 1/R).
//
// umbilicity (target), per interior vertex i with fitted S_i and barycentric area A_i:
//   sqrt(A_i) (S_00 - S_11, 2 S_01): sum (k1 - k2)^2 A, zero exactly where k1 = k2.
// linear_weingarten (target), parameters a, b, c (model units):
//   sqrt(A_i) (a H + b K / s - c s) in normalised units (s = Context::length_scale), i.e.
//   s (a H + b K - c) in model units: zero where a H + b K = c.
// edge_strain (fairness), per edge: |x_b - x_a| / l_ab - 1, l_ab the edge's input length
//   (sum of squared relative length changes; it resists stretching, not bending), written
//   as its residual only (kappa/residual_term.h).
#include <kappa/fitted_curvature_term.h>
#include <kappa/kappa.h>
#include <kappa/residual_term.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <vector>

namespace {

using namespace kappa;

class Umbilicity final : public FittedCurvatureTerm<Umbilicity> {
 public:
  Umbilicity() : FittedCurvatureTerm(2) {}

  template <class T>
  void residual(const FittedShapeOperator<T>& s, const T& sqrt_area, int, std::array<T, kMaxRows>& r) const {
    r[0] = sqrt_area * (s.s00 - s.s11);
    r[1] = sqrt_area * (2.0 * s.s01);
  }
};

class LinearWeingarten final : public FittedCurvatureTerm<LinearWeingarten> {
 public:
  LinearWeingarten(double a, double b, double c) : FittedCurvatureTerm(1), a_(a), b_(b), c_(c) {}

  template <class T>
  void residual(const FittedShapeOperator<T>& s, const T& sqrt_area, int, std::array<T, kMaxRows>& r) const {
    const double scale = length_scale();
    r[0] = sqrt_area * (a_ * 0.5 * s.trace() + (b_ / scale) * s.det() - c_ * scale);
  }

  void metrics(const Context& c, std::vector<Metric>& out) const override {
    // max |a H + b K - c| over the fitted vertices, model units.
    double worst = 0;
    for (int g = 0; g < num_vertices(); ++g) {
      const auto f = fit(g, c.positions());
      if (!f.valid) continue;
      const double h = 0.5 * f.trace() / c.length_scale, k = f.det() / (c.length_scale * c.length_scale);
      worst = std::max(worst, std::abs(a_ * h + b_ * k - c_));
    }
    out.push_back({"weingarten_max", worst});
  }

 private:
  double a_, b_, c_;
};

// The gradient comes from dual numbers: the term writes only residual() (docs/plugins.md,
// "Residual-only terms").
class EdgeStrain final : public ResidualTerm<EdgeStrain, 6> {
 public:
  void declare_rows(RowSetup& s) override {
    const Mesh& m = s.mesh();
    for (int e = 0; e < m.num_edges(); ++e) {
      const int h = m.edge_halfedge(e), a = m.from(h), b = m.to(h);
      add_residual_group(s, {3 * a, 3 * a + 1, 3 * a + 2, 3 * b, 3 * b + 1, 3 * b + 2});
      ends_.push_back({a, b});
    }
  }
  void initialize(const Context& c, std::span<double> x) override {
    const Vec3* p = reinterpret_cast<const Vec3*>(x.data());
    length_.clear();
    for (const auto& [a, b] : ends_) length_.push_back(std::max((p[b] - p[a]).norm(), 1e-12));
    ResidualTerm::initialize(c, x);
  }
  // in: x, y, z of the edge's two vertices; out: the edge's one row.
  template <class T>
  void residual(const Context&, int edge, const T* in, T* out) const {
    const T dx = in[3] - in[0], dy = in[4] - in[1], dz = in[5] - in[2];
    out[0] = sqrt(dx * dx + dy * dy + dz * dz) / length_[edge] - 1.0;
  }

 private:
  std::vector<std::array<int, 2>> ends_;
  std::vector<double> length_;  // input lengths (normalised units)
};

// The shared part of both classes: the boundary fixed, the condition as the target, the
// Dirichlet energy of the step as its metric (damping: it does not bias the result),
// Levenberg-Marquardt steps.
nlohmann::json class_recipe(const std::string& term, const std::string& motion) {
  nlohmann::json r = nlohmann::json::parse(R"({
    "terms": [
      {"term": "fixed_boundary"},
      {"term": "dirichlet_step", "weight": 1, "params": {"majorize": false}}
    ],
    "stop": {"max_iterations": 60, "energy_rtol": 1e-10, "step_tol": 1e-10, "fold_angle": 120, "max_retries": 12},
    "solver": {"eps": 1e-6, "damping": "adaptive"}
  })");
  r["terms"].push_back({{"term", term}, {"weight", 1}});
  r["solver"]["motion"] = motion;
  return r;
}

double parameter(const std::map<std::string, double>& p, const char* name) {
  const auto it = p.find(name);
  return it == p.end() ? 0.0 : it->second;
}

void register_weingarten(Registry* r) {
  r->add_term({"umbilicity", RowClass::target,
               "sqrt(A_i) (S_00 - S_11, 2 S_01) of the osculating-paraboloid shape operator per interior vertex: "
               "sum (k1 - k2)^2 A",
               {}, [](const nlohmann::json&) { return std::make_unique<Umbilicity>(); }});
  r->add_term({"linear_weingarten", RowClass::target,
               "sqrt(A_i) (a H + b K - c) of the osculating-paraboloid shape operator per interior vertex (model "
               "units, scaled by the length scale)",
               {{"a", 1.0, "factor of H (model units; sphere of radius R with outward normals: H = 1/R)"},
                {"b", 0.0, "factor of K (K = 1/R^2 on that sphere)"},
                {"c", 0.0, "right-hand side (1/length where a != 0)"}},
               [](const nlohmann::json& p) {
                 return std::make_unique<LinearWeingarten>(p.at("a").get<double>(), p.at("b").get<double>(),
                                                           p.at("c").get<double>());
               }});

  r->add_term({"edge_strain", RowClass::fairness,
               "|x_b - x_a| / l_ab - 1 per edge, l_ab the input length: relative stretch (gradient by dual numbers)",
               {}, [](const nlohmann::json&) { return std::make_unique<EdgeStrain>(); }});

  // Shape energy on closed or strongly curved meshes: full motion, as the bending classes.
  SurfaceClassInfo umbilic{"umbilic", "umbilic surface k1 = k2 (spheres, planes): sum (k1 - k2)^2 A on the fitted "
                                      "shape operator, boundary fixed",
                           class_recipe("umbilicity", "full"), {}};
  umbilic.estimate = {"|k1-k2|", [](double k1, double k2, const auto&) { return std::abs(k1 - k2); }};
  r->add_class(std::move(umbilic));

  SurfaceClassInfo linear{"linear-weingarten",
                          "linear Weingarten surface a H + b K = c on the fitted shape operator, boundary fixed "
                          "(a = 1, b = 0: constant mean curvature c; a = 0, b = 1: constant Gaussian curvature c)",
                          class_recipe("linear_weingarten", "normal"),
                          {{"a", 1.0, "factor of H"}, {"b", 0.0, "factor of K"}, {"c", 0.0, "right-hand side"}}};
  linear.estimate = {"|aH+bK-c|", [](double k1, double k2, const std::map<std::string, double>& p) {
                       const double h = 0.5 * (k1 + k2), k = k1 * k2;
                       return std::abs(parameter(p, "a") * h + parameter(p, "b") * k - parameter(p, "c"));
                     }};
  r->add_class(std::move(linear));
}

}  // namespace

KAPPA_PLUGIN("weingarten", "0.1.0", register_weingarten)
