#pragma once
// Per-vertex curvature estimation: the calibrated discrete shape operator (thesis
// (4.5), section 2.2.2, with the calibration and sign of docs/curvature.md), the
// osculating paraboloid (thesis section 2.2.4), CGAL's jet fitting and the cotangent
// Laplacian's H. Definitions, calibration derivation and measured accuracy:
// docs/curvature.md.
//
// Conventions (docs/curvature.md, "Conventions")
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
#include <kappa/fields.h>
#include <kappa/export.h>
#include <kappa/geometry.h>
#include <kappa/mesh.h>

#include <Eigen/Core>

#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API VertexCurvature {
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
// vertex, thesis (4.5) with the calibration of docs/curvature.md:
//   W_i = (1/2) (1/A_i) sym( sum over edges e = (i, j) at v_i of  c_e (v_i - v_j)^T ),
//   c_e = n_s x n_t, n_s the face normal left of the halfedge v_j -> v_i, n_t its twin's,
// A_i = g.vertex_area[vertex] (barycentric). `g` must be up to date for `positions`.
// Positive semidefinite on a convex surface with outward normals; one eigenvalue near 0
// along the normal. Returns the zero matrix for boundary/isolated vertices or A_i = 0.
KAPPA_API Eigen::Matrix3d shape_operator(const Mesh& mesh, const Vec3* positions, const GeometryCache& g, int vertex);
// Its numerator N_i = A_i W_i = 1/2 sym(sum_e c_e (v_i - v_j)^T), with the face normals
// computed from `positions` (no GeometryCache): what the cubic calibration's cap compares with.
KAPPA_API Eigen::Matrix3d shape_operator_numerator(const Mesh& mesh, const Vec3* positions, int vertex);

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
KAPPA_API bool shape_operator_quadratic_map(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1,
                                  const Vec3& t2, const Vec3& n, Eigen::Matrix3d& m);

// The response of the same numerator (tangent block, components (xx, xy, yy) of (t1, t2))
// to the cubic part of the surface at an interior vertex: fit z = linear + quadratic +
// cubic in (t1, t2, n) to the vertices of the faces around the vertex and around those (the
// 2-ring on a triangle mesh) by least squares and lift the star
// onto the cubic part alone. The quadratic calibration is exact on quadratic surfaces;
// on a star that is not point-symmetric a cubic term adds O(h) to N_i / A_i, which is
// what makes the operator first order on irregular meshes. Subtracting this response
// from N_i removes that term (docs/curvature.md, "The cubic correction"). Where two rings
// do not determine the cubic (fewer than 12 vertices, or a rank-deficient fit), three. False
// (response untouched) where three do not either, or a face folds over in the projection.
// `fitted` (optional) receives the tangent entries (xx, xy, yy) of the swapped operator
// W = trace(S) I - S of the same fit's quadratic part (S = -Hessian of the height).
KAPPA_API bool shape_operator_cubic_response(const Mesh& mesh, const Vec3* positions, int vertex, const Vec3& t1,
                                             const Vec3& t2, const Vec3& n, Eigen::Vector3d& response,
                                             Eigen::Vector3d* fitted = nullptr);

// How the tangent block of W is calibrated against N_i = 1/2 sym(sum_e c_e (v_i - v_j)^T):
//   area       A_i W = N_i (the factor 1/2 with the barycentric area, above);
//   quadratic  the star's own response m to quadratic surfaces (shape_operator_quadratic_map),
//              blended with the neighbours' operator where the star cannot see a
//              quadratic (below);
//   cubic      quadratic, with the star's response to the cubic part of the surface (fitted
//              to the 2-ring, shape_operator_cubic_response) taken off N_i first: second
//              order on irregular meshes where quadratic is first order (docs/curvature.md,
//              "The cubic correction"). The default.
// The shape_operator term's parameter "calibration" (default "cubic") chooses the same.
enum class ShapeOperatorCalibration { area, quadratic, cubic };

// The cubic calibration's correction is scaled down to at most this fraction of |N_t|
// (docs/curvature.md, "The cubic correction": where a star does not resolve the surface).
inline constexpr double kShapeOperatorCubicCap = 0.1;

// Singular values of the star's response below kShapeOperatorWeakStar A_i count as weak:
// the quadratic calibration blends towards the neighbours' operator there (docs/curvature.md).
inline constexpr double kShapeOperatorWeakStar = 0.1;

