// Readers and writers: hand-written files of every supported flavour, round trips,
// atomic writes, and the real (partly defective) meshes of ../shared/data.
#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <kappa/testing/shared_data.h>

#include <doctest/doctest.h>

#include "mesh_files.h"
#include "mesh_topology.h"

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;
using kappa::Mesh;
using kappa::PolygonSoup;
using kappa::Vec3;

namespace {

using TempDir = kappa::test::ScratchFolder;
using kappa::test::contains;
using kappa::test::euler_characteristic;
using kappa::test::put;
using kappa::test::read_bytes;
using kappa::test::read_error;
using kappa::test::write_bytes;

std::vector<int> face(const Mesh& m, int f) {
  const auto fv = m.face_vertices(f);
  return {fv.begin(), fv.end()};
}

// A small mixed mesh: a pentagon, a quad and a triangle, irrational coordinates.
Mesh mixed_mesh() {
  PolygonSoup s;
  for (int i = 0; i < 5; ++i) {
    const double a = 2 * M_PI * i / 5 + 0.1;
    s.points.emplace_back(std::cos(a), std::sin(a), 0.01 * std::sqrt(i + 2.0));
  }
  s.points.emplace_back(0.2, 1.7, 0.3);
  s.points.emplace_back(-1.1, 1.3, -0.2);
  s.points.emplace_back(-0.9, -1.4, 0.1);
  s.add_face({0, 1, 2, 3, 4});
  s.add_face({2, 1, 5, 6});
  s.add_face({4, 3, 7});
  return Mesh::build(s);
}

std::string shared(const std::string& rel) { return kappa::test::shared_data(rel); }

}  // namespace

TEST_CASE("OBJ: polygons, CRLF, i//j, relative indices, groups, missing mtl") {
  TempDir dir;
  const std::string path = dir.file("poly.obj");
  write_bytes(path,
              "# comment\r\nmtllib nowhere.mtl\r\no first\r\nv 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\n"
              "v 0 1 0\r\nvn 0 0 1\r\nusemtl missing\r\nf 1//1 2//1 3//1 4//1\r\n"
              "v 2 0 0\r\ng second\r\nf -4 -1 -3\r\nv 2 1 0\r\nf 5/1 6/1/1 3\r\n");
  const kappa::LoadedMesh lm = kappa::read_mesh(path);
  const Mesh& m = lm.mesh;
  CHECK(m.num_vertices() == 6);
  REQUIRE(m.num_faces() == 3);
  CHECK(face(m, 0) == std::vector<int>{0, 1, 2, 3});
  CHECK(face(m, 1) == std::vector<int>{1, 4, 2});
  CHECK(face(m, 2) == std::vector<int>{4, 5, 2});
  CHECK(m.position(5) == Vec3(2, 1, 0));
  CHECK(lm.warnings.empty());
}

