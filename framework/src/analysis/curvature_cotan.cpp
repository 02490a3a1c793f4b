// Signed mean curvature from the cotangent Laplacian with mixed Voronoi areas
// (mean_curvature_cotan in kappa/curvature.h; measurements: docs/curvature.md).
#include <kappa/curvature.h>

#include <kappa/error.h>

#include <Eigen/Geometry>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cmath>
#include <limits>

namespace kappa {

std::vector<double> mean_curvature_cotan(const Mesh& mesh, const std::vector<Vec3>& positions) {
  const int nv = mesh.num_vertices();
  if (static_cast<int>(positions.size()) != nv)
    throw InputError("mean_curvature_cotan: positions and mesh differ in vertex count");
  GeometryCache g;
  g.update(mesh, positions.data());
  std::vector<double> out(nv, std::numeric_limits<double>::quiet_NaN());
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 256), [&](const tbb::blocked_range<int>& range) {
    for (int v = range.begin(); v != range.end(); ++v) {
      if (!is_interior_vertex(mesh, v)) continue;
      const Vec3& pi = positions[v];
      Vec3 k = Vec3::Zero();
      double area = 0;
      bool triangles = true;
      // Each incident triangle (v, a, b) in its own winding: the corners at a and b weight
      // the edges (v, b) and (v, a) by their cotangents; the corner at v decides the
      // mixed area (Voronoi part if no angle is obtuse, else area / 2 or area / 4).
      for (int h : mesh.vertex_out_halfedges(v)) {
        const int f = mesh.face(h);
        if (f < 0) continue;
        const auto fv = mesh.face_vertices(f);
        if (fv.size() != 3) {
          triangles = false;
          break;
        }
        int at = 0;
        while (fv[at] != v) ++at;
        const Vec3& pa = positions[fv[(at + 1) % 3]];
        const Vec3& pb = positions[fv[(at + 2) % 3]];
        const Vec3 ea = pa - pi, eb = pb - pi, ab = pb - pa;
        const double area2 = ea.cross(eb).norm();  // twice the triangle's area
        if (!(area2 > 0)) continue;
        const double cot_a = -ea.dot(ab) / area2;  // angle at a: between (v - a) and (b - a)
        const double cot_b = eb.dot(ab) / area2;   // angle at b: between (v - b) and (a - b)
        const double cot_v = ea.dot(eb) / area2;
        k += cot_b * (pi - pa) + cot_a * (pi - pb);
        const double tri = 0.5 * area2;
        if (cot_v < 0)
          area += 0.5 * tri;  // obtuse at v
        else if (cot_a < 0 || cot_b < 0)
          area += 0.25 * tri;  // obtuse elsewhere
        else
          area += 0.125 * (ea.squaredNorm() * cot_b + eb.squaredNorm() * cot_a);
      }
      if (!triangles || !(area > 0)) continue;
      // Each interior edge is seen from both of its faces, so k sums cot alpha + cot beta.
      k /= 2 * area;
      out[v] = 0.5 * k.dot(g.vertex_normal[v]);
    }
  });
  return out;
}

}  // namespace kappa