// The calibration rows of one vertex, in a frame (r1, r2, r3) (below): with the tangent
// entries W_t = (W_11, W_12, W_22) of W and N_t of N_i in (r1, r2),
//     lhs W_t = rhs (N_t - cubic) + lhs blend T_t   (3 rows; the entries with r3 keep A_i W = N_i),
// T_t the tangent entries, in (r1, r2), of the blend target T: the mean operator W_j of
// the interior neighbours of the vertex (shape_operator_blend_target()).
// area: lhs = A_i I, rhs = I, blend = 0. quadratic: lhs = A_i I and, in the orthonormal
// coordinates (xx, sqrt(2) xy, yy) where m becomes mo = U diag(s) V^T and tau =
// kShapeOperatorWeakStar A_i, f_k = min(1, (s_k / tau)^2),
//     rhs = A_i sum_k f_k / s_k v_k u_k^T,    blend = sum_k (1 - f_k) v_k v_k^T
// (mapped back to the (xx, xy, yy) entries): mo^-1 where every s_k >= tau (exact on
// quadratic surfaces, blend = 0), the neighbours' value in a direction the star does not
// see (s_k = 0: a valence-4 star has one such quadratic, a valence-3 star two), continuous
// in between; m = A_i I gives the area rows. A vertex without interior neighbours takes
// the area value N_t / A_i as its target instead: rhs + blend, blend = 0.
// Frame: (t1, t2, n) as given, unless a face of the star has a non-positive projected
// area on the plane of n (the star folds over there and has no quadratic map); then r3 is
// the direction that maximises the smallest cosine with the star's unit face normals (the
// normalised point of least norm in their convex hull), (r1, r2) = tangent_basis(r3),
// and tilted = true.
// area_fallback: no such direction was found or the values are not finite: the area rows
// in the given frame. smallest_singular_value: s_3 / A_i (1 on a regular star; NaN for
// "area" or a fallback). This is the one implementation of the calibration: the
// shape_operator term builds its rows from it and curvature_shape_operator() solves them.
struct KAPPA_API ShapeOperatorCalibrationRows {
  Eigen::Matrix3d lhs, rhs;
  Eigen::Matrix3d blend = Eigen::Matrix3d::Zero();
  // cubic calibration: the star's response to the surface's cubic part, in the (xx, xy,
  // yy) entries of (r1, r2); the rows solve for N_t - cubic instead of N_t.
  Eigen::Vector3d cubic = Eigen::Vector3d::Zero();
  bool has_cubic = false;
  bool cubic_capped = false;  // the correction was scaled down to kShapeOperatorCubicCap |N_t|
  // cubic calibration at a weak star whose correction was not capped: the blend target T_t
  // is the fit's operator (shape_operator_cubic_response's `fitted`), not the neighbours'.
  Eigen::Vector3d fit_target = Eigen::Vector3d::Zero();
  bool has_fit_target = false;
  Vec3 t1, t2, normal;  // the frame (r1, r2, r3) of the rows
  bool area_fallback = false;
  bool tilted = false;
  double smallest_singular_value = NAN;
};
KAPPA_API ShapeOperatorCalibrationRows shape_operator_calibration(const Mesh& mesh, const Vec3* positions, int vertex,
                                                        double area, const Vec3& t1, const Vec3& t2, const Vec3& n,
                                                        ShapeOperatorCalibration calibration);

// The blend target of the weak-star rows at an interior `vertex`: the mean of the
// operators W_j of its interior neighbours, `w` holding 6 entries per vertex in the
// shape_operator block's order (xx, yy, zz, xy, xz, yz; world coordinates). False (target
// untouched) if the vertex has no interior neighbour.
KAPPA_API bool shape_operator_blend_target(const Mesh& mesh, const double* w, int vertex, Eigen::Matrix3d& target);

// The weak-star rows couple a vertex to its neighbours' operators; their solution is the
// fixed point of: for every vertex v of `weak` (those whose blend is not 0), solve(v,
// target_v) rewrites the 6 entries of w at v from the current target_v
// (shape_operator_blend_target). Gauss-Seidel sweeps in the order of `weak` until no
// entry changes by more than 1e-12 times the largest entry, at most 200 sweeps; returns
// the sweeps done. A contraction (|1 - f_k| <= 1 and the vertices with f_k = 0 in some
// direction are rare and have neighbours that see it). curvature_shape_operator() and the
// shape_operator term's initialisation both solve with it.
KAPPA_API int shape_operator_blend_fixed_point(const Mesh& mesh, const std::vector<int>& weak, double* w,
                                               const std::function<void(int, const Eigen::Matrix3d&)>& solve);

// Counts of curvature_shape_operator's calibration: interior vertices, those that used the
// area rows (area_fallback), those whose star is weak (smallest singular value of the
// quadratic map below kShapeOperatorWeakStar A_i, where the blend applies) and those whose
// frame was tilted because the star folds over in the plane of the vertex normal, and
// (cubic calibration) those without a cubic correction (no full-rank fit) and those whose
// correction was capped (kShapeOperatorCubicCap).
struct KAPPA_API ShapeOperatorCalibrationStats {
  int interior = 0, area_fallback = 0, weak = 0, tilted = 0, no_cubic = 0, cubic_capped = 0;
};

