// The target estimate of the run report: the most accurate curvature estimator that fits
// the mesh's size (curvature_target_estimate in kappa/curvature.h; the choice is measured
// in docs/curvature.md).
#include <kappa/curvature.h>

namespace kappa {

namespace {

constexpr int kJetDegree = 4, kJetRings = 2;

bool use_jet(int vertices) {
  return vertices >= kTargetEstimateJetMinVertices && vertices <= kTargetEstimateJetMaxVertices;
}

}  // namespace

std::string target_estimate_method(int vertices) {
  if (use_jet(vertices))
    return "jet fitting (degree " + std::to_string(kJetDegree) + ", " + std::to_string(kJetRings) + "-ring)";
  return "the osculating paraboloid (one-ring)";
}

TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                         const TargetQuantity& quantity) {
  TargetEstimate out;
  out.method = target_estimate_method(mesh.num_vertices());
  if (use_jet(mesh.num_vertices())) {
    JetOptions o;
    o.degree = kJetDegree;
    o.rings = kJetRings;
    out.value = mean_curvature_quantity(curvature_jet(mesh, positions, o), quantity);
  } else {
    out.value = mean_curvature_quantity(curvature_paraboloid(mesh, positions, 1), quantity);
  }
  return out;
}

TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                         const std::string& quantity, double parameter) {
  // Unknown quantities fail before the fit.
  return curvature_target_estimate(mesh, positions, target_quantity(quantity, parameter));
}

}  // namespace kappa
