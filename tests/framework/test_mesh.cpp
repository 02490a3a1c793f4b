// Mesh::build: connectivity invariants on hand-made meshes, ring order, boundary
// loops, Euler characteristic, and every validation error on a hand-made bad soup.
#include <kappa/error.h>
#include <kappa/mesh.h>

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include "mesh_topology.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <set>
#include <string>
#include <vector>

using kappa::Mesh;
using kappa::PolygonSoup;
using kappa::Vec3;

namespace {

using kappa::test::euler_characteristic;

// Every halfedge invariant the header promises, checked exhaustively.
void check_invariants(const Mesh& m) {
  const int nh = m.num_halfedges();
  REQUIRE(nh % 2 == 0);
  int boundary_halfedges = 0;
  for (int h = 0; h < nh; ++h) {
    CHECK(Mesh::twin(Mesh::twin(h)) == h);
    CHECK(Mesh::edge(h) == Mesh::edge(Mesh::twin(h)));
    CHECK(m.next(m.prev(h)) == h);
    CHECK(m.prev(m.next(h)) == h);
    CHECK(m.face(m.next(h)) == m.face(h));
    // h ^ 1 really is the opposite halfedge: the halfedge before h ends where h starts.
    CHECK(m.to(m.prev(h)) == m.from(h));
    CHECK(m.from(m.next(h)) == m.to(h));
    CHECK(m.from(h) != m.to(h));
    CHECK(!(m.is_boundary_halfedge(h) && m.is_boundary_halfedge(Mesh::twin(h))));
    if (m.is_boundary_halfedge(h)) ++boundary_halfedges;
  }
  int corners = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fv = m.face_vertices(f);
    int h = m.face_halfedge(f);
    CHECK(m.from(h) == fv[0]);
    CHECK(m.to(h) == fv[1]);
    for (size_t i = 0; i < fv.size(); ++i) {
      CHECK(m.face(h) == f);
      CHECK(m.from(h) == fv[i]);
      h = m.next(h);
    }
    CHECK(h == m.face_halfedge(f));  // the walk closes after degree steps
    corners += m.face_degree(f);
  }
  CHECK(corners + boundary_halfedges == nh);

  int valence_sum = 0, interior = 0;
  for (int v = 0; v < m.num_vertices(); ++v) {
    const auto nb = m.vertex_neighbors(v);
    const auto out = m.vertex_out_halfedges(v);
    const auto faces = m.vertex_faces(v);
    REQUIRE(nb.size() == out.size());
    valence_sum += m.valence(v);
    if (m.is_isolated_vertex(v)) {
      CHECK(nb.empty());
      CHECK(faces.empty());
      CHECK(!m.is_boundary_vertex(v));
      continue;
    }
    std::vector<int> expected_faces;
    for (size_t i = 0; i < out.size(); ++i) {
      CHECK(m.from(out[i]) == v);
      CHECK(m.to(out[i]) == nb[i]);
      // Rotational order: the next outgoing halfedge is twin(prev(h)).
      CHECK(out[(i + 1) % out.size()] == Mesh::twin(m.prev(out[i])));
      if (m.face(out[i]) >= 0) expected_faces.push_back(m.face(out[i]));
    }
    CHECK(std::vector<int>(faces.begin(), faces.end()) == expected_faces);
    if (m.is_boundary_vertex(v)) {
      // From one boundary neighbour to the other; the gap is the last halfedge.
      CHECK(m.is_boundary_halfedge(out.back()));
      CHECK(m.is_boundary_halfedge(Mesh::twin(out.front())));
      CHECK(faces.size() == nb.size() - 1);
      for (size_t i = 0; i + 1 < out.size(); ++i) CHECK(!m.is_boundary_halfedge(out[i]));
    } else {
      ++interior;
      CHECK(faces.size() == nb.size());
      for (int h : out) CHECK(!m.is_boundary_halfedge(h));
    }
  }
  CHECK(valence_sum == nh);
  CHECK(interior == m.num_interior_vertices());

