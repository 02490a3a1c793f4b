#pragma once
// Test kit (kappa::testing): small meshes built in code for tests, and generated(), the
// shapes of `kappa gen`. The small meshes (each has interior vertices; together they cover
// triangles, quads, mixed degrees, boundary and closed surfaces) live in the framework's
// kappa/test_meshes.h, because `kappa plugins --check` runs its checks on them too.
#include <kappa/generate.h>
#include <kappa/mesh.h>
#include <kappa/test_meshes.h>

#include <cstdint>
#include <map>
#include <string>

namespace kappa::test {

using namespace kappa::test_meshes;

// A shape of kappa/generate.h (e.g. "sphere" {radius, subdivisions}, "cylinder" {radius,
// height, ...}, "disc"), parameters by name, the others at their defaults; `perturb` > 0
// displaces the interior vertices by up to that much (`perturb_mode` "normal": along the
// normal, "random": in any direction; kappa/generate.h) drawn from `seed`.
inline Mesh generated(const std::string& shape, const std::map<std::string, double>& params = {},
                      double perturb = 0.0, bool quad = false, const std::string& perturb_mode = "normal",
                      std::uint64_t seed = 1) {
  ShapeSpec spec;
  spec.shape = shape;
  spec.params = params;
  spec.perturb = perturb;
  spec.quad = quad;
  spec.perturb_mode = perturb_mode;
  spec.seed = seed;
  GeneratedMesh g = generate(spec);
  return Mesh::build(g.soup, g.description);
}

}  // namespace kappa::test
