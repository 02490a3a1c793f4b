// The estimates of `kappa curvature` as per-vertex fields (estimate_curvatures in
// kappa/curvature.h), shared by the CLI and the Python module.
#include <kappa/curvature.h>
#include <kappa/error.h>

#include <fmt/format.h>

#include <cmath>

namespace kappa {

namespace {

// Adds k1 k2 H K d1x d1y d1z d2x d2y d2z valid under `prefix`; invalid (boundary,
// isolated) vertices get NaN and valid = 0.
void add_fields(Fields& fields, const std::string& prefix, const std::vector<VertexCurvature>& c) {
  const size_t n = c.size();
  std::vector<double> k1(n), k2(n), h(n), k(n), valid(n);
  std::vector<std::vector<double>> d(6, std::vector<double>(n));
  for (size_t v = 0; v < n; ++v) {
    const bool ok = c[v].valid;
    k1[v] = ok ? c[v].k1 : NAN;
    k2[v] = ok ? c[v].k2 : NAN;
    h[v] = ok ? c[v].H() : NAN;
    k[v] = ok ? c[v].K() : NAN;
    valid[v] = ok ? 1 : 0;
    for (int a = 0; a < 3; ++a) {
      d[a][v] = ok ? c[v].d1[a] : NAN;
      d[3 + a][v] = ok ? c[v].d2[a] : NAN;
    }
  }
  fields.add_vertex(prefix + "k1", std::move(k1));
  fields.add_vertex(prefix + "k2", std::move(k2));
  fields.add_vertex(prefix + "H", std::move(h));
  fields.add_vertex(prefix + "K", std::move(k));
  const char* names[6] = {"d1x", "d1y", "d1z", "d2x", "d2y", "d2z"};
  for (int a = 0; a < 6; ++a) fields.add_vertex(prefix + names[a], std::move(d[a]));
  fields.add_vertex(prefix + "valid", std::move(valid));
}

// H only (cotan): the fields H and valid.
void add_h_fields(Fields& fields, const std::vector<double>& h) {
  std::vector<double> valid(h.size());
  for (size_t v = 0; v < h.size(); ++v) valid[v] = std::isfinite(h[v]) ? 1 : 0;
  fields.add_vertex("H", h);
  fields.add_vertex("valid", std::move(valid));
}

}  // namespace

std::vector<CurvatureEstimate> estimate_curvatures(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                   const CurvatureRequest& r, Fields& fields) {
  const std::string& method = r.method;
  if (method != "shape-operator" && method != "paraboloid" && method != "both" && method != "jet" &&
      method != "cotan")
    throw InputError(fmt::format("curvature: unknown method '{}'; valid: shape-operator, paraboloid, both, jet, cotan",
                                 method));
  if (r.calibration != "cubic" && r.calibration != "quadratic" && r.calibration != "area")
    throw InputError(
        fmt::format("curvature: unknown calibration '{}'; valid: cubic, quadratic, area", r.calibration));
  const bool paraboloid = method == "paraboloid" || method == "both";
  if (paraboloid && r.rings != 0 && r.rings != 1 && r.rings != 2)
    throw InputError(fmt::format("curvature: the paraboloid takes --rings 1 or 2, got {}", r.rings));
  if (r.radius > 0 && method != "jet") throw InputError("curvature: --radius is for --method jet");
  if (r.rings < 0) throw InputError("curvature: --rings must be >= 1");
  if (!std::isfinite(r.radius) || r.radius < 0)
    throw InputError(fmt::format("curvature: --radius must be a positive number, got {}", r.radius));
  std::vector<CurvatureEstimate> out;
  if (method == "shape-operator" || method == "both") {
    const auto calibration = r.calibration == "area"        ? ShapeOperatorCalibration::area
                             : r.calibration == "quadratic" ? ShapeOperatorCalibration::quadratic
                                                            : ShapeOperatorCalibration::cubic;
    CurvatureEstimate e;
    e.curvatures = curvature_shape_operator(mesh, positions, calibration, &e.calibration_stats);
    e.has_calibration_stats = calibration != ShapeOperatorCalibration::area;
    e.title = fmt::format("shape operator W ({} calibration, thesis (4.5))", r.calibration);
    add_fields(fields, "", e.curvatures);
    out.push_back(std::move(e));
  }
  if (paraboloid) {
    const int rings = r.rings == 0 ? 1 : r.rings;
    CurvatureEstimate e;
    e.curvatures = curvature_paraboloid(mesh, positions, rings);
    e.title = fmt::format("osculating paraboloid ({}-ring fit)", rings);
    add_fields(fields, method == "both" ? "paraboloid_" : "", e.curvatures);
    out.push_back(std::move(e));
  }
  if (method == "jet") {
    JetOptions o;
    o.degree = r.degree;
    o.rings = r.rings;
    o.radius = r.radius;
    CurvatureEstimate e;
    e.curvatures = curvature_jet(mesh, positions, o);
    const std::string where = o.radius > 0 ? fmt::format("radius {:g}", o.radius)
                                           : fmt::format("{}-ring", o.rings > 0 ? o.rings : jet_default_rings(o.degree));
    e.title = fmt::format("jet fitting (CGAL Monge_via_jet_fitting, degree {}, {})", o.degree, where);
    add_fields(fields, "", e.curvatures);
    out.push_back(std::move(e));
  }
  if (method == "cotan") {
    CurvatureEstimate e;
    e.mean_curvature_only = mean_curvature_cotan(mesh, positions);
    e.title = "mean curvature by the cotangent Laplacian (H only)";
    add_h_fields(fields, e.mean_curvature_only);
    out.push_back(std::move(e));
  }
  return out;
}

}  // namespace kappa