// Principal curvatures of W, the operator the shape_operator term initialises: N_i from
// the unit face normals, the rows of shape_operator_calibration() given the frame of the
// area-weighted vertex normal n (tangent_basis), solved for W (the weak stars together with
// their neighbours, shape_operator_blend_fixed_point()), and the 2x2 eigen problem
// of its projection P W P (P = I - n n^T), directions rotated by 90 degrees.
// In parallel over vertices (TBB). `stats` (optional) receives the counts above.
KAPPA_API std::vector<VertexCurvature> curvature_shape_operator(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                      ShapeOperatorCalibration calibration =
                                                          ShapeOperatorCalibration::cubic,
                                                      ShapeOperatorCalibrationStats* stats = nullptr);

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
KAPPA_API std::vector<VertexCurvature> curvature_paraboloid(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                  int rings = 1);

// Jet fitting (CGAL's Monge_via_jet_fitting, Cazals and Pouget): at an interior vertex,
// a bivariate polynomial of total degree `degree` (2, 3 or 4) is fitted in the least-squares
// sense to the vertex and its neighbourhood in CGAL's PCA frame centred at the vertex, and
// the principal curvatures are those of the fitted graph at the vertex's position (its
// Monge form of degree 2), oriented against the area-weighted vertex normal with the sign
// above (CGAL's sign is the opposite). Neighbourhood: `radius` > 0: the vertices within
// that Euclidean distance (model units) reached from the vertex through edges between
// such vertices; else the `rings`-ring (0: jet_default_rings(degree)). Either is widened
// ring by ring while it has fewer than jet_coefficients(degree) + 3 points. The reported
// normal is the fitted surface's. In parallel over vertices (TBB). Throws InputError for
// a degree outside 2..4, rings < 0 or a negative / non-finite radius.
struct KAPPA_API JetOptions {
  int degree = 4;       // 2, 3 or 4
  int rings = 0;        // k-ring neighbourhood; 0: jet_default_rings(degree)
  double radius = 0.0;  // > 0: Euclidean radius (model units) instead of rings
};
KAPPA_API std::vector<VertexCurvature> curvature_jet(const Mesh& mesh, const std::vector<Vec3>& positions,
                                           const JetOptions& options = {});
// (d + 1)(d + 2) / 2, the number of coefficients of a jet of degree d.
KAPPA_API int jet_coefficients(int degree);
// 2 rings for every degree: on the clean meshes of docs/curvature.md the 2-ring is more
// accurate than the 3-ring also for degree 4 (noisy meshes want a radius instead).
KAPPA_API int jet_default_rings(int degree);

// Signed mean curvature from the cotangent Laplacian (Meyer, Desbrun, Schroeder, Barr
// 2003): with the mixed Voronoi cell area A_i,
//     K_i = 1/(2 A_i) sum_j (cot alpha_ij + cot beta_ij) (v_i - v_j),   H_i = 1/2 K_i . n_i,
// n_i the area-weighted vertex normal (a sphere with outward normals: H = +1/R). Only H:
// the principal curvatures are not estimated. NaN for boundary and isolated vertices and
// for vertices with a non-triangular incident face. In parallel over vertices (TBB).
KAPPA_API std::vector<double> mean_curvature_cotan(const Mesh& mesh, const std::vector<Vec3>& positions);

// Summary of values[v] over the vertices with c[v].valid (and finite values):
// min, median (mean of the two middle values for an even count), max, mean of |value|.
// count = 0 gives NaN statistics.
struct KAPPA_API CurvatureSummary {
  double min, median, max, mean_abs;
  int count;
};
KAPPA_API CurvatureSummary summarize(const std::vector<double>& values, const std::vector<VertexCurvature>& c);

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
KAPPA_API double paraboloid_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions, const std::string& quantity,
                                  double parameter = 0.0);
// The valid quantity names of paraboloid_target_estimate, in the order above.
KAPPA_API const std::vector<std::string>& paraboloid_estimate_quantities();

// The mean over the valid vertices of `c` of a quantity above (InputError for an unknown
// one; NaN when no vertex is valid).
KAPPA_API double mean_curvature_quantity(const std::vector<VertexCurvature>& c, const std::string& quantity,
                               double parameter = 0.0);

// A per-vertex quantity of the principal curvatures, averaged by the target estimate:
// one of the closed list above (target_quantity) or a class's own (SurfaceClassInfo::estimate).
struct KAPPA_API TargetQuantity {
  std::string name;      // printed by the run summary, the history's "paraboloid.quantity"
  double parameter = 0;  // the c of "H-c" and "K-c" (0 otherwise), the history's "parameter"
  std::function<double(const VertexCurvature&)> value;  // of a valid vertex
};
// The quantity of the closed list named `name` (InputError for an unknown one).
KAPPA_API TargetQuantity target_quantity(const std::string& name, double parameter = 0.0);
// The mean of q.value over the valid vertices of `c` (NaN when none is valid).
KAPPA_API double mean_curvature_quantity(const std::vector<VertexCurvature>& c, const TargetQuantity& q);

