// Face normals/areas (Newell), barycentric vertex areas, vertex normals, edge length
// and bounding box on a unit cube, a regular icosahedron and a non-planar quad.
#include <kappa/geometry.h>
#include <kappa/mesh.h>

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include <cmath>
#include <numbers>

using kappa::GeometryCache;
using kappa::Mesh;
using kappa::PolygonSoup;
using kappa::Vec3;

namespace {

// Unit cube [0,1]^3 with outward, counter-clockwise quads.
Mesh unit_cube() {
  PolygonSoup s;
  for (int i = 0; i < 8; ++i) s.points.emplace_back(i & 1, (i >> 1) & 1, (i >> 2) & 1);
  s.add_face({0, 2, 3, 1});  // z = 0, normal -z
  s.add_face({4, 5, 7, 6});  // z = 1, +z
  s.add_face({0, 1, 5, 4});  // y = 0, -y
  s.add_face({2, 6, 7, 3});  // y = 1, +y
  s.add_face({0, 4, 6, 2});  // x = 0, -x
  s.add_face({1, 3, 7, 5});  // x = 1, +x
  return Mesh::build(s);
}

// Regular icosahedron with vertices (0, +-1, +-phi) and cyclic permutations: edge 2.
Mesh icosahedron() {
  const double p = std::numbers::phi;
  PolygonSoup s;
  for (int a : {-1, 1})
    for (int b : {-1, 1}) {
      s.points.emplace_back(0, a, b * p);
      s.points.emplace_back(a, b * p, 0);
      s.points.emplace_back(b * p, 0, a);
    }
  // The 20 faces: triples of mutually adjacent vertices (distance 2), oriented outward.
  const int n = static_cast<int>(s.points.size());
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      for (int k = j + 1; k < n; ++k) {
        auto adj = [&](int a, int b) { return std::abs((s.points[a] - s.points[b]).norm() - 2) < 1e-9; };
        if (!adj(i, j) || !adj(j, k) || !adj(i, k)) continue;
        const Vec3 nrm = (s.points[j] - s.points[i]).cross(s.points[k] - s.points[i]);
        if (nrm.dot(s.points[i]) > 0) s.add_face({i, j, k});
        else s.add_face({i, k, j});
      }
  return Mesh::build(s);
}

}  // namespace

TEST_CASE("Newell vector of a non-planar quad, translation invariant") {
  PolygonSoup s;
  s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 1}, {0, 1, 0}};
  s.add_face({0, 1, 2, 3});
  Mesh m = Mesh::build(s);
  Vec3 n = kappa::face_vector_area2(m, m.positions().data(), 0);
  // (p1-p0)x(p2-p0) + (p2-p0)x(p3-p0) = (0,-1,1) + (-1,0,1).
  CHECK((n - Vec3(-1, -1, 2)).norm() < 1e-15);
  for (Vec3& p : m.positions()) p += Vec3(1e3, -2e3, 5e2);
  n = kappa::face_vector_area2(m, m.positions().data(), 0);
  CHECK((n - Vec3(-1, -1, 2)).norm() < 1e-9);
  // Newell's own sum over p_i x p_{i+1} gives the same vector.
  Vec3 direct = Vec3::Zero();
  for (int i = 0; i < 4; ++i) direct += m.position(i).cross(m.position((i + 1) % 4));
  CHECK((n - direct).norm() < 1e-6);
}

TEST_CASE("GeometryCache on a unit cube") {
  const Mesh m = unit_cube();
  GeometryCache g;
  g.update(m, m.positions().data());
  REQUIRE(g.face_area.size() == 6);
  REQUIRE(g.vertex_area.size() == 8);
  const Vec3 expected_normals[6] = {{0, 0, -1}, {0, 0, 1}, {0, -1, 0}, {0, 1, 0}, {-1, 0, 0}, {1, 0, 0}};
  for (int f = 0; f < 6; ++f) {
    CHECK(g.face_area[f] == doctest::Approx(1.0).epsilon(1e-14));
    CHECK((g.face_normal[f] - expected_normals[f]).norm() < 1e-14);
  }
  double total = 0;
  for (int v = 0; v < 8; ++v) {
    // Three quads of area 1, each sharing a quarter.
    CHECK(g.vertex_area[v] == doctest::Approx(0.75).epsilon(1e-14));
    const Vec3 outward = (m.position(v) - Vec3(0.5, 0.5, 0.5)).normalized();
    CHECK((g.vertex_normal[v] - outward).norm() < 1e-14);
    total += g.vertex_area[v];
  }
  CHECK(total == doctest::Approx(6.0));
  CHECK(kappa::mean_edge_length(m, m.positions().data()) == doctest::Approx(1.0));
  CHECK(kappa::bounding_box_diagonal(m.positions()) == doctest::Approx(std::sqrt(3.0)));
}

