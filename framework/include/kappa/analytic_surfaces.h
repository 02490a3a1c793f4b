#pragma once
// Meshes of surfaces whose principal curvatures are known in closed form, with regular,
// random-relaxed and CVT-like triangulations and optional noise: the test set of
// `kappa bench curvature` and of the curvature tests (docs/curvature.md).
//
// Surfaces (model units; closed surfaces have outward normals, the open ones the normal
// given; curvature sign of kappa/curvature.h: a sphere has k1 = k2 = +1/R):
//   sphere     radius R = 1                                    k1 = k2 = 1/R
//   ellipsoid  semi-axes a = 1, b = 0.75, c = 0.5              from the implicit function
//   torus      R = 1, r = 0.4 (about z)                        k1 = 1/r, k2 = cos v / (R + r cos v)
//   saddle     z = a (x^2 - y^2), a = 1, on [-size/2, size/2]^2, size = 1, normal towards +z
//   cylinder   radius 0.5, height 2, about z, open             k1 = 1/R, k2 = 0
// Every vertex lies on the surface before noise; its exact k1 >= k2 and unit normal are
// those of the surface at that point (for the ellipsoid, the torus and the saddle from the
// gradient and Hessian of the implicit function F: n = grad F / |grad F|, the shape
// operator P Hess F P / |grad F| with P = I - n n^T).
//
// Triangulations ("sampling"):
//   regular  sphere: the icosphere of `kappa gen sphere` with the subdivision count whose
//            vertex count 2 + 10 4^s is nearest (in ratio) to `vertices`; ellipsoid: that
//            icosphere scaled by (a, b, c); torus: the (u, v) grid with 2.5 times as many
//            segments as rings, each quad split along one diagonal; saddle: the n x n grid
//            split the same way; cylinder: rings turned by half a segment (near-equilateral).
//   random   `vertices` points drawn uniformly by area (std::mt19937_64(seed), our own
//            mapping to doubles), then `relax` Lloyd iterations (default 3): each
//            interior vertex moves to the centroid of its Voronoi cell (the signed quads
//            vertex - edge midpoint - circumcentre - edge midpoint of its triangles) and
//            back onto the surface, and the points are triangulated again. Closed convex
//            surfaces (sphere, ellipsoid) are triangulated by their convex hull, the others
//            by a 2D Delaunay triangulation in a chart (torus: the conformal coordinates
//            (u, w(v)), periodic in both; saddle: (x, y); cylinder: (R theta, z), periodic
//            in theta). Open surfaces get fixed boundary vertices spaced like the interior
//            and keep their interior vertices at least half that spacing from the border.
//   cvt      the same with relax = 50 (default): close to a centroidal Voronoi
//            tessellation, mostly valence 6 with isolated valence 5 and 7 vertices.
// Noise: after triangulating, every non-boundary vertex moves along its exact normal by
// noise * h * g, h the mean edge length, g standard normal (Box-Muller on the same
// engine); the exact curvatures stay those of the unperturbed point.
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <cstdint>
#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API AnalyticMeshSpec {
  std::string surface = "sphere";    // sphere, ellipsoid, torus, saddle, cylinder
  std::string sampling = "random";   // regular, random, cvt
  int vertices = 2000;               // about this many vertices (exact for random / cvt closed surfaces)
  int relax = -1;                    // Lloyd iterations; -1: 3 (random), 50 (cvt); unused for regular
  double noise = 0.0;                // normal noise, standard deviation in units of the mean edge length
  std::uint64_t seed = 1;
};

struct KAPPA_API AnalyticMesh {
  PolygonSoup soup;
  std::vector<unsigned char> boundary;  // per vertex, 1 on the boundary
  std::vector<Vec3> normal;             // exact unit normal at each vertex (before noise)
  std::vector<double> k1, k2;           // exact principal curvatures there, k1 >= k2
  std::string description;              // one line: surface, sampling, counts, noise
};

// The surface and sampling names, in the order above.
KAPPA_API const std::vector<std::string>& analytic_surface_names();
KAPPA_API const std::vector<std::string>& analytic_sampling_names();

// Builds the mesh of `spec`. Throws InputError for an unknown surface or sampling,
// vertices < 50 or > 2e7, relax < -1, noise < 0 or non-finite.
KAPPA_API AnalyticMesh analytic_mesh(const AnalyticMeshSpec& spec);

}  // namespace kappa