// The estimate every run reports (run summary "target estimated by <method>", the
// history's "paraboloid" entry): the mean of mean_curvature_quantity over the interior
// vertices by the most accurate estimator that fits the mesh's size, measured by `kappa
// bench curvature` and docs/curvature.md: CGAL jet fitting of degree 4 on the 2-ring for
// kTargetEstimateJetMinVertices <= |V| <= kTargetEstimateJetMaxVertices; on triangle
// meshes outside that range the shape operator with the cubic calibration (second order on
// irregular meshes, 1.4-56x more accurate than the one-ring paraboloid there and better on
// every kind at 250 vertices, where the 2-ring spans too much of a thin torus's tube for a
// degree-4 jet; above 50k the jet's time is no longer small: 3.0-4.1 s per 100k vertices
// on the 2-core benchmark machine against the shape operator's 0.4 s; docs/curvature.md,
// "Run report"), on other meshes there the one-ring osculating paraboloid.
inline constexpr int kTargetEstimateJetMinVertices = 500;
inline constexpr int kTargetEstimateJetMaxVertices = 50000;
struct KAPPA_API TargetEstimate {
  double value = NAN;
  // The same per-vertex values weighted by the vertices' barycentric areas
  // (GeometryCache::vertex_area): the integral of the quantity over the valid vertices'
  // cells divided by their area. Vertices with small cells, where the fits are least
  // reliable, weigh less (the run's target check uses it; docs/recipes.md).
  double area_weighted = NAN;
  // The median of the per-vertex values: what most vertices see, blind to a few outliers
  // (creases, corners) that the means carry.
  double median = NAN;
  // "jet fitting (degree 4, 2-ring)", "the shape operator (cubic calibration)" or "the
  // osculating paraboloid (one-ring)"
  std::string method;
};
// `shape_operator` false: the run optimises the shape operator itself (the shape_operator
// term), so an estimate by that operator would only repeat what the run drove to its
// target; the one-ring paraboloid stands in for it outside the jet's range.
struct KAPPA_API TargetEstimateOptions {
  bool shape_operator = true;
};
// The method curvature_target_estimate uses on a mesh of `vertices` vertices (`triangles`:
// every face is a triangle).
KAPPA_API std::string target_estimate_method(int vertices, bool triangles = true,
                                             const TargetEstimateOptions& options = {});
KAPPA_API TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                         const std::string& quantity, double parameter = 0.0);
KAPPA_API TargetEstimate curvature_target_estimate(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                   const TargetQuantity& quantity,
                                                   const TargetEstimateOptions& options = {});

// The estimates `kappa curvature` offers, by name, as per-vertex fields (the CLI and the
// Python module's kappa.curvature):
//   "shape-operator" curvature_shape_operator with `calibration` ("cubic", "quadratic" or "area");
//   "paraboloid"     curvature_paraboloid with `rings` (0 or 1: one-ring, 2: two-ring);
//   "both"           these two; the paraboloid's fields carry the prefix "paraboloid_";
//   "jet"            curvature_jet with `degree`, `rings` (0: default) or `radius`;
//   "cotan"          mean_curvature_cotan (H only).
// Fields: k1 k2 H K d1x d1y d1z d2x d2y d2z valid (cotan: H valid); boundary and isolated
// vertices (and failed fits) have NaN and valid = 0.
struct CurvatureRequest {
  std::string method = "both";
  std::string calibration = "cubic";
  int rings = 0;
  int degree = 4;
  double radius = 0.0;
};
// One estimator's result: a title for summaries, the curvatures (empty for "cotan"), H
// alone for "cotan", and the calibration counts of the shape operator.
struct CurvatureEstimate {
  std::string title;
  std::vector<VertexCurvature> curvatures;
  std::vector<double> mean_curvature_only;
  bool has_calibration_stats = false;  // the quadratic shape operator
  ShapeOperatorCalibrationStats calibration_stats;
};
// Runs the estimators of `request` in the order above and adds their fields to `fields`.
// Throws InputError naming the problem for an unknown method or calibration, paraboloid
// rings other than 0, 1, 2, negative rings, a radius with a method other than jet, or a
// jet degree outside 2..4.
KAPPA_API std::vector<CurvatureEstimate> estimate_curvatures(const Mesh& mesh, const std::vector<Vec3>& positions,
                                                   const CurvatureRequest& request, Fields& fields);

}  // namespace kappa
