#pragma once
// Per-vertex curvature estimation: the calibrated discrete shape operator (thesis
// (4.5), section 2.2.2, with DESIGN.md section 4's calibration and sign) and the
// osculating paraboloid (thesis section 2.2.4), the independent check. Definitions,
// calibration derivation and measured accuracy: docs/curvature.md.
//
// Conventions (DESIGN.md section 4)
// - Sign: curvatures are measured against the vertex normal of the mesh's orientation;
//   a sphere with outward normals has k1 = k2 = +1/R and H = +1/R (the thesis uses the
//   opposite sign). Formally the normal curvature in the unit tangent direction t is
//   k(t) = <dN(t), t>: positive where the surface bends away from its normal.
// - Units: model units of `positions` (curvatures in 1/length).
// - Boundary and isolated vertices are not estimated: valid = false, k1 = k2 = NaN.
// - Principal directions d1 (of k1) and d2 (of k2) are unit tangent vectors at the
//   vertex with (d1, d2, normal) right-handed. For the shape operator they are the
//   eigenvectors of W rotated back by 90 degrees in the tangent plane (W's eigenvector
//   along an edge carries the bending across it, "swapped eigenvalues").
#include <kappa/geometry.h>
#include <kappa/mesh.h>

#include <Eigen/Core>

#include <cmath>
#include <string>
#include <vector>

namespace kappa {

struct VertexCurvature {
  double k1 = NAN, k2 = NAN;  // principal curvatures, k1 >= k2 (model units: 1/length)
  Vec3 d1 = Vec3::Zero();     // unit principal direction of k1 (tangent, un-swapped)
  Vec3 d2 = Vec3::Zero();     // unit principal direction of k2; d2 = normal x d1
  Vec3 normal = Vec3::Zero(); // unit normal used (shape operator: the vertex normal of the
                              // GeometryCache; paraboloid: the normal of the fitted surface)
  bool valid = false;         // false for boundary/isolated vertices and fits that failed
  double H() const { return 0.5 * (k1 + k2); }
  double K() const { return k1 * k2; }
};

// Calibration factor applied to (1/A_i) sym(sum_e c_e (v_i - v_j)^T) with A_i the
// barycentric cell area: the cell meets each incident edge in half its length, so the
// normal-cycle estimate (1/A_i) sum_e alpha_e len(e cap Q) e e^T has the factor 1/2
// (docs/curvature.md). Relative to the thesis's (4.5) (A_i = area of the whole one-ring,
// full edge lengths) the calibrated operator is 3/2 times larger.
inline constexpr double kShapeOperatorCalibration = 0.5;

// The calibrated discrete (extended, swapped-eigenvalue) shape operator at an interior
// vertex, thesis (4.5) with DESIGN.md section 4:
//   W_i = (1/2) (1/A_i) sym( sum over edges e = (i, j) at v_i of  c_e (v_i - v_j)^T ),
//   c_e = n_s x n_t, n_s the face normal left of the halfedge v_j -> v_i, n_t its twin's,
// A_i = g.vertex_area[vertex] (barycentric). `g` must be up to date for `positions`.
// Positive semidefinite on a convex surface with outward normals; one eigenvalue near 0
// along the normal. Returns the zero matrix for boundary/isolated vertices or A_i = 0.
Eigen::Matrix3d shape_operator(const Mesh& mesh, const Vec3* positions, const GeometryCache& g, int vertex);

// The response of the calibrated operator's numerator to a quadratic surface, for the
// "quadratic" calibration of the shape_operator term (docs/curvature.md). In the
// orthonormal frame (t1, t2, n) at the interior vertex v_i, place every vertex of the
// star of v_i on the height field z = 1/2 x^T S x over its tangential position
// x = ((v_j - v_i) . t1, (v_j - v_i) . t2), S symmetric, and take the face normals
// (Newell) to first order in S. Then the tangent block, in components (xx, xy, yy) of
// (t1, t2), of N_i = (1/2) sym( sum_e c_e (v_i - v_j)^T ) is m * (W_xx, W_xy, W_yy)^T,
// where W = trace(S) I - S is the swapped operator of S. The area calibration assumes
// m = A_i I; a regular (translation-invariant) star gives m close to that, a distorted
// one does not, and solving with m makes the operator exact on quadratic surfaces
// sampled by any star. Returns false (m untouched) for boundary/isolated vertices and
// where a face of the star folds over in the projection.
bool shape_operator_quadratic_map(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1,
                                  const Vec3& t2, const Vec3& n, Eigen::Matrix3d& m);

// Principal curvatures from W projected to the tangent plane of the vertex normal
// (P W P, P = I - n n^T; the 2x2 eigen problem in a tangent basis), directions
// rotated by 90 degrees. In parallel over vertices (TBB).
std::vector<VertexCurvature> curvature_shape_operator(const Mesh& mesh, const std::vector<Vec3>& positions);

// Osculating paraboloid, thesis 2.2.4. In the frame (x, y tangent, z = the area-weighted
// vertex normal) centred at v_i, least-squares fit of
//   z = a x^2 + b x y + c y^2 + d x + e y
// to the neighbours (the linear terms absorb the O(h) error of the mesh's vertex normal,
// which otherwise biases the curvatures), then the principal curvatures of the graph at
// the origin from the second fundamental form II = Hess / sqrt(1 + d^2 + e^2) relative to
// the first I = [[1 + d^2, d e], [d e, 1 + e^2]] (generalised eigen problem II u = k I u),
// with the sign flipped to the convention above. `rings` = 1: one-ring, widened to the
// two-ring where the one-ring has fewer than 5 neighbours; `rings` = 2: always the
// two-ring. A fit whose normal equations are singular gives valid = false.
// In parallel over vertices (TBB).
std::vector<VertexCurvature> curvature_paraboloid(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                  int rings = 1);

// Summary of values[v] over the vertices with c[v].valid (and finite values):
// min, median (mean of the two middle values for an even count), max, mean of |value|.
// count = 0 gives NaN statistics.
struct CurvatureSummary {
  double min, median, max, mean_abs;
  int count;
};
CurvatureSummary summarize(const std::vector<double>& values, const std::vector<VertexCurvature>& c);

// The run report's "target estimated by the osculating paraboloid" (thesis chapter 5
// tables, "H estimated with osculating paraboloid"): the arithmetic mean over the valid
// (interior) vertices of the one-ring paraboloid estimate of
//   "H"        |H|                 (minimal surfaces)
//   "H-c"      |H - c|, c = parameter (constant mean curvature)
//   "K"        |K|                 (developable)
//   "K-c"      |K - c|, c = parameter (constant Gaussian curvature)
//   "willmore" (k1 - k2)^2 / 4 = H^2 - K (the Willmore integrand, thesis 5.5)
//   "abs"      |k1| + |k2|         (total absolute curvature, thesis 5.6)
// in model units. Throws InputError for an unknown quantity (naming the valid ones).
// NaN when there is no valid vertex.
double paraboloid_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions, const std::string& quantity,
                                  double parameter = 0.0);
// The valid quantity names of paraboloid_target_estimate, in the order above.
const std::vector<std::string>& paraboloid_estimate_quantities();

}  // namespace kappa
