#pragma once
// Test kit (kappa::testing): small meshes built in code for tests. Each has interior
// vertices, and they cover triangles, quads, mixed degrees, boundary and closed surfaces;
// generated() builds the shapes of `kappa gen` (disc, cylinder, sphere, ...).
#include <kappa/generate.h>
#include <kappa/mesh.h>

#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace kappa::test {

// Regular grid of (n+1) x (n+1) vertices on [-1,1]^2 with height z(x, y); quads or
// triangles (each quad split along alternating diagonals).
template <class Height>
PolygonSoup grid(int n, bool quads, Height z) {
  PolygonSoup s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = -1.0 + 2.0 * i / n, y = -1.0 + 2.0 * j / n;
      s.points.emplace_back(x, y, z(x, y));
    }
  auto id = [n](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (quads) {
        s.add_face({a, b, c, d});
      } else if ((i + j) % 2 == 0) {
        s.add_face({a, b, c});
        s.add_face({a, c, d});
      } else {
        s.add_face({a, b, d});
        s.add_face({b, c, d});
      }
    }
  return s;
}

inline PolygonSoup bump_triangles() {
  return grid(5, false, [](double x, double y) { return 0.3 * std::exp(-(x * x + y * y)) + 0.1 * x * y; });
}
inline PolygonSoup bump_quads() {
  return grid(4, true, [](double x, double y) { return 0.2 * (x * x - 0.5 * y * y); });
}

// Closed octahedron subdivided once and projected to the unit sphere (18 vertices).
inline PolygonSoup sphere_small() {
  PolygonSoup s;
  s.points = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  const int f[8][3] = {{0, 2, 4}, {2, 1, 4}, {1, 3, 4}, {3, 0, 4}, {2, 0, 5}, {1, 2, 5}, {3, 1, 5}, {0, 3, 5}};
  std::vector<std::pair<std::pair<int, int>, int>> mid;
  auto midpoint = [&](int a, int b) {
    const auto key = std::make_pair(std::min(a, b), std::max(a, b));
    for (const auto& [k, v] : mid)
      if (k == key) return v;
    s.points.push_back((s.points[a] + s.points[b]).normalized());
    mid.push_back({key, static_cast<int>(s.points.size()) - 1});
    return static_cast<int>(s.points.size()) - 1;
  };
  for (const auto& t : f) {
    const int ab = midpoint(t[0], t[1]), bc = midpoint(t[1], t[2]), ca = midpoint(t[2], t[0]);
    s.add_face({t[0], ab, ca});
    s.add_face({ab, t[1], bc});
    s.add_face({ca, bc, t[2]});
    s.add_face({ab, bc, ca});
  }
  return s;
}

// A patch mixing a pentagon, quads and triangles around interior vertices.
inline PolygonSoup mixed_patch() {
  const PolygonSoup s = grid(4, true, [](double x, double y) { return 0.15 * x * x + 0.05 * y; });
  PolygonSoup out;
  out.points = s.points;
  for (int f = 0; f < s.num_faces(); ++f) {
    const std::vector<int> v(s.face_vertices.begin() + s.face_offsets[f],
                             s.face_vertices.begin() + s.face_offsets[f + 1]);
    if (f == 2) {
      // Face 2 is in the first row: its edge v0-v1 is on the boundary, so a vertex
      // inserted there makes it a pentagon without touching a neighbour.
      out.points.push_back(0.5 * (s.points[v[0]] + s.points[v[1]]) + Vec3(0, -0.05, 0.02));
      const int m = static_cast<int>(out.points.size()) - 1;
      out.add_face({v[0], m, v[1], v[2], v[3]});
    } else if (f % 3 == 1) {
      out.add_face({v[0], v[1], v[2]});
      out.add_face({v[0], v[2], v[3]});
    } else {
      out.add_face(std::span<const int>(v));
    }
  }
  return out;
}

// A shape of kappa/generate.h (e.g. "sphere" {radius, subdivisions}, "cylinder" {radius,
// height, ...}, "disc"), parameters by name, the others at their defaults; `perturb` > 0
// displaces the interior vertices along the normal by up to that much (seed 1).
inline Mesh generated(const std::string& shape, const std::map<std::string, double>& params = {},
                      double perturb = 0.0, bool quad = false) {
  ShapeSpec spec;
  spec.shape = shape;
  spec.params = params;
  spec.perturb = perturb;
  spec.quad = quad;
  GeneratedMesh g = generate(spec);
  return Mesh::build(g.soup, g.description);
}

struct NamedMesh {
  std::string name;
  PolygonSoup soup;
};

inline std::vector<NamedMesh> small_meshes() {
  return {{"bump_triangles", bump_triangles()},
          {"bump_quads", bump_quads()},
          {"sphere_small", sphere_small()},
          {"mixed_patch", mixed_patch()}};
}

}  // namespace kappa::test
