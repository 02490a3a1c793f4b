// The target estimate of the run report: the most accurate curvature estimator that fits
// the mesh's size (curvature_target_estimate in kappa/curvature.h; the choice is measured
// in docs/curvature.md).
#include <kappa/curvature.h>
#include <kappa/geometry.h>

namespace kappa {

namespace {

constexpr int kJetDegree = 4, kJetRings = 2;

bool use_jet(int vertices) {
  return vertices >= kTargetEstimateJetMinVertices && vertices <= kTargetEstimateJetMaxVertices;
}

}  // namespace

std::string target_estimate_method(int vertices, bool triangles, const TargetEstimateOptions& options) {
  if (use_jet(vertices))
    return "jet fitting (degree " + std::to_string(kJetDegree) + ", " + std::to_string(kJetRings) + "-ring)";
  if (triangles && options.shape_operator) return "the shape operator (cubic calibration)";
  return "the osculating paraboloid (one-ring)";
}

TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                         const TargetQuantity& quantity, const TargetEstimateOptions& options) {
  TargetEstimate out;
  const bool triangles = mesh.max_face_degree() == 3, shape_operator = triangles && options.shape_operator;
  out.method = target_estimate_method(mesh.num_vertices(), triangles, options);
  std::vector<VertexCurvature> c;
  if (use_jet(mesh.num_vertices())) {
    JetOptions o;
    o.degree = kJetDegree;
    o.rings = kJetRings;
    c = curvature_jet(mesh, positions, o);
  } else if (shape_operator) {
    c = curvature_shape_operator(mesh, positions, ShapeOperatorCalibration::cubic);
  } else {
    c = curvature_paraboloid(mesh, positions, 1);
  }
  out.value = mean_curvature_quantity(c, quantity);
  GeometryCache g;
  g.update(mesh, positions.data());
  double sum = 0, area = 0;
  std::vector<double> values;
  for (size_t v = 0; v < c.size(); ++v) {
    if (!c[v].valid) continue;
    const double q = quantity.value(c[v]);
    sum += q * g.vertex_area[v];
    area += g.vertex_area[v];
    values.push_back(q);
  }
  if (area > 0) out.area_weighted = sum / area;
  out.median = median(std::move(values));
  return out;
}

TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                         const std::string& quantity, double parameter) {
  // Unknown quantities fail before the fit.
  return curvature_target_estimate(mesh, positions, target_quantity(quantity, parameter));
}

}  // namespace kappa