TEST_CASE("GeometryCache on a regular icosahedron") {
  const Mesh m = icosahedron();
  REQUIRE(m.num_faces() == 20);
  REQUIRE(m.num_edges() == 30);
  GeometryCache g;
  g.update(m, m.positions().data());
  const double face_area = std::sqrt(3.0) / 4 * 4;  // edge 2
  for (int f = 0; f < 20; ++f) {
    CHECK(g.face_area[f] == doctest::Approx(face_area).epsilon(1e-12));
    // The unit normal points to the face centroid.
    Vec3 c = Vec3::Zero();
    for (int v : m.face_vertices(f)) c += m.position(v) / 3;
    CHECK((g.face_normal[f] - c.normalized()).norm() < 1e-12);
  }
  for (int v = 0; v < 12; ++v) {
    CHECK(g.vertex_area[v] == doctest::Approx(5 * face_area / 3).epsilon(1e-12));
    CHECK((g.vertex_normal[v] - m.position(v).normalized()).norm() < 1e-12);
  }
  CHECK(kappa::mean_edge_length(m, m.positions().data()) == doctest::Approx(2.0).epsilon(1e-14));
  CHECK(kappa::bounding_box_diagonal(m.positions()) ==
        doctest::Approx(2 * std::numbers::phi * std::sqrt(3.0)).epsilon(1e-14));
}

TEST_CASE("GeometryCache refreshes in place and leaves isolated vertices at zero") {
  PolygonSoup s;
  s.points = {{0, 0, 0}, {2, 0, 0}, {0, 2, 0}, {5, 5, 5}};
  s.add_face({0, 1, 2});
  const Mesh m = Mesh::build(s);
  GeometryCache g;
  g.update(m, m.positions().data());
  CHECK(g.face_area[0] == doctest::Approx(2.0));
  CHECK(g.vertex_area[0] == doctest::Approx(2.0 / 3));
  CHECK(g.vertex_area[3] == 0.0);
  CHECK(g.vertex_normal[3] == Vec3::Zero());
  CHECK((g.vertex_normal[1] - Vec3(0, 0, 1)).norm() < 1e-15);
  const double* area_data = g.face_area.data();
  const Vec3* normal_data = g.vertex_normal.data();
  // Scale by 3 in x and y: area 9 times larger; same buffers reused.
  std::vector<Vec3> moved = m.positions();
  for (Vec3& p : moved) p = Vec3(3 * p.x(), 3 * p.y(), p.z());
  g.update(m, moved.data());
  CHECK(g.face_area.data() == area_data);
  CHECK(g.vertex_normal.data() == normal_data);
  CHECK(g.face_area[0] == doctest::Approx(18.0));
  CHECK(g.vertex_area[2] == doctest::Approx(6.0));
  // Flipped winding flips the normal.
  std::swap(moved[1], moved[2]);
  g.update(m, moved.data());
  CHECK((g.face_normal[0] - Vec3(0, 0, -1)).norm() < 1e-15);
}

TEST_CASE("bounding box of no points is zero") {
  CHECK(kappa::bounding_box_diagonal({}) == 0.0);
}

TEST_CASE("quad_polylines: the rows and columns of a grid; disjoint chains of neighbours on any net") {
  // A 6 x 5 grid of vertices (5 x 4 quads).
  const int nx = 6, ny = 5;
  PolygonSoup s;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) s.points.emplace_back(i, j, 0.1 * i * j);
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) s.add_face({j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i});
  const Mesh grid = Mesh::build(s);
  const auto families = kappa::quad_polylines(grid);
  // The four corners (valence 2) end the boundary rows and columns; every vertex lies on
  // one row and one column, and a row and a column are never in the same family.
  std::array<int, 2> rows{0, 0}, columns{0, 0};
  for (int f = 0; f < 2; ++f)
    for (const auto& chain : families[f]) {
      const bool row = chain[0] / nx == chain[1] / nx;
      for (size_t k = 1; k < chain.size(); ++k) {
        if (row) {
          CHECK(chain[k] / nx == chain[0] / nx);
          CHECK(std::abs(chain[k] - chain[k - 1]) == 1);
        } else {
          CHECK(std::abs(chain[k] - chain[k - 1]) == nx);
        }
      }
      (row ? rows : columns)[f] += 1;
      CHECK(chain.size() == static_cast<size_t>(row ? nx : ny));
    }
  CHECK(rows[0] + rows[1] == ny);
  CHECK(columns[0] + columns[1] == nx);
  CHECK(((rows[0] == ny && columns[1] == nx) || (rows[1] == ny && columns[0] == nx)));

  // A net with an irregular vertex: the quad cube (valence 3 everywhere, no regular
  // vertex) gives only single edges, so no chain of 2 vertices is lost and none repeats.
  const Mesh cube = unit_cube();
  const auto cf = kappa::quad_polylines(cube);
  for (int f = 0; f < 2; ++f) {
    std::vector<int> seen(cube.num_vertices(), 0);
    for (const auto& chain : cf[f]) {
      CHECK(chain.size() == 2);
      for (int v : chain) CHECK(++seen[v] == 1);
    }
  }
}

TEST_CASE("median: the middle value, the mean of the middle two for an even count, NaN for none") {
  CHECK(kappa::median({3.0, 1.0, 2.0}) == 2.0);
  CHECK(kappa::median({4.0, 1.0, 3.0, 2.0}) == 2.5);
  CHECK(kappa::median({7.0}) == 7.0);
  CHECK(std::isnan(kappa::median({})));
}
