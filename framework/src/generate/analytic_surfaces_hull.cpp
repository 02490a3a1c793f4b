// Convex hull of points in 3D for the triangulations of kappa/analytic_surfaces.h (points on
// a sphere or an ellipsoid: the hull is their triangulation). The one translation unit of
// the analytic surfaces that includes CGAL.
#include <kappa/error.h>
#include <kappa/mesh.h>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/convex_hull_3.h>

#include <algorithm>
#include <array>
#include <map>
#include <string>
#include <vector>

namespace kappa::detail {

// Triangles of the convex hull of `points` (indices into `points`), in CGAL's orientation,
// in a canonical order.
// Throws InputError when a point is not a hull vertex (it lies inside the hull or
// coincides with another point).
std::vector<std::array<int, 3>> convex_hull_triangles(const std::vector<Vec3>& points) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  std::vector<Kernel::Point_3> input;
  input.reserve(points.size());
  std::map<std::array<double, 3>, int> index;
  for (size_t i = 0; i < points.size(); ++i) {
    input.emplace_back(points[i].x(), points[i].y(), points[i].z());
    index.emplace(std::array<double, 3>{points[i].x(), points[i].y(), points[i].z()}, static_cast<int>(i));
  }
  std::vector<Kernel::Point_3> hull_points;
  std::vector<std::array<std::size_t, 3>> hull_faces;
  CGAL::convex_hull_3(input.begin(), input.end(), hull_points, hull_faces);
  if (hull_points.size() != points.size())
    throw InputError("analytic surface: " + std::to_string(points.size() - hull_points.size()) +
                     " of the points are not vertices of their convex hull");
  std::vector<int> original(hull_points.size());
  for (size_t k = 0; k < hull_points.size(); ++k) {
    const auto it = index.find({hull_points[k].x(), hull_points[k].y(), hull_points[k].z()});
    if (it == index.end()) throw InputError("analytic surface: a convex hull vertex is not an input point");
    original[k] = it->second;
  }
  std::vector<std::array<int, 3>> out;
  out.reserve(hull_faces.size());
  for (const auto& f : hull_faces) {
    std::array<int, 3> t = {original[f[0]], original[f[1]], original[f[2]]};
    // Smallest index first (same orientation), then the triangles sorted: CGAL's face order
    // differs from call to call, and the Lloyd step's sums follow it, so without this the
    // same spec gives meshes that differ in the last bits.
    std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
    out.push_back(t);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace kappa::detail