  int loop_edges = 0;
  for (const auto& loop : m.boundary_loops()) {
    REQUIRE(loop.size() >= 3);
    for (size_t i = 0; i < loop.size(); ++i) {
      const int a = loop[i], b = loop[(i + 1) % loop.size()];
      CHECK(m.is_boundary_vertex(a));
      bool found = false;
      for (int h : m.vertex_out_halfedges(a)) found |= m.to(h) == b && m.is_boundary_halfedge(h);
      CHECK(found);
    }
    loop_edges += static_cast<int>(loop.size());
  }
  CHECK(loop_edges == boundary_halfedges);
}

// Rotates `ring` so that it starts at `first` (for comparing cyclic orders).
std::vector<int> rotated(std::span<const int> ring, int first) {
  std::vector<int> r(ring.begin(), ring.end());
  auto it = std::find(r.begin(), r.end(), first);
  REQUIRE(it != r.end());
  std::rotate(r.begin(), it, r.end());
  return r;
}

// An n x m grid of quads in the plane z = 0, counter-clockwise seen from +z;
// vertex (i, j) has index j * (n + 1) + i.
PolygonSoup grid(int n, int m) {
  PolygonSoup s;
  for (int j = 0; j <= m; ++j)
    for (int i = 0; i <= n; ++i) s.points.emplace_back(i, j, 0.1 * i * j);
  auto id = [&](int i, int j) { return j * (n + 1) + i; };
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < n; ++i) s.add_face({id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
  return s;
}

PolygonSoup tetrahedron() {
  PolygonSoup s;
  s.points = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
  s.add_face({0, 1, 2});
  s.add_face({0, 3, 1});
  s.add_face({0, 2, 3});
  s.add_face({1, 3, 2});
  return s;
}

std::string build_error(PolygonSoup s, const std::string& source = "bad.off") {
  try {
    Mesh::build(std::move(s), source);
  } catch (const kappa::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST_CASE("a single quad") {
  PolygonSoup s;
  s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  s.add_face({0, 1, 2, 3});
  const Mesh m = Mesh::build(s);
  check_invariants(m);
  CHECK(m.num_vertices() == 4);
  CHECK(m.num_faces() == 1);
  CHECK(m.num_edges() == 4);
  CHECK(m.num_halfedges() == 8);
  CHECK(m.min_face_degree() == 4);
  CHECK(m.max_face_degree() == 4);
  CHECK(m.num_interior_vertices() == 0);
  REQUIRE(m.boundary_loops().size() == 1);
  CHECK(m.boundary_loops()[0].size() == 4);
  // The boundary runs against the face's winding.
  CHECK(rotated(m.boundary_loops()[0], 0) == std::vector<int>{0, 3, 2, 1});
  CHECK(euler_characteristic(m) == 1);
  for (int v = 0; v < 4; ++v) {
    CHECK(m.is_boundary_vertex(v));
    CHECK(m.valence(v) == 2);
    CHECK(m.vertex_faces(v).size() == 1);
  }
  // Ring of 0 from one boundary neighbour to the other, counter-clockwise: 1 then 3.
  CHECK(std::vector<int>(m.vertex_neighbors(0).begin(), m.vertex_neighbors(0).end()) ==
        std::vector<int>{1, 3});
  // The soup comes back as given.
  const PolygonSoup back = m.soup();
  CHECK(back.face_vertices == s.face_vertices);
  CHECK(back.face_offsets == s.face_offsets);
  CHECK(back.points == s.points);
}

TEST_CASE("two triangles") {
  PolygonSoup s;
  s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  s.add_face({0, 1, 2});
  s.add_face(std::vector<int>{0, 2, 3});
  const Mesh m = Mesh::build(s);
  check_invariants(m);
  CHECK(m.num_edges() == 5);
  CHECK(euler_characteristic(m) == 1);
  CHECK(m.boundary_loops().size() == 1);
  CHECK(m.boundary_loops()[0].size() == 4);
  int interior_edges = 0;
  for (int e = 0; e < m.num_edges(); ++e) interior_edges += !m.is_boundary_edge(e);
  CHECK(interior_edges == 1);
  // Vertex 0: neighbours 1, 2, 3 counter-clockwise, faces 0 then 1 between them.
  CHECK(std::vector<int>(m.vertex_neighbors(0).begin(), m.vertex_neighbors(0).end()) ==
        std::vector<int>{1, 2, 3});
  CHECK(std::vector<int>(m.vertex_faces(0).begin(), m.vertex_faces(0).end()) ==
        std::vector<int>{0, 1});
  CHECK(m.valence(1) == 2);
}

TEST_CASE("a tetrahedron is closed with chi = 2") {
  const Mesh m = Mesh::build(tetrahedron());
  check_invariants(m);
  CHECK(m.num_edges() == 6);
  CHECK(euler_characteristic(m) == 2);
  CHECK(m.boundary_loops().empty());
  CHECK(m.num_interior_vertices() == 4);
  for (int v = 0; v < 4; ++v) {
    CHECK(m.valence(v) == 3);
    CHECK(m.vertex_faces(v).size() == 3);
    CHECK(!m.is_boundary_vertex(v));
  }
  for (int e = 0; e < m.num_edges(); ++e) CHECK(!m.is_boundary_edge(e));
  // Around vertex 0 the faces (0,1,2), (0,3,1), (0,2,3) turn 1 -> 2 -> 3.
  CHECK(rotated(m.vertex_neighbors(0), 1) == std::vector<int>{1, 2, 3});
}

TEST_CASE("a 3 x 3 grid of quads: rings, boundary ring order, boundary loop") {
  const Mesh m = Mesh::build(grid(3, 3));
  check_invariants(m);
  CHECK(m.num_vertices() == 16);
  CHECK(m.num_faces() == 9);
  CHECK(m.num_edges() == 24);
  CHECK(euler_characteristic(m) == 1);
  CHECK(m.num_interior_vertices() == 4);
  REQUIRE(m.boundary_loops().size() == 1);
  CHECK(m.boundary_loops()[0].size() == 12);
  // Interior vertex (1,1) = 5: right 6, up 9, left 4, down 1, counter-clockwise.
  CHECK(!m.is_boundary_vertex(5));
  CHECK(rotated(m.vertex_neighbors(5), 6) == std::vector<int>{6, 9, 4, 1});
  CHECK(rotated(m.vertex_faces(5), 1) == std::vector<int>{1, 4, 3, 0});
  // Boundary vertex (1,0) = 1: from boundary neighbour 2 over 5 to boundary neighbour 0.
  CHECK(m.is_boundary_vertex(1));
  CHECK(std::vector<int>(m.vertex_neighbors(1).begin(), m.vertex_neighbors(1).end()) ==
        std::vector<int>{2, 5, 0});
  CHECK(std::vector<int>(m.vertex_faces(1).begin(), m.vertex_faces(1).end()) ==
        std::vector<int>{1, 0});
  // Corner 0: neighbours 1 then 4, one face.
  CHECK(std::vector<int>(m.vertex_neighbors(0).begin(), m.vertex_neighbors(0).end()) ==
        std::vector<int>{1, 4});
  // The boundary loop follows boundary halfedges: 0 -> 4 -> 8 -> 12 -> 13 ...
  CHECK(rotated(m.boundary_loops()[0], 0) ==
        std::vector<int>{0, 4, 8, 12, 13, 14, 15, 11, 7, 3, 2, 1});
  // Face halfedge runs from the face's first to its second vertex.
  CHECK(m.from(m.face_halfedge(4)) == 5);
  CHECK(m.to(m.face_halfedge(4)) == 6);
}

TEST_CASE("a grid with a hole has two boundary loops, chi = 0") {
  PolygonSoup s = grid(3, 3);
  PolygonSoup holed;
  holed.points = s.points;
  for (int f = 0; f < s.num_faces(); ++f)
    if (f != 4)
      holed.add_face(std::span<const int>(s.face_vertices.data() + s.face_offsets[f], 4));
  const Mesh m = Mesh::build(holed);
  check_invariants(m);
  CHECK(euler_characteristic(m) == 0);
  REQUIRE(m.boundary_loops().size() == 2);
  std::multiset<size_t> sizes{m.boundary_loops()[0].size(), m.boundary_loops()[1].size()};
  CHECK(sizes == std::multiset<size_t>{4, 12});
  CHECK(m.num_interior_vertices() == 0);
}

TEST_CASE("a mixed triangle / quad / pentagon mesh") {
  PolygonSoup s;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * std::numbers::pi * i / 5;
    s.points.emplace_back(std::cos(a), std::sin(a), 0);
  }
  // A quad outside edge 1-2 and a triangle outside edge 3-4.
  const Vec3 out12 = 1.6 * (s.points[1] + s.points[2]) / 2;
  s.points.push_back(s.points[1] + out12 * 0.5);
  s.points.push_back(s.points[2] + out12 * 0.5);
  s.points.push_back(1.8 * (s.points[3] + s.points[4]) / 2);
  s.add_face({0, 1, 2, 3, 4});
  s.add_face({2, 1, 5, 6});
  s.add_face({4, 3, 7});
  const Mesh m = Mesh::build(s);
  check_invariants(m);
  CHECK(m.num_vertices() == 8);
  CHECK(m.num_edges() == 10);
  CHECK(euler_characteristic(m) == 1);
  CHECK(m.min_face_degree() == 3);
  CHECK(m.max_face_degree() == 5);
  CHECK(m.face_degree(0) == 5);
  CHECK(m.face_degree(1) == 4);
  CHECK(m.face_degree(2) == 3);
  REQUIRE(m.boundary_loops().size() == 1);
  CHECK(m.boundary_loops()[0].size() == 8);
  // Vertex 1 (counter-clockwise): boundary neighbour 5, then 2 between the quad and the
  // pentagon, then boundary neighbour 0.
  CHECK(std::vector<int>(m.vertex_neighbors(1).begin(), m.vertex_neighbors(1).end()) ==
        std::vector<int>{5, 2, 0});
  CHECK(std::vector<int>(m.vertex_faces(1).begin(), m.vertex_faces(1).end()) ==
        std::vector<int>{1, 0});
  CHECK(std::vector<int>(m.vertex_faces(7).begin(), m.vertex_faces(7).end()) ==
        std::vector<int>{2});
}

TEST_CASE("unreferenced vertices are kept, flagged isolated and reported once") {
  PolygonSoup s = tetrahedron();
  s.points.push_back({5, 5, 5});
  std::vector<std::string> warnings;
  const Mesh m = Mesh::build(s, "tet.off", &warnings);
  check_invariants(m);
  CHECK(m.num_vertices() == 5);
  CHECK(m.is_isolated_vertex(4));
  CHECK(!m.is_isolated_vertex(0));
  CHECK(m.valence(4) == 0);
  CHECK(m.num_interior_vertices() == 4);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0] == "tet.off: 1 vertex is referenced by no face (4); it is kept in place and "
                       "not optimised");

  PolygonSoup s2;
  s2.points = {{0, 0, 0}, {1, 0, 0}, {9, 9, 9}, {8, 8, 8}, {0, 1, 0}, {7, 7, 7}};
  s2.add_face({0, 1, 4});
  warnings.clear();
  const Mesh m2 = Mesh::build(s2, "s2", &warnings);
  check_invariants(m2);
  REQUIRE(warnings.size() == 1);
  CHECK(warnings[0] == "s2: 3 vertices are referenced by no face (first: 2); they are kept in "
                       "place and not optimised");
  CHECK(m2.position(5) == Vec3(7, 7, 7));  // numbering unchanged
}

