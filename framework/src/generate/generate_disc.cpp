// 2D Delaunay triangulation for the `disc` shape of the generator (kappa/generate.h).
// The only translation unit of the generator that includes CGAL.
#include <kappa/error.h>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <Eigen/Core>

#include <array>
#include <string>
#include <utility>
#include <vector>

namespace kappa::detail {

// Triangles of the Delaunay triangulation of `points` (indices into `points`),
// counter-clockwise in the plane. Throws InputError when points coincide (a point
// would be missing from the triangulation) or all points are collinear.
std::vector<std::array<int, 3>> delaunay_triangles(const std::vector<Eigen::Vector2d>& points) {
  using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
  using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<int, Kernel>;
  using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
  using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;

  std::vector<std::pair<Kernel::Point_2, int>> input;
  input.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i)
    input.emplace_back(Kernel::Point_2(points[i].x(), points[i].y()), static_cast<int>(i));

  Delaunay triangulation;
  triangulation.insert(input.begin(), input.end());
  if (triangulation.number_of_vertices() != points.size())
    throw InputError("generate: disc: " + std::to_string(points.size() - triangulation.number_of_vertices()) +
                     " coinciding points in the Delaunay input");
  if (triangulation.dimension() < 2)
    throw InputError("generate: disc: Delaunay input points are collinear");

  std::vector<std::array<int, 3>> triangles;
  triangles.reserve(triangulation.number_of_faces());
  for (auto face = triangulation.finite_faces_begin(); face != triangulation.finite_faces_end(); ++face)
    triangles.push_back({face->vertex(0)->info(), face->vertex(1)->info(), face->vertex(2)->info()});
  return triangles;
}

}  // namespace kappa::detail
