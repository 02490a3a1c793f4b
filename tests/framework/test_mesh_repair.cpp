// repair_polygon_soup: every defect it repairs, on hand-made soups that Mesh::build
// refuses before and accepts after; what it cannot repair it leaves for Mesh::build to
// report; read_mesh with ReadOptions::repair carries attributes to split vertices.
#include <kappa/error.h>
#include <kappa/mesh.h>
#include <kappa/mesh_io.h>
#include <kappa/mesh_repair.h>

#include <doctest/doctest.h>

#include "mesh_files.h"
#include "mesh_topology.h"

#include <string>
#include <vector>

using kappa::Mesh;
using kappa::PolygonSoup;
using kappa::RepairReport;
using kappa::Vec3;

namespace {

// A 3 x 3 grid of vertices (2 x 2 squares, 8 triangles), consistently oriented.
PolygonSoup repair_grid() {
  PolygonSoup s;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) s.points.emplace_back(i, j, 0.1 * i * j);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int a = 3 * j + i, b = a + 1, c = a + 4, d = a + 3;
      s.add_face({a, b, c});
      s.add_face({a, c, d});
    }
  return s;
}

std::string soup_build_error(const PolygonSoup& s) {
  try {
    Mesh::build(s, "soup");
  } catch (const kappa::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

PolygonSoup repaired_soup(const PolygonSoup& s, RepairReport& r) {
  PolygonSoup out = kappa::repair_polygon_soup(s, &r);
  CHECK(soup_build_error(out) == "(no error)");
  return out;
}

}  // namespace

TEST_CASE("repair: a clean mesh is unchanged") {
  const PolygonSoup s = repair_grid();
  RepairReport r;
  const PolygonSoup out = kappa::repair_polygon_soup(s, &r);
  CHECK_FALSE(r.changed());
  CHECK(r.summary() == "nothing to repair");
  CHECK(out.face_vertices == s.face_vertices);
  CHECK(out.face_offsets == s.face_offsets);
  CHECK(out.points.size() == s.points.size());
}

TEST_CASE("repair: zero-area, degenerate and duplicate faces are dropped") {
  RepairReport r;
  PolygonSoup s;
  s = repair_grid();
  s.points.emplace_back(0.5, 0, 0);
  s.add_face({0, 9, 1});
  s.add_face({4, 5, 5});
  s.add_face({0, 1, 4});  // face 0 again
  s.add_face({4, 0, 1});  // face 0 again, rotated
  CHECK(soup_build_error(s).find("soup:") == 0);
  const PolygonSoup out = repaired_soup(s, r);
  CHECK(r.dropped_zero_area == 1);
  CHECK(r.dropped_degenerate == 1);
  CHECK(r.dropped_duplicate == 2);
  CHECK(out.num_faces() == 8);
  CHECK(out.points.size() == 10);  // vertex 9 stays (isolated): numbering unchanged
  CHECK(r.summary() == "dropped 1 degenerate face, 1 zero-area face, 2 duplicate faces");
}

TEST_CASE("repair: a vertex repeated in a row is one corner") {
  PolygonSoup s = repair_grid();
  s.face_vertices.clear();
  s.face_offsets = {0};
  s.add_face({0, 1, 1, 4});  // "a b b c": the triangle 0 1 4
  s.add_face({0, 4, 3, 0});  // closing repeat: the triangle 0 4 3
  RepairReport r;
  const PolygonSoup out = repaired_soup(s, r);
  CHECK_FALSE(r.changed());  // nothing dropped: the corners were merged
  CHECK(out.num_faces() == 2);
  CHECK(out.face_vertices == std::vector<int>{0, 1, 4, 0, 4, 3});
}

TEST_CASE("repair: the faces beyond two at an edge are dropped") {
  PolygonSoup s = repair_grid();
  s.points.emplace_back(0.5, 0.5, 1.0);  // vertex 9: a fin on the edge 0-4
  s.add_face({0, 4, 9});
  CHECK(soup_build_error(s).find("non-manifold edge between vertices 0 and 4") != std::string::npos);
  RepairReport r;
  const PolygonSoup out = repaired_soup(s, r);
  CHECK(r.dropped_nonmanifold == 1);
  CHECK(out.num_faces() == 8);
}

TEST_CASE("repair: faces are reversed to a consistent orientation, the first face of each part kept") {
  PolygonSoup s = repair_grid();
  std::reverse(s.face_vertices.begin() + 6, s.face_vertices.begin() + 9);  // face 2
  std::reverse(s.face_vertices.begin() + 21, s.face_vertices.begin() + 24);  // face 7
  CHECK(soup_build_error(s).find("inconsistent orientation") != std::string::npos);
  RepairReport r;
  const PolygonSoup out = repaired_soup(s, r);
  CHECK(r.flipped == 2);
  CHECK(out.face_vertices == repair_grid().face_vertices);
  CHECK(r.summary() == "reversed 2 faces for a consistent orientation");
}

TEST_CASE("repair: a non-orientable part is left for Mesh::build to report") {
  // A Moebius strip of 5 quads split into triangles.
  PolygonSoup s;
  const int n = 5;
  for (int i = 0; i < n; ++i) {
    const double t = 2 * 3.14159265358979 * i / n;
    for (int side : {-1, 1}) {
      const double w = 0.3 * side;
      s.points.emplace_back((1 + w * std::cos(t / 2)) * std::cos(t), (1 + w * std::cos(t / 2)) * std::sin(t),
                            w * std::sin(t / 2));
    }
  }
  for (int i = 0; i < n; ++i) {
    const int a = 2 * i, b = 2 * i + 1;
    int c = 2 * ((i + 1) % n), d = c + 1;
    if (i == n - 1) std::swap(c, d);  // the half twist
    s.add_face({a, c, d});
    s.add_face({a, d, b});
  }
  RepairReport r;
  const PolygonSoup out = kappa::repair_polygon_soup(s, &r);
  CHECK(r.flipped == 0);
  CHECK(soup_build_error(out).find("inconsistent orientation") != std::string::npos);
}

TEST_CASE("repair: a vertex whose faces form two fans is split, one copy per extra fan") {
  PolygonSoup s;  // two triangles meeting only at vertex 0 (a bow tie)
  s.points = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(-1, 0, 0), Vec3(-1, -1, 0)};
  s.add_face({0, 1, 2});
  s.add_face({0, 3, 4});
  CHECK(soup_build_error(s).find("non-manifold vertex 0") != std::string::npos);
  RepairReport r;
  const PolygonSoup out = repaired_soup(s, r);
  CHECK(r.split_vertices == 1);
  REQUIRE(r.origin == std::vector<int>{0});
  REQUIRE(out.points.size() == 6);
  CHECK(out.points[5] == out.points[0]);
  CHECK(out.face_vertices == std::vector<int>{0, 1, 2, 5, 3, 4});
  CHECK(r.summary() == "split 1 non-manifold vertex (+1 vertices)");
  const Mesh m = Mesh::build(out, "repaired");
  CHECK(kappa::test::euler_characteristic(m) == 2);  // two discs
}

TEST_CASE("read_mesh with repair: the message without it, the notice and the carried colours with it") {
  kappa::test::ScratchFolder dir;
  const std::string path = dir.file("bowtie.obj");
  kappa::test::write_bytes(path,
                           "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv -1 0 0 0 1 0\nv -1 -1 0 0 0 1\n"
                           "v 0.5 0 0 1 1 1\nf 1 2 3\nf 1 4 5\nf 1 6 2\n");
  CHECK(kappa::test::read_error(path).find("non-manifold vertex") != std::string::npos);
  kappa::ReadOptions options;
  options.repair = true;
  const kappa::LoadedMesh lm = kappa::read_mesh(path, options);
  CHECK(lm.repair.dropped_zero_area == 1);
  CHECK(lm.repair.split_vertices == 1);
  CHECK(lm.mesh.num_vertices() == 7);
  REQUIRE(lm.attributes.colour.size() == 7);
  CHECK(lm.attributes.colour[6] == lm.attributes.colour[0]);
  bool noticed = false;
  for (const auto& w : lm.warnings)
    noticed = noticed || w.find("repaired: dropped 1 zero-area face; split 1 non-manifold vertex (+1 vertices)") !=
                             std::string::npos;
  CHECK(noticed);
}