TEST_CASE("validation names the element at fault") {
  auto square = [] {
    PolygonSoup s;
    s.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
    return s;
  };
  SUBCASE("non-finite coordinate") {
    PolygonSoup s = square();
    s.points[2].y() = std::numeric_limits<double>::quiet_NaN();
    s.add_face({0, 1, 7});  // also out of range: the coordinate is reported first
    CHECK(build_error(s).starts_with("bad.off: vertex 2 has a non-finite coordinate"));
    s.points[2].y() = 1;
    s.points[3].z() = -std::numeric_limits<double>::infinity();
    CHECK(build_error(s).starts_with("bad.off: vertex 3 has a non-finite coordinate"));
  }
  SUBCASE("index out of range") {
    PolygonSoup s = square();
    s.add_face({0, 1, 2});
    s.add_face({0, 2, 4});
    CHECK(build_error(s) == "bad.off: face 1 refers to vertex 4, but there are 4 vertices "
                            "(indices are 0-based)");
    s.face_vertices.back() = -1;
    CHECK(build_error(s).find("face 1 refers to vertex -1") != std::string::npos);
  }
  SUBCASE("fewer than 3 vertices") {
    PolygonSoup s = square();
    s.add_face({0, 1, 2});
    s.add_face({2, 3});
    CHECK(build_error(s) == "bad.off: face 1 has 2 vertices; a face needs at least 3");
  }
  SUBCASE("repeated vertex") {
    PolygonSoup s = square();
    s.add_face({0, 1, 2, 1});
    CHECK(build_error(s) == "bad.off: face 0 lists vertex 1 more than once");
  }
  SUBCASE("non-manifold edge") {
    PolygonSoup s = square();
    s.points.push_back({0.5, 0.5, 1});
    s.add_face({0, 1, 2});
    s.add_face({1, 0, 3});
    s.add_face({0, 1, 4});
    const std::string e = build_error(s);
    CHECK(e.find("non-manifold edge between vertices 0 and 1") != std::string::npos);
    CHECK(e.find("3 faces (0, 1, 2)") != std::string::npos);
  }
  SUBCASE("inconsistent orientation") {
    PolygonSoup s = square();
    s.add_face({0, 1, 2});
    s.add_face({0, 2, 3});
    s.add_face({1, 2, 3});  // runs 1 -> 2 like face 0 (and 2 -> 3 like face 1)
    const std::string e = build_error(s);
    CHECK(e.find("inconsistent orientation: faces 0 and 2 both run along the edge from vertex 1 "
                 "to vertex 2") != std::string::npos);
  }
  SUBCASE("non-manifold vertex: two open fans") {
    PolygonSoup s;
    s.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
    s.add_face({0, 1, 2});
    s.add_face({0, 3, 4});  // a bow tie: the faces meet only at vertex 0
    const std::string e = build_error(s);
    CHECK(e == "bad.off: non-manifold vertex 0: its 2 faces form 2 separate fans (e.g. faces 0 "
               "and 1 meet only at this vertex)");
  }
  SUBCASE("non-manifold vertex: two closed fans") {
    PolygonSoup s = tetrahedron();
    // A translated copy whose vertex 0 is vertex 3 of the first: copy vertices 1, 2, 3
    // become 4, 5, 6. The two closed fans meet only at vertex 3.
    const Vec3 d = s.points[3] - s.points[0];
    for (int i : {1, 2, 3}) s.points.push_back(s.points[i] + d);
    s.add_face({3, 4, 5});
    s.add_face({3, 6, 4});
    s.add_face({3, 5, 6});
    s.add_face({4, 6, 5});
    const std::string e = build_error(s);
    CHECK(e.find("non-manifold vertex 3") != std::string::npos);
    CHECK(e.find("2 separate fans") != std::string::npos);
  }
  SUBCASE("zero-area face") {
    PolygonSoup s = square();
    s.points.push_back({2, 0, 0});
    s.add_face({0, 1, 2, 3});
    s.add_face({1, 4, 2});
    s.points[4] = {1 + 2e-8, 0.5, 0};  // nearly collinear: area 1e-8 > 1e-14 * diag^2
    CHECK(build_error(s) == "(no error)");
    s.points[4] = {1, 0.5, 0};  // on the edge 1-2: zero area
    CHECK(build_error(s).starts_with("bad.off: face 1 has zero area"));
  }
}

TEST_CASE("an empty soup builds an empty mesh; points alone are isolated") {
  const Mesh empty = Mesh::build(PolygonSoup{});
  CHECK(empty.num_vertices() == 0);
  CHECK(empty.num_faces() == 0);
  CHECK(empty.num_halfedges() == 0);
  CHECK(empty.min_face_degree() == 0);
  PolygonSoup points;
  points.points = {{0, 0, 0}, {1, 2, 3}};
  std::vector<std::string> warnings;
  const Mesh m = Mesh::build(points, "pts", &warnings);
  CHECK(m.is_isolated_vertex(0));
  CHECK(m.is_isolated_vertex(1));
  CHECK(m.num_interior_vertices() == 0);
  CHECK(warnings.size() == 1);
}