TEST_CASE("OBJ: errors name the line") {
  TempDir dir;
  const std::string path = dir.file("bad.obj");
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 nan 0\nf 1 2 3\n");
  CHECK(contains(read_error(path), "bad.obj: line 3: vertex 2 has a non-finite coordinate 'nan'"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nv inf 1 0\nf 1 2 3\n");
  CHECK(contains(read_error(path), "line 4: vertex 3 has a non-finite coordinate"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\n\nf 1 2 3\nf 1 3 5\n");
  CHECK(contains(read_error(path), "line 6: face refers to vertex 5, but the file has 3 vertices"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 1 1 0\n");
  CHECK(contains(read_error(path), "line 3: relative vertex index -3 points before the first"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 0 1 2\n");
  CHECK(contains(read_error(path), "line 4: vertex index 0 is invalid"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2\n");
  CHECK(contains(read_error(path), "line 5: face 1 has 2 vertices"));
  write_bytes(path, "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nf 1 2 3\n");
  CHECK(contains(read_error(path), "inconsistent orientation: faces 0 and 1"));
  CHECK(contains(read_error(dir.file("absent.obj")), "absent.obj: cannot open file"));
}

TEST_CASE("OFF: records split over lines, comments, CRLF, blank lines") {
  TempDir dir;
  const std::string path = dir.file("split.off");
  write_bytes(path,
              "# leading comment\r\nOFF # header comment\r\n\r\n5 2 0\r\n"
              "0 0 0\r\n1 0 0 # a vertex comment\r\n1 1 0\r\n0 1 0\r\n"
              "2 0.5\r\n   0\r\n\r\n4\r\n0\r\n1\r\n# in the middle of a face\r\n2\r\n3\r\n\r\n"
              "3 1 4 2 0.5 0.5 0.5\r\n");
  const kappa::LoadedMesh lm = kappa::read_mesh(path);
  CHECK(lm.mesh.num_vertices() == 5);
  REQUIRE(lm.mesh.num_faces() == 2);
  CHECK(face(lm.mesh, 0) == std::vector<int>{0, 1, 2, 3});
  CHECK(face(lm.mesh, 1) == std::vector<int>{1, 4, 2});
  CHECK(lm.mesh.position(4) == Vec3(2, 0.5, 0));
}

TEST_CASE("OFF: COFF and NOFF skip per-vertex values") {
  TempDir dir;
  const std::string path = dir.file("c.off");
  write_bytes(path, "COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0\n1 1 0 0 0 255 255\n"
                    "0 1 0 9 9 9 9\n4 0 1 2 3\n");
  Mesh m = kappa::read_mesh(path).mesh;
  CHECK(m.position(1) == Vec3(1, 0, 0));
  CHECK(m.position(3) == Vec3(0, 1, 0));
  write_bytes(path, "NOFF\n3 1 0\n0 0 0\n0 0 1\n1 0 0 0 0 1\n0 1 0\n0 0 1\n3 0 1 2\n");
  // NOFF: the normal is read as part of the record, even on the next line.
  m = kappa::read_mesh(path).mesh;
  CHECK(m.position(1) == Vec3(1, 0, 0));
  CHECK(m.position(2) == Vec3(0, 1, 0));
}

TEST_CASE("OFF: errors name the line") {
  TempDir dir;
  const std::string path = dir.file("bad.off");
  write_bytes(path, "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n");
  CHECK(contains(read_error(path), "bad.off: line 6: file ends inside vertex 3"));
  write_bytes(path, "OFF\n4 1 0\n0 0 0\n1 x 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
  CHECK(contains(read_error(path), "bad.off: line 4: vertex 1: expected a number, found 'x'"));
  write_bytes(path, "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1\n2\n");
  CHECK(contains(read_error(path), "file ends inside face 0"));
  write_bytes(path, "OFF\n4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n");
  CHECK(contains(read_error(path), "file ends before face 1"));
  write_bytes(path, "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 1 2 3 4\n");
  CHECK(contains(read_error(path), "bad.off: face 0 refers to vertex 4, but there are 4 vertices"));
  write_bytes(path, "PFF\n4 1 0\n");
  CHECK(contains(read_error(path), "line 1: expected the OFF header"));
}

TEST_CASE("OFF: binary, big-endian with colour counts and little-endian without") {
  TempDir dir;
  const float pts[5][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {2, 0.25f, 0}};
  for (const bool big : {true, false}) {
    std::string b = "OFF BINARY\n";
    put<int32_t>(b, 5, big);
    put<int32_t>(b, 2, big);
    put<int32_t>(b, 0, big);
    for (const auto& p : pts)
      for (float c : p) put<float>(b, c, big);
    auto face_record = [&](std::initializer_list<int> idx, int colours) {
      put<int32_t>(b, static_cast<int32_t>(idx.size()), big);
      for (int i : idx) put<int32_t>(b, i, big);
      if (big) {  // Geomview layout: colour count and colours
        put<int32_t>(b, colours, big);
        for (int c = 0; c < colours; ++c) put<float>(b, 0.5f, big);
      }
    };
    face_record({0, 1, 2, 3}, 3);
    face_record({1, 4, 2}, 0);
    const std::string path = dir.file(big ? "be.off" : "le.off");
    write_bytes(path, b);
    const Mesh m = kappa::read_mesh(path).mesh;
    CAPTURE(big);
    CHECK(m.num_vertices() == 5);
    REQUIRE(m.num_faces() == 2);
    CHECK(face(m, 0) == std::vector<int>{0, 1, 2, 3});
    CHECK(face(m, 1) == std::vector<int>{1, 4, 2});
    CHECK(m.position(4) == Vec3(2, 0.25, 0));
    // Cut in the middle of the faces: an error, not garbage.
    write_bytes(path, b.substr(0, b.size() - 10));
    CHECK(contains(read_error(path), "binary OFF data is truncated or malformed"));
  }
}

TEST_CASE("PLY: ascii with extra vertex and face properties and another element") {
  TempDir dir;
  const std::string path = dir.file("a.ply");
  write_bytes(path,
              "ply\r\nformat ascii 1.0\r\ncomment hand-written\r\nelement vertex 5\r\n"
              "property float x\r\nproperty float y\r\nproperty float z\r\nproperty uchar red\r\n"
              "property double quality\r\nelement face 2\r\nproperty int label\r\n"
              "property list uchar int vertex_indices\r\nelement edge 1\r\nproperty int vertex1\r\n"
              "property int vertex2\r\nend_header\r\n"
              "0 0 0 10 0.5\r\n1 0 0 20 1.5\r\n1 1 0 30 2.5\r\n0 1 0 40 3.5\r\n2 0 0 50 -1e-3\r\n"
              "7 4 0 1 2 3\r\n-2 3 1 4 2\r\n0 1\r\n");
  const kappa::LoadedMesh lm = kappa::read_mesh(path);
  REQUIRE(lm.mesh.num_faces() == 2);
  CHECK(face(lm.mesh, 1) == std::vector<int>{1, 4, 2});
  REQUIRE(lm.fields.vertex.size() == 2);
  CHECK(lm.fields.vertex[0].name == "red");
  CHECK(lm.fields.vertex[0].values == std::vector<double>{10, 20, 30, 40, 50});
  const kappa::Field* q = lm.fields.find_vertex("quality");
  REQUIRE(q != nullptr);
  CHECK(q->values == std::vector<double>{0.5, 1.5, 2.5, 3.5, -1e-3});
  const kappa::Field* label = lm.fields.find_face("label");
  REQUIRE(label != nullptr);
  CHECK(label->values == std::vector<double>{7, -2});
  CHECK(lm.fields.find_face("quality") == nullptr);

  write_bytes(path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                    "end_header\n0 0 0\n1 0 0\n1 oops 0\n3 0 1 2\n");
  CHECK(contains(read_error(path), "a.ply: line 12: vertex 2: expected a number of type float, found 'oops'"));
  write_bytes(path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "end_header\n");
  CHECK(contains(read_error(path), "the vertex element has no z property"));
  // A property or element declared twice (a libFuzzer finding: the second 'red' left the
  // colour columns shorter than the vertex count).
  write_bytes(path, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nproperty uchar red\nproperty uchar red\nend_header\n");
  CHECK(contains(read_error(path), "property 'red' is declared twice in element 'vertex'"));
  write_bytes(path, "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement vertex 3\n"
                    "end_header\n");
  CHECK(contains(read_error(path), "element 'vertex' is declared twice"));
}

TEST_CASE("PLY: binary little and big endian, mixed types") {
  TempDir dir;
  for (const bool big : {false, true}) {
    std::string b = std::string("ply\nformat ") + (big ? "binary_big_endian" : "binary_little_endian") +
                    " 1.0\nelement vertex 4\nproperty double x\nproperty float y\nproperty short z\n"
                    "property ushort flags\nelement face 2\nproperty list int ushort vertex_index\n"
                    "property float weight\nend_header\n";
    const double xs[4] = {0.1, 1.25, 1.0, 0.0};
    const float ys[4] = {0, 0, 1, 1};
    for (int v = 0; v < 4; ++v) {
      put<double>(b, xs[v], big);
      put<float>(b, ys[v], big);
      put<int16_t>(b, static_cast<int16_t>(-v), big);
      put<uint16_t>(b, static_cast<uint16_t>(1000 + v), big);
    }
    put<int32_t>(b, 3, big);
    for (uint16_t i : {0, 1, 2}) put<uint16_t>(b, i, big);
    put<float>(b, 0.75f, big);
    put<int32_t>(b, 3, big);
    for (uint16_t i : {0, 2, 3}) put<uint16_t>(b, i, big);
    put<float>(b, -2.0f, big);
    const std::string path = dir.file(big ? "be.ply" : "le.ply");
    write_bytes(path, b);
    CAPTURE(big);
    const kappa::LoadedMesh lm = kappa::read_mesh(path);
    REQUIRE(lm.mesh.num_faces() == 2);
    CHECK(face(lm.mesh, 1) == std::vector<int>{0, 2, 3});
    CHECK(lm.mesh.position(1) == Vec3(1.25, 0, -1));
    CHECK(lm.mesh.position(3) == Vec3(0, 1, -3));
    REQUIRE(lm.fields.find_vertex("flags") != nullptr);
    CHECK(lm.fields.find_vertex("flags")->values == std::vector<double>{1000, 1001, 1002, 1003});
    REQUIRE(lm.fields.find_face("weight") != nullptr);
    CHECK(lm.fields.find_face("weight")->values == std::vector<double>{0.75, -2.0});
    write_bytes(path, b.substr(0, b.size() - 6));
    CHECK(contains(read_error(path), "binary data ends inside face 1"));
  }
}

TEST_CASE("round trips are exact: OBJ, PLY with fields, OFF") {
  TempDir dir;
  const Mesh m = mixed_mesh();
  kappa::Fields fields;
  fields.add_vertex("quality", {0.1, 0.2, 1.0 / 3, -4, 5e-300, 6, 7, 8});
  fields.add_vertex("k1", {1, 2, 3, 4, 5, 6, 7, std::sqrt(2.0)});
  fields.add_face("planarity", {1e-17, 0.5, 2.0 / 3});
  for (const std::string name : {"m.obj", "m.ply", "m.off", "UPPER.OBJ", "Upper.Ply"}) {
    CAPTURE(name);
    const std::string path = dir.file(name);
    kappa::write_mesh(path, m, fields);
    const kappa::LoadedMesh back = kappa::read_mesh(path);
    REQUIRE(back.mesh.num_vertices() == m.num_vertices());
    REQUIRE(back.mesh.num_faces() == m.num_faces());
    for (int v = 0; v < m.num_vertices(); ++v) CHECK(back.mesh.position(v) == m.position(v));
    for (int f = 0; f < m.num_faces(); ++f) CHECK(face(back.mesh, f) == face(m, f));
    const bool ply = name.find('y') != std::string::npos || name.find('Y') != std::string::npos;
    if (ply) {
      REQUIRE(back.fields.vertex.size() == 2);
      CHECK(back.fields.vertex[0].name == "quality");
      CHECK(back.fields.vertex[0].values == fields.vertex[0].values);
      CHECK(back.fields.vertex[1].values == fields.vertex[1].values);
      REQUIRE(back.fields.face.size() == 1);
      CHECK(back.fields.face[0].values == fields.face[0].values);
    } else {
      CHECK(back.fields.vertex.empty());
    }
  }
  // Other positions than the mesh's own.
  std::vector<Vec3> moved = m.positions();
  for (Vec3& p : moved) p *= 3.0;
  kappa::write_mesh(dir.file("moved.obj"), m, moved);
  CHECK(kappa::read_mesh(dir.file("moved.obj")).mesh.positions() == moved);
}

TEST_CASE("writes are atomic: a failed write leaves an existing file untouched") {
  TempDir dir;
  const Mesh m = mixed_mesh();
  const std::string path = dir.file("keep.ply");
  kappa::write_mesh(path, m);
  const std::string before = read_bytes(path);
  kappa::Fields bad;
  bad.add_vertex("quality", {1, 2, 3});  // wrong size
  try {
    kappa::write_mesh(path, m, bad);
    FAIL("no error");
  } catch (const kappa::InputError& e) {
    CHECK(contains(e.what(), "keep.ply: vertex field 'quality' has 3 values, but the mesh has 8 "
                             "vertices"));
  }
  CHECK(read_bytes(path) == before);
  CHECK_THROWS_AS(kappa::write_mesh(dir.file("no/such/dir/m.obj"), m), kappa::InputError);
  CHECK_THROWS_AS(kappa::write_mesh(dir.file("m.3mf"), m), kappa::InputError);
  // A folder in place of the target: rename fails, the temporary is removed.
  fs::create_directories(dir.path / "taken.obj" / "x");
  CHECK_THROWS_AS(kappa::write_mesh(dir.file("taken.obj"), m), kappa::InputError);
  int entries = 0;
  for (const auto& e : fs::directory_iterator(dir.path)) {
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
    ++entries;
  }
  CHECK(entries == 2);  // keep.ply and taken.obj
  kappa::write_file_atomically(dir.file("notes.txt"), "hello\n");
  CHECK(read_bytes(dir.file("notes.txt")) == "hello\n");
  kappa::write_file_atomically(dir.file("notes.txt"), "replaced");
  CHECK(read_bytes(dir.file("notes.txt")) == "replaced");
}

TEST_CASE("unsupported formats name the supported ones") {
  std::string e = read_error("/tmp/whatever.ply.xz");
  CHECK(contains(e, "whatever.ply.xz: unsupported format '.ply.xz' (supported: .obj, .off, .ply, .stl; "
                    "for reading also gzip-compressed: .obj.gz, .off.gz, .ply.gz, .stl.gz)"));
  CHECK(contains(e, "decompress"));
  CHECK(contains(read_error("/tmp/a.3mf"), "unsupported format '.3mf'"));
  CHECK(contains(read_error("/tmp/noextension"), "unsupported format (no extension"));
}

// --- the shared data set (see ../shared/data/SOURCES.md) ---

namespace {
int boundary_edges(const Mesh& m) {
  int n = 0;
  for (const auto& loop : m.boundary_loops()) n += static_cast<int>(loop.size());
  return n;
}
}  // namespace

TEST_CASE("shared: QuadMesh.off is 1-based, so index 1085 is out of range" *
          kappa::test::needs_shared("quad/QuadMesh.off")) {
  const std::string path = shared("quad/QuadMesh.off");
  CHECK(contains(read_error(path), "QuadMesh.off: face "));
  CHECK(contains(read_error(path), "refers to vertex 1085, but there are 1085 vertices (indices are 0-based)"));
}

TEST_CASE("shared: cube_40k.obj is non-manifold" * kappa::test::needs_shared("quad/cube_40k.obj")) {
  const std::string path = shared("quad/cube_40k.obj");
  CHECK(contains(read_error(path), "cube_40k.obj: non-manifold edge between vertices"));
}

TEST_CASE("shared: inspired_mesh_quads_Conjugate.off (faces split over lines)" *
          kappa::test::needs_shared("quad/inspired_mesh_quads_Conjugate.off")) {
  const std::string path = shared("quad/inspired_mesh_quads_Conjugate.off");
  const kappa::LoadedMesh lm = kappa::read_mesh(path);
  CHECK(lm.mesh.num_vertices() == 1749);
  CHECK(lm.mesh.num_faces() == 1633);
  CHECK(lm.mesh.min_face_degree() == 4);
  CHECK(lm.mesh.max_face_degree() == 4);
  REQUIRE(lm.mesh.boundary_loops().size() == 1);
  CHECK(lm.mesh.boundary_loops()[0].size() == 230);
  CHECK(euler_characteristic(lm.mesh) == 1);
  CHECK(lm.warnings.empty());
}

TEST_CASE("shared: quad meshes with CRLF, i//, missing mtl, mixed degrees" * kappa::test::needs_shared("")) {
  struct Expect {
    const char* file;
    int v, f, loops, boundary, chi, min_degree, max_degree;
  };
  const Expect cases[] = {
      {"quad/planarizednormalized_six_quad.obj", 720, 656, 2, 128, 0, 4, 4},
      {"quad/six.off", 720, 656, 2, 128, 0, 4, 4},
      {"quad/flower_cmc1.obj", 1369, 1296, 1, 144, 1, 4, 4},
      {"quad/YasIsland.off", 1085, 976, 3, 220, -1, 4, 4},
      {"quad/quad_dome.obj", 57, 48, 1, 16, 1, 4, 4},
      {"quad/beast.obj", 32311, 32364, 0, 0, 2, 3, 6},
  };
  for (const Expect& c : cases) {
    const std::string path = shared(c.file);
    if (!fs::exists(path)) {
      MESSAGE("skipped: " << path << " is absent");
      continue;
    }
    CAPTURE(c.file);
    const kappa::LoadedMesh lm = kappa::read_mesh(path);
    CHECK(lm.mesh.num_vertices() == c.v);
    CHECK(lm.mesh.num_faces() == c.f);
    CHECK(lm.mesh.boundary_loops().size() == static_cast<size_t>(c.loops));
    CHECK(boundary_edges(lm.mesh) == c.boundary);
    CHECK(euler_characteristic(lm.mesh) == c.chi);
    CHECK(lm.mesh.min_face_degree() == c.min_degree);
    CHECK(lm.mesh.max_face_degree() == c.max_degree);
    CHECK(lm.warnings.empty());
  }
}

TEST_CASE("shared: beast.obj face degree histogram" * kappa::test::needs_shared("quad/beast.obj")) {
  const std::string path = shared("quad/beast.obj");
  const Mesh m = kappa::read_mesh(path).mesh;
  int count[7] = {};
  for (int f = 0; f < m.num_faces(); ++f) ++count[m.face_degree(f)];
  CHECK(count[3] == 124);
  CHECK(count[4] == 32228);
  CHECK(count[5] == 10);
  CHECK(count[6] == 2);
}

TEST_CASE("shared: binary OFF (little-endian, no colour count)" *
          kappa::test::needs_shared("open/fairing-cross.off")) {
  const std::string path = shared("open/fairing-cross.off");
  const Mesh m = kappa::read_mesh(path).mesh;
  CHECK(m.num_vertices() == 4983);
  CHECK(m.num_faces() == 9762);
  CHECK(m.boundary_loops().size() == 4);
  CHECK(boundary_edges(m) == 208);
  CHECK(euler_characteristic(m) == -2);
}

TEST_CASE("shared: known defects give the right error or warning" * kappa::test::needs_shared("")) {
  struct Expect {
    const char* file;
    const char* message;  // part of the error
  };
  const Expect errors[] = {
      {"closed/blobby-shuffled.off", "inconsistent orientation: faces"},
      {"closed/teapot.obj", "non-manifold vertex"},
      {"features/angel_scan.obj", "non-manifold vertex"},
      {"closed/dragon_vrip_res2.ply.gz", "non-manifold"},  // read through gzip, then validated
  };
  for (const Expect& c : errors) {
    const std::string path = shared(c.file);
    if (!fs::exists(path)) {
      MESSAGE("skipped: " << path << " is absent");
      continue;
    }
    CAPTURE(c.file);
    const std::string e = read_error(path);
    CHECK(contains(e, path + ": "));
    CHECK(contains(e, c.message));
  }
  const std::string bunny = shared("open/stanford-bunny.obj");
  if (fs::exists(bunny)) {
    const kappa::LoadedMesh lm = kappa::read_mesh(bunny);
    REQUIRE(lm.warnings.size() == 1);
    CHECK(contains(lm.warnings[0], "1113 vertices are referenced by no face (first: "));
    int isolated = 0;
    for (int v = 0; v < lm.mesh.num_vertices(); ++v) isolated += lm.mesh.is_isolated_vertex(v);
    CHECK(isolated == 1113);
    CHECK(lm.mesh.num_vertices() == 35947);
    CHECK(lm.mesh.boundary_loops().size() == 5);
    CHECK(boundary_edges(lm.mesh) == 223);
    CHECK(euler_characteristic(lm.mesh) == -3);
  } else {
    MESSAGE("skipped: " << bunny << " is absent");
  }
}

TEST_CASE("shared: clean meshes load with the counts of SOURCES.md" * kappa::test::needs_shared("")) {
  struct Expect {
    const char* file;
    int v, f, loops, boundary, chi;
  };
  const Expect cases[] = {
      {"open/camelhead.off", 11381, 22704, 1, 56, 1},        // CRLF
      {"open/beetle.off", 19887, 38656, 11, 1136, -9},
      {"open/camel_b.obj", 2032, 3576, 1, 486, 1},           // v/vt
      {"open/Cylinder.off", 930, 1800, 2, 60, 0},
      {"open/elephant-with-holes.off", 2798, 4463, 106, 1353, -110},
      {"closed/amo.off", 90112, 180220, 0, 0, 2},            // binary little-endian
      {"closed/fertility.off", 4494, 9000, 0, 0, -6},
      {"closed/spot.obj", 2930, 5856, 0, 0, 2},
      {"features/rocker-arm.off", 10044, 20088, 0, 0, 0},   // CRLF
      {"features/block_original.obj", 8771, 17550, 0, 0, -4},  // v//vn, CRLF
      {"features/mech-holes-shark.off", 5246, 10192, 4, 304, -2},
      {"quad/halftunnel.off", 831, 784, 3, 96, -1},
      {"quad/free_negshell_marc_anet.obj", 2520, 2304, 2, 432, 0},
      {"quad/Gargoyle_quadriflow.obj", 4117, 4115, 0, 0, 2},
  };
  for (const Expect& c : cases) {
    const std::string path = shared(c.file);
    if (!fs::exists(path)) {
      MESSAGE("skipped: " << path << " is absent");
      continue;
    }
    CAPTURE(c.file);
    const kappa::LoadedMesh lm = kappa::read_mesh(path);
    CHECK(lm.mesh.num_vertices() == c.v);
    CHECK(lm.mesh.num_faces() == c.f);
    CHECK(lm.mesh.boundary_loops().size() == static_cast<size_t>(c.loops));
    CHECK(boundary_edges(lm.mesh) == c.boundary);
    CHECK(euler_characteristic(lm.mesh) == c.chi);
    CHECK(lm.warnings.empty());
  }
}

TEST_CASE("writers: OBJ text and PLY header are as documented") {
  TempDir dir;
  PolygonSoup s;
  s.points = {{0.1, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 1.0 / 3}};
  s.add_face({0, 1, 2, 3});
  const Mesh m = Mesh::build(s);
  kappa::write_mesh(dir.file("q.obj"), m);
  const std::string obj = read_bytes(dir.file("q.obj"));
  CHECK(contains(obj, "\nv 0.10000000000000001 0 0\n"));
  CHECK(contains(obj, "\nv 0 1 0.33333333333333331\n"));
  CHECK(contains(obj, "\nf 1 2 3 4\n"));
  kappa::Fields fields;
  fields.add_vertex("quality", {1, 2, 3, 4});
  fields.add_face("planarity", {0.5});
  kappa::write_mesh(dir.file("q.ply"), m, fields);
  const std::string ply = read_bytes(dir.file("q.ply"));
  const std::string header = ply.substr(0, ply.find("end_header\n") + 11);
  CHECK(contains(header, "format binary_little_endian 1.0\ncomment written by kappa\n"
                         "element vertex 4\nproperty double x\n"
                         "property double y\nproperty double z\nproperty double quality\n"
                         "element face 1\nproperty list uchar int vertex_indices\n"
                         "property double planarity\nend_header\n"));
  // 4 vertices x 4 doubles, one face: 1 + 4 x 4 bytes + 1 double.
  CHECK(ply.size() - header.size() == 4 * 4 * 8 + 1 + 16 + 8);
  kappa::Fields bad_name;
  bad_name.add_vertex("two words", {1, 2, 3, 4});
  CHECK_THROWS_AS(kappa::write_mesh(dir.file("q.ply"), m, bad_name), kappa::InputError);
}
