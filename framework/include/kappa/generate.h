#pragma once
// Mesh generator for the example shapes of the thesis (chapter 5, figures 5.2-5.18,
// and the Python generator of section 4, figure 4.7): surfaces given by a
// parametrisation, sampled on a regular pattern, triangulated (or quads where the
// shape supports it), optionally with a seeded perturbation of the interior vertices.
//
// Conventions shared by all shapes
// - Model units; every shape is centred sensibly (see each shape); z is the axis of
//   the surfaces of revolution, whose faces are wound so that the face normal points
//   away from the axis; closed surfaces have outward normals; open sheets (disc,
//   sphere_cap, saddle, helicoid, kink_buckle) have normals towards +z (or the
//   analytic normal d/du x d/dv given with the shape).
// - Counts are parameters holding whole numbers ("segments": vertices around,
//   "rings": vertex circles along the axis, "nu"/"nv"/"n": vertices per grid line).
// - Boundary flags are known by construction: 1 for the vertices of the boundary
//   loops, 0 elsewhere; closed shapes have none.
// - Vertex order: ring by ring (or grid row by row, u outer, v inner), so that the
//   same spec always gives the same numbering.
//
// Shapes (parameters with defaults; thesis figure in brackets)
//   cylinder       radius=1 height=1 segments=20 rings=11                 [5.2, 5.3, 5.7]
//                  rings at z = -h/2 .. h/2; in triangle mode every odd ring is turned
//                  by half a segment (near-isosceles triangles); 20x11 gives 220 vertices,
//                  400 triangles, 620 edges as in the thesis.
//   bulgy_cylinder radius=1 height=1 bulge=0.3 segments=20 rings=11      [5.4, 5.15]
//                  r(z) = radius (1 + bulge cos(pi z / h)); the end circles have r = radius exactly.
//   catenoid       a=0.84834 height=1 segments=20 rings=11
//                  r(z) = a cosh(z / a) (the default passes through the unit circles at z = +-1/2).
//   hyperboloid    radius=1 waist=0.7 height=1 segments=20 rings=11 stagger=0 [5.10]
//                  r(z)^2 = waist^2 + (radius^2 - waist^2) (2 z / h)^2; 0 < waist < radius.
//                  stagger=0 (default): rings aligned, each quad split along the diagonal
//                  from (ring i, j) to (ring i+1, j+1), so that the cylinder the developable
//                  class should reach is a developable polyhedron (flat rectangles);
//                  stagger=1: odd rings turned by half a segment like the cylinder, whose
//                  inscribed polyhedra are Schwarz-lantern-like and not developable
//                  (docs/surface-classes.md, developable).
//   cone           radius=1 top_radius=0.2 height=1 segments=20 rings=11 [5.14]
//                  frustum, r(z) linear from radius (z = -h/2) to top_radius (z = h/2).
//   tractricoid    a=1 u_min=0.5 u_max=2 segments=20 rings=11            [5.12]
//                  pseudosphere (K = -1/a^2): r = a sech u, z = a (u - tanh u) - z_mid,
//                  u in [u_min, u_max], 0 < u_min < u_max (the cusp u = 0 excluded);
//                  z_mid = (z(u_min) + z(u_max)) / 2 centres the band; rings are equally
//                  spaced in arc length of the tractrix (s = a ln cosh u).
//   helicoid       width=2 turns=0.5 pitch=1 nu=11 nv=19                 [5.5]
//                  x = u cos v, y = u sin v, z = pitch v / (2 pi), u in [-width/2, width/2]
//                  (nu samples), v in [-pi turns, pi turns] (nv samples); 11x19 gives the
//                  thesis's 209 vertices, 360 triangles, 568 edges. Every grid-border
//                  vertex is boundary.
//   disc           radius=1 rings=10 delaunay=0 jitter=0                 [5.8, 4.7]
//                  z = 0; a centre vertex and ring k = 1..rings at radius k radius/rings
//                  with 6k vertices (V = 1 + 3 rings (rings+1)); delaunay=0: rings zipped
//                  into triangles (6 rings^2 faces); delaunay=1: the same points (interior
//                  ones moved in the plane by a uniform random offset of at most
//                  jitter * spacing / 2, jitter in [0, 1), drawn from `seed`) triangulated
//                  by a 2D Delaunay triangulation. Boundary = ring `rings`.
//   sphere_cap     sphere_radius=1.5 cap_radius=0.8 rings=7              [5.13]
//                  the smaller cap of the sphere of radius sphere_radius whose boundary
//                  circle has radius cap_radius (<= sphere_radius), in the plane z = 0,
//                  bulging to +z (sphere centre at (0, 0, -sqrt(R^2 - c^2))); the radial
//                  disc pattern with ring k at polar angle k phi0 / rings, sin phi0 = c / R.
//   sphere         radius=1 subdivisions=3
//                  icosphere (icosahedron, each triangle split in 4 per subdivision,
//                  projected to the sphere); 2 + 10 4^s vertices, 20 4^s faces, closed.
//   torus          R=1 r=0.4 segments=40 rings=20
//                  ((R + r cos v) cos u, (R + r cos v) sin u, r sin v), u by `segments`,
//                  v by `rings`; 0 < r < R; closed.
//   saddle         size=1 n=21 a=1
//                  z = a (x^2 - y^2) on [-size/2, size/2]^2, n x n grid.
//   kink_buckle    width=1 length=2 n=16 angle_deg=30.6 buckle=0.1       [5.17, 5.18]
//                  A flat rectangle of material size length x width (material coordinates
//                  s in [-length/2, length/2], y in [-width/2, width/2]) folded along the
//                  straight crease s = 0 so that the normals of the two halves meet at
//                  angle_deg (each half tilted by beta = angle_deg/2 about the y axis,
//                  rising away from the crease):
//                      P(s, y) = (s cos beta, y, |s| sin beta),
//                  plus, on the half s > 0, a smooth bump along that half's unit normal
//                  N+ = (-sin beta, 0, cos beta):
//                      X(s, y) = P(s, y) + buckle * phi(rho / rho0) * N+,
//                      rho = |(s - length/4, y)|, rho0 = 0.4 min(length/2, width),
//                      phi(t) = (1 - t^2)^3 for t < 1, else 0 (C^2, compact support).
//                  `buckle` is the bump height in model units (default 0.1 = width/10);
//                  `n` is the number of grid cells across the width, each half has
//                  m = max(1, round(n length / (2 width))) cells along s, so the crease
//                  is the grid column s = 0 and every face lies on one side of it. The
//                  defaults give the thesis's 17 x 33 = 561 vertices, 1024 triangles,
//                  1584 edges. The grid border is boundary.
//   cone_sector    half_angle_deg=30 t_min=0.5 t_max=1.5 sector_deg=90 nt=11 nphi=11 flat=0
//                                                                         [5.11]
//                  a sector of the cone with apex at the origin opening towards +z and
//                  half opening angle psi: t (distance from the apex along the ruling) in
//                  [t_min, t_max] (t_min > 0: apex excluded), phi in +-sector_deg/2:
//                      C(t, phi) = (t sin psi cos phi, t sin psi sin phi, t cos psi);
//                  its planar development D(t, phi) = (t cos(phi sin psi), t sin(phi sin psi), 0);
//                  flat in [0, 1] blends the positions linearly, (1 - flat) C + flat D
//                  (flat = 1: the "flattened cone sector" of figure 5.11). 11x11 gives the
//                  thesis's 121 vertices, 200 triangles, 320 edges.
//
// Perturbation: only interior vertices move. "normal": along the unit analytic
// surface normal (the area-weighted mesh vertex normal where no analytic one is
// given: crease vertices of kink_buckle, blended cone sectors) by A * U[-1, 1);
// "random": by a vector uniform in the ball of radius A. Draws come from
// std::mt19937_64(seed) in vertex order, mapped to doubles by our own mapping, so the
// result is the same on every platform; perturb = 0 gives exactly the unperturbed mesh.
//
// Errors: kappa::InputError naming the bad shape / parameter / option and listing the
// valid ones.
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace kappa {

struct KAPPA_API GeneratedMesh {
  PolygonSoup soup;
  std::vector<unsigned char> boundary;  // per vertex, 1 on the boundary
  std::string description;              // one line: shape, parameters, counts, perturbation
};

struct KAPPA_API ShapeSpec {
  std::string shape;                      // see generator_shapes()
  std::map<std::string, double> params;   // by name; missing ones take the defaults
  bool quad = false;                      // quads instead of triangles (if supported)
  double perturb = 0.0;                   // amplitude A >= 0 for interior vertices (model units)
  std::string perturb_mode = "normal";    // "normal" or "random" (see above)
  std::uint64_t seed = 1;                 // seeds perturbation and disc jitter
};

struct KAPPA_API ShapeInfo {
  std::string name, summary;
  std::vector<std::pair<std::string, double>> params;  // name, default
  bool supports_quad;
};

// All shapes, in a fixed order (for `kappa gen --list` and error messages).
KAPPA_API const std::vector<ShapeInfo>& generator_shapes();

// Builds the mesh of `spec`. Throws InputError for an unknown shape, unknown
// parameter, non-finite or out-of-range value, non-integer count, quad where not
// supported, negative perturb or unknown perturb_mode.
KAPPA_API GeneratedMesh generate(const ShapeSpec& spec);

}  // namespace kappa
