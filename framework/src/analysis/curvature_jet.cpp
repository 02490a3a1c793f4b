// Per-vertex curvature by CGAL's Monge jet fitting (Jet_fitting_3, Cazals and Pouget):
// the one translation unit of the curvature code that includes CGAL. Contract:
// curvature_jet() in kappa/curvature.h; measurements: docs/curvature.md.
#include <kappa/curvature.h>

#include <kappa/error.h>

#include <CGAL/Eigen_svd.h>
#include <CGAL/Monge_via_jet_fitting.h>
#include <CGAL/Simple_cartesian.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace kappa {

namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Vector = Kernel::Vector_3;
using MongeFit = CGAL::Monge_via_jet_fitting<Kernel, Kernel, CGAL::Eigen_svd>;

Vec3 to_vec(const Vector& v) { return Vec3(v.x(), v.y(), v.z()); }

// Appends to `out` the vertices of the next ring around the ones in `out` (breadth first
// from `ring_begin`), marking them in `seen`. Returns the new ring's first index.
size_t grow_ring(const Mesh& mesh, std::vector<int>& out, size_t ring_begin, std::vector<int>& seen, int stamp) {
  const size_t ring_end = out.size();
  for (size_t k = ring_begin; k < ring_end; ++k)
    for (int j : mesh.vertex_neighbors(out[k]))
      if (seen[j] != stamp) {
        seen[j] = stamp;
        out.push_back(j);
      }
  return ring_end;
}

}  // namespace

int jet_coefficients(int degree) { return (degree + 1) * (degree + 2) / 2; }

int jet_default_rings(int) { return 2; }

std::vector<VertexCurvature> curvature_jet(const Mesh& mesh, const std::vector<Vec3>& positions,
                                           const JetOptions& options) {
  const int nv = mesh.num_vertices();
  if (static_cast<int>(positions.size()) != nv)
    throw InputError("curvature_jet: positions and mesh differ in vertex count");
  if (options.degree < 2 || options.degree > 4)
    throw InputError("curvature_jet: degree must be 2, 3 or 4, got " + std::to_string(options.degree));
  if (options.rings < 0) throw InputError("curvature_jet: rings must be >= 1 (0: the default for the degree)");
  if (!(options.radius >= 0) || !std::isfinite(options.radius))
    throw InputError("curvature_jet: radius must be a finite length >= 0 (0: use rings)");
  const int rings = options.rings > 0 ? options.rings : jet_default_rings(options.degree);
  // At least this many points (the vertex included): the jet's coefficients and a margin,
  // so that no fit interpolates.
  const size_t needed = static_cast<size_t>(jet_coefficients(options.degree)) + 3;
  constexpr int kMaxRings = 12;  // widening stops here (tiny components)
  GeometryCache g;
  g.update(mesh, positions.data());
  std::vector<VertexCurvature> out(nv);
  // Per thread: the marks of the vertices already in a neighbourhood (stamped with the
  // centre vertex, so they never need clearing).
  tbb::enumerable_thread_specific<std::vector<int>> marks([nv] { return std::vector<int>(nv, -1); });
  tbb::parallel_for(tbb::blocked_range<int>(0, nv, 128), [&](const tbb::blocked_range<int>& range) {
    MongeFit fit;
    std::vector<int>& seen = marks.local();
    std::vector<int> nb;
    std::vector<Point> points;
    for (int v = range.begin(); v != range.end(); ++v) {
      VertexCurvature& c = out[v];
      if (!is_interior_vertex(mesh, v)) continue;
      const Vec3 n = g.vertex_normal[v];
      if (n.squaredNorm() == 0) continue;
      // The neighbourhood, the vertex first (CGAL's fitting frame is centred at the first
      // point): rings, or the vertices within `radius` reached through edges between such
      // vertices; widened ring by ring while it has fewer than `needed` points.
      nb.assign(1, v);
      seen[v] = v;
      size_t begin = 0;
      if (options.radius > 0) {
        const double r2 = options.radius * options.radius;
        for (size_t k = 0; k < nb.size(); ++k)
          for (int j : mesh.vertex_neighbors(nb[k]))
            if (seen[j] != v && (positions[j] - positions[v]).squaredNorm() <= r2) {
              seen[j] = v;
              nb.push_back(j);
            }
        // Continue breadth first from the whole set if it is too small.
        begin = 0;
        for (int ring = 0; nb.size() < needed && ring < kMaxRings; ++ring) {
          const size_t before = nb.size();
          begin = grow_ring(mesh, nb, begin, seen, v);
          if (nb.size() == before) break;
        }
      } else {
        for (int ring = 0; (ring < rings || nb.size() < needed) && ring < kMaxRings; ++ring) {
          const size_t before = nb.size();
          begin = grow_ring(mesh, nb, begin, seen, v);
          if (nb.size() == before) break;
        }
      }
      if (nb.size() < needed) continue;
      points.clear();
      for (int j : nb) points.emplace_back(positions[j].x(), positions[j].y(), positions[j].z());
      MongeFit::Monge_form form = fit(points.begin(), points.end(), static_cast<size_t>(options.degree), 2);
      form.comply_wrt_given_normal(Vector(n.x(), n.y(), n.z()));
      // CGAL's curvatures are measured towards its normal (a sphere with outward normal:
      // -1/R); ours are the opposite. k1 = -k_min, along CGAL's minimal direction.
      const double k_max = form.principal_curvatures(0), k_min = form.principal_curvatures(1);
      const Vec3 normal = to_vec(form.normal_direction()).normalized();
      const Vec3 d1 = to_vec(form.minimal_principal_direction()).normalized();
      c.k1 = -k_min;
      c.k2 = -k_max;
      c.normal = normal;
      c.d1 = d1;
      c.d2 = normal.cross(d1);
      c.valid = std::isfinite(c.k1) && std::isfinite(c.k2) && d1.allFinite() && normal.allFinite();
    }
  });
  return out;
}

}  // namespace kappa
