// STL (ASCII and binary), gzip-compressed inputs, and the vertex attributes (colours,
// UVs, normals) carried from OBJ and PLY inputs to the outputs.
#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <doctest/doctest.h>

#include "mesh_files.h"
#include <zlib.h>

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
using kappa::test::put;
using kappa::test::read_bytes;
using kappa::test::read_error;
using kappa::test::write_bytes;

// gzip of `data` (one member, best compression).
std::string gzip(const std::string& data) {
  z_stream z{};
  REQUIRE(deflateInit2(&z, 9, Z_DEFLATED, 16 + MAX_WBITS, 8, Z_DEFAULT_STRATEGY) == Z_OK);
  std::string out(deflateBound(&z, data.size()) + 32, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  REQUIRE(deflate(&z, Z_FINISH) == Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// A 3x3 grid of vertices in the plane z = 0 as four quads, slightly lifted in the middle.
Mesh grid() {
  PolygonSoup s;
  for (int j = 0; j < 3; ++j)
    for (int i = 0; i < 3; ++i) s.points.emplace_back(i * 0.5 + 0.1 * j, j * 0.7, i == 1 && j == 1 ? 0.3 : 0.0);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i) {
      const int a = 3 * j + i;
      s.add_face({a, a + 1, a + 4, a + 3});
    }
  return Mesh::build(s);
}

void check_same(const Mesh& a, const Mesh& b, double tol) {
  REQUIRE(a.num_vertices() == b.num_vertices());
  REQUIRE(a.num_faces() == b.num_faces());
  for (int v = 0; v < a.num_vertices(); ++v) CHECK((a.position(v) - b.position(v)).norm() <= tol);
  for (int f = 0; f < a.num_faces(); ++f) {
    const auto x = a.face_vertices(f), y = b.face_vertices(f);
    CHECK(std::equal(x.begin(), x.end(), y.begin(), y.end()));
  }
}

const char* kSquare =
    "solid square\n"
    "  facet normal 0 0 1\n    outer loop\n      vertex 0 0 0\n      vertex 1 0 0\n"
    "      vertex 1 1 0\n    endloop\n  endfacet\n"
    "  FACET NORMAL 0 0 1\n    OUTER LOOP\n      VERTEX -0 0 0\n      VERTEX 1 1 0\n"
    "      VERTEX 0 1.0 0\n    ENDLOOP\n  ENDFACET\n"
    "endsolid square\n";

}  // namespace

TEST_CASE("STL ASCII: corners with equal coordinates are welded (-0 == 0), any case") {
  TempDir dir;
  write_bytes(dir.file("square.stl"), kSquare);
  const kappa::LoadedMesh lm = kappa::read_mesh(dir.file("square.stl"));
  CHECK(lm.mesh.num_vertices() == 4);
  CHECK(lm.mesh.num_faces() == 2);
  CHECK(lm.mesh.boundary_loops().size() == 1);
  CHECK(lm.mesh.position(3) == Vec3(0, 1, 0));
  CHECK(lm.attributes.empty());
}

TEST_CASE("STL round trips: binary (float32) and ASCII (exact); polygons as fans") {
  TempDir dir;
  const Mesh m = grid();
  kappa::write_mesh(dir.file("g.stl"), m);
  const std::string bin = read_bytes(dir.file("g.stl"));
  CHECK(bin.size() == 84 + 50 * 8);
  CHECK(bin.rfind("solid", 0) != 0);
  // Vertices are numbered in order of first appearance in the fans: 0 1 4 3 2 5 7 6 8.
  const int order[9] = {0, 1, 4, 3, 2, 5, 7, 6, 8};
  const Mesh b = kappa::read_mesh(dir.file("g.stl")).mesh;
  CHECK(b.num_vertices() == 9);
  CHECK(b.num_faces() == 8);
  for (int v = 0; v < 9; ++v) CHECK((b.position(v) - m.position(order[v])).norm() < 1e-7);
  CHECK(b.boundary_loops().size() == 1);

  kappa::write_stl(dir.file("a.stl"), m, m.positions(), kappa::StlEncoding::kAscii);
  CHECK(read_bytes(dir.file("a.stl")).rfind("solid kappa\n", 0) == 0);
  const Mesh a = kappa::read_mesh(dir.file("a.stl")).mesh;
  REQUIRE(a.num_vertices() == 9);
  for (int v = 0; v < 9; ++v) CHECK(a.position(v) == m.position(order[v]));
  // Read, written and read again: the same mesh (vertices in order of first appearance).
  kappa::write_stl(dir.file("a2.stl"), a, a.positions(), kappa::StlEncoding::kAscii);
  check_same(a, kappa::read_mesh(dir.file("a2.stl")).mesh, 0.0);
}

TEST_CASE("STL binary: a header starting with 'solid' is still binary; size checked against the count") {
  TempDir dir;
  auto triangle_file = [](uint32_t count, int triangles, const std::string& header) {
    std::string s = header;
    s.resize(80, ' ');
    put(s, count);
    const float corners[2][9] = {{0, 0, 0, 1, 0, 0, 1, 1, 0}, {0, 0, 0, 1, 1, 0, 0, 1, 0}};
    for (int t = 0; t < triangles; ++t) {
      for (int k = 0; k < 3; ++k) put(s, 0.0f);
      for (int k = 0; k < 9; ++k) put(s, corners[t % 2][k]);
      put(s, uint16_t{0});
    }
    return s;
  };
  write_bytes(dir.file("solid.stl"), triangle_file(2, 2, "solid but binary"));
  CHECK(kappa::read_mesh(dir.file("solid.stl")).mesh.num_faces() == 2);

  std::string cut = triangle_file(2, 2, "x");
  cut.resize(cut.size() - 30);
  write_bytes(dir.file("cut.stl"), cut);
  CHECK(contains(read_error(dir.file("cut.stl")),
                 "cut.stl: truncated binary STL: the header announces 2 triangles (184 bytes), but the file "
                 "has 154 bytes (1 whole triangles)"));
  write_bytes(dir.file("count.stl"), triangle_file(1000000, 2, "x"));
  CHECK(contains(read_error(dir.file("count.stl")), "announces 1000000 triangles"));
  write_bytes(dir.file("extra.stl"), triangle_file(1, 2, "x"));
  CHECK(contains(read_error(dir.file("extra.stl")), "extra.stl: binary STL of 184 bytes, but its header announces 1"));
  write_bytes(dir.file("short.stl"), "abc");
  CHECK(contains(read_error(dir.file("short.stl")), "3 bytes are too few for a binary STL file"));
  write_bytes(dir.file("empty.stl"), triangle_file(0, 0, "x"));
  CHECK(contains(read_error(dir.file("empty.stl")), "empty.stl: the STL file has no triangles"));

  std::string nan = triangle_file(1, 1, "x");
  const float q = std::nanf("");
  std::memcpy(&nan[84 + 12 + 16], &q, 4);
  write_bytes(dir.file("nan.stl"), nan);
  CHECK(contains(read_error(dir.file("nan.stl")), "nan.stl: byte 84: triangle 0 has a non-finite coordinate"));
  std::string degenerate = triangle_file(1, 1, "x");
  std::memcpy(&degenerate[84 + 12 + 12], &degenerate[84 + 12 + 24], 12);  // corner 2 = corner 3
  write_bytes(dir.file("degenerate.stl"), degenerate);
  CHECK(contains(read_error(dir.file("degenerate.stl")),
                 "triangle 0 is degenerate: corners 2 and 3 are the same point (1, 1, 0)"));
}

TEST_CASE("STL ASCII: errors name the line and the triangle") {
  TempDir dir;
  const std::string path = dir.file("bad.stl");
  const std::string head = "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n";
  struct Case {
    std::string text, message;
  };
  const Case cases[] = {
      {head + "vertex 1 1 0\nendloop\nendfacet\n", "line 8: file ends before 'endsolid' (truncated file)"},
      {head + "vertex 1 1\n", "line 6: file ends inside triangle 0 (truncated file)"},
      {head + "vertex 1 one 0\n", "line 6: triangle 0: expected a coordinate, found 'one'"},
      {head + "vertex 1 nan 0\n", "line 6: triangle 0 has a non-finite coordinate 'nan'"},
      {head + "vertex 1 1 0\nvertex 2 2 0\nendloop\n", "line 7: triangle 0 has more than 3 corners"},
      {head + "vertex 1 1 0\nendfacet\n", "line 7: expected 'endloop', found 'endfacet'"},
      {head + "vertex 1 0 0\nendloop\nendfacet\nendsolid\n",
       "line 2: triangle 0 is degenerate: corners 2 and 3 are the same point (1, 0, 0)"},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\n"
       "endfacet\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\n"
       "endfacet\nendsolid\n", "inconsistent orientation"},
      {"solid x\nendsolid x\n", "bad.stl: the STL file has no triangles"},
      {"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\n"
       "endfacet\nendsolid\nvertex 1 2 3\n", "line 10: expected 'facet' or 'endsolid', found 'vertex'"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.text);
    write_bytes(path, c.text);
    const std::string e = read_error(path);
    CHECK(contains(e, "bad.stl: "));
    CHECK(contains(e, c.message));
  }
}

TEST_CASE("STL: damaged files give an InputError, never a crash") {
  TempDir dir;
  const Mesh m = grid();
  kappa::write_mesh(dir.file("g.stl"), m);
  kappa::write_stl(dir.file("a.stl"), m, m.positions(), kappa::StlEncoding::kAscii);
  std::mt19937 rng(7);
  for (const char* name : {"g.stl", "a.stl"}) {
    const std::string good = read_bytes(dir.file(name));
    for (int trial = 0; trial < 200; ++trial) {
      std::string bad = good;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < edits; ++k) bad[rng() % bad.size()] = static_cast<char>(rng() % 256);
      if (trial % 5 == 0) bad.resize(rng() % bad.size());
      write_bytes(dir.file("bad.stl"), bad);
      try {
        kappa::read_mesh(dir.file("bad.stl"));
      } catch (const kappa::InputError&) {
      }
    }
  }
}

TEST_CASE("gzip: each format read compressed gives the same mesh") {
  TempDir dir;
  const Mesh m = grid();
  for (const char* ext : {"obj", "off", "ply", "stl"}) {
    CAPTURE(ext);
    const std::string plain = dir.file(std::string("g.") + ext);
    kappa::write_mesh(plain, m);
    write_bytes(plain + ".gz", gzip(read_bytes(plain)));
    check_same(kappa::read_mesh(plain).mesh, kappa::read_mesh(plain + ".gz").mesh, 0.0);
    // Upper-case suffixes too.
    write_bytes(dir.file(std::string("G.") + ext + ".GZ"), gzip(read_bytes(plain)));
    CHECK(kappa::read_mesh(dir.file(std::string("G.") + ext + ".GZ")).mesh.num_faces() ==
          kappa::read_mesh(plain).mesh.num_faces());
  }
  // Two concatenated members read as one stream (as gunzip does).
  const std::string obj = read_bytes(dir.file("g.obj"));
  const size_t half = obj.find("\nf ") + 1;
  write_bytes(dir.file("two.obj.gz"), gzip(obj.substr(0, half)) + gzip(obj.substr(half)));
  check_same(m, kappa::read_mesh(dir.file("two.obj.gz")).mesh, 0.0);
  // Messages name the compressed file and count lines of the decompressed text.
  write_bytes(dir.file("bad.obj.gz"), gzip("v 0 0 0\nv 1 0 0\nv 1 nan 0\nf 1 2 3\n"));
  CHECK(contains(read_error(dir.file("bad.obj.gz")), "bad.obj.gz: line 3: vertex 2 has a non-finite coordinate"));
}

TEST_CASE("gzip: corrupt, truncated and uncompressed data give one clear error") {
  TempDir dir;
  const Mesh m = grid();
  kappa::write_mesh(dir.file("g.ply"), m);
  const std::string z = gzip(read_bytes(dir.file("g.ply")));
  std::string corrupt = z;
  for (size_t i = 20; i < 40 && i < corrupt.size(); ++i) corrupt[i] = static_cast<char>(corrupt[i] ^ 0x5a);
  write_bytes(dir.file("corrupt.ply.gz"), corrupt);
  CHECK(contains(read_error(dir.file("corrupt.ply.gz")), "corrupt.ply.gz: corrupt gzip data"));
  write_bytes(dir.file("cut.ply.gz"), z.substr(0, z.size() / 2));
  CHECK(contains(read_error(dir.file("cut.ply.gz")), "cut.ply.gz: truncated gzip data"));
  write_bytes(dir.file("plain.off.gz"), "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
  CHECK(contains(read_error(dir.file("plain.off.gz")), "plain.off.gz: corrupt gzip data"));
  write_bytes(dir.file("empty.obj.gz"), "");
  CHECK(contains(read_error(dir.file("empty.obj.gz")), "empty.obj.gz: truncated gzip data"));
  // A wrong checksum (last 8 bytes: CRC32 and size).
  std::string crc = z;
  crc[crc.size() - 6] = static_cast<char>(crc[crc.size() - 6] ^ 1);
  write_bytes(dir.file("crc.ply.gz"), crc);
  CHECK(contains(read_error(dir.file("crc.ply.gz")), "crc.ply.gz: corrupt gzip data"));
  // Random damage never crashes.
  std::mt19937 rng(11);
  for (int trial = 0; trial < 100; ++trial) {
    std::string bad = z;
    bad[rng() % bad.size()] = static_cast<char>(rng() % 256);
    write_bytes(dir.file("bad.ply.gz"), bad);
    try {
      kappa::read_mesh(dir.file("bad.ply.gz"));
    } catch (const kappa::InputError&) {
    }
  }
  // Writing compressed is refused, and nothing is written.
  try {
    kappa::write_mesh(dir.file("out.obj.gz"), m);
    FAIL("no error");
  } catch (const kappa::InputError& e) {
    CHECK(contains(e.what(), "out.obj.gz: writing compressed meshes is not supported"));
  }
  CHECK(!fs::exists(dir.file("out.obj.gz")));
  CHECK(contains(read_error(dir.file("x.ply.bz2")), "unsupported format '.ply.bz2'"));
  CHECK(contains(read_error(dir.file("x.ply.bz2")), "decompress the file first"));
  CHECK(contains(read_error(dir.file("x.abc.gz")), "unsupported format '.abc.gz' (supported: .obj, .off, .ply, .stl"));
}

TEST_CASE("attributes: OBJ colours, UVs and normals are carried; normals recomputed") {
  TempDir dir;
  // A unit square in z = 0 with deliberately wrong normals (1 0 0).
  write_bytes(dir.file("c.obj"),
              "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\nv 0 1 0 0.5 0.5 0.5\n"
              "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 1 0 0\n"
              "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n");
  const kappa::LoadedMesh lm = kappa::read_mesh(dir.file("c.obj"));
  const kappa::VertexAttributes& a = lm.attributes;
  REQUIRE(a.colour.size() == 4);
  CHECK(a.colour[1] == Vec3(0, 1, 0));
  REQUIRE(a.uv.size() == 4);
  CHECK(a.uv[2] == std::array<double, 2>{1, 1});
  CHECK(a.normals);
  CHECK(a.dropped.empty());
  CHECK(a.names() == "colours, UVs, normals");

  // Moved positions (as an optimisation would), written as OBJ and PLY, read back.
  std::vector<Vec3> moved = lm.mesh.positions();
  for (Vec3& p : moved) p = Vec3(p.x(), 0.0, p.y());  // the square now lies in y = 0
  for (const char* name : {"r.obj", "r.ply"}) {
    CAPTURE(name);
    kappa::write_mesh(dir.file(name), lm.mesh, moved, {}, a);
    CHECK(kappa::attributes_not_written(dir.file(name), a).empty());
    const kappa::LoadedMesh back = kappa::read_mesh(dir.file(name));
    REQUIRE(back.attributes.colour.size() == 4);
    for (int v = 0; v < 4; ++v) CHECK((back.attributes.colour[v] - a.colour[v]).cwiseAbs().maxCoeff() < 0.51 / 255);
    REQUIRE(back.attributes.uv.size() == 4);
    for (int v = 0; v < 4; ++v) CHECK(back.attributes.uv[v] == a.uv[v]);
    CHECK(back.attributes.normals);
    CHECK(back.attributes.dropped.empty());
    check_same(back.mesh, lm.mesh, 2.0);  // connectivity unchanged
  }
  // The written normals are those of the moved square (0 -1 0), not the input's.
  const std::string obj = read_bytes(dir.file("r.obj"));
  std::istringstream lines(obj);
  std::string l;
  int normals = 0;
  while (std::getline(lines, l))
    if (l.rfind("vn ", 0) == 0) {
      std::istringstream ls(l.substr(3));
      Vec3 n;
      ls >> n.x() >> n.y() >> n.z();
      CHECK((n - Vec3(0, -1, 0)).norm() < 1e-12);
      ++normals;
    }
  CHECK(normals == 4);
  CHECK(contains(obj, "f 1/1/1 2/2/2 3/3/3\n"));
  const kappa::LoadedMesh ply = kappa::read_mesh(dir.file("r.ply"));
  const kappa::Field* ny = ply.fields.find_vertex("ny");
  REQUIRE(ny);
  for (double y : ny->values) CHECK(y == doctest::Approx(-1.0));

  // Formats without attributes say so.
  CHECK(kappa::attributes_not_written(dir.file("r.stl"), a) == "colours, UVs, normals");
  CHECK(kappa::attributes_not_written(dir.file("r.off"), a) == "colours, UVs, normals");
  CHECK(kappa::attributes_not_written(dir.file("r.off"), {}).empty());
}

TEST_CASE("attributes: what cannot be carried is named") {
  TempDir dir;
  // A seam: vertex 1 has two different texture coordinates; groups and materials.
  write_bytes(dir.file("seam.obj"),
              "mtllib m.mtl\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0.5 0.5\n"
              "usemtl a\nf 1/1 2/2 3/3\nf 1/4 3/3 4/1\n");
  kappa::LoadedMesh lm = kappa::read_mesh(dir.file("seam.obj"));
  CHECK(lm.attributes.uv.empty());
  REQUIRE(lm.attributes.dropped.size() == 3);
  CHECK(contains(lm.attributes.dropped[0], "UVs (a vertex has several texture coordinates: a seam)"));
  CHECK(lm.attributes.dropped[1] == "groups and objects (g/o)");
  CHECK(lm.attributes.dropped[2] == "materials (mtllib/usemtl)");
  // Colours on some vertices only; a vt index without its record.
  write_bytes(dir.file("some.obj"), "v 0 0 0 1 0 0\nv 1 0 0\nv 1 1 0\nf 1/1 2/1 3/1\n");
  lm = kappa::read_mesh(dir.file("some.obj"));
  CHECK(lm.attributes.colour.empty());
  REQUIRE(lm.attributes.dropped.size() == 2);
  CHECK(contains(lm.attributes.dropped[0], "colours (only some v records have r g b)"));
  CHECK(contains(lm.attributes.dropped[1], "UVs (a face refers to a vt record the file does not have)"));
  // PLY: uchar colours scaled, float UVs, other properties named.
  write_bytes(dir.file("c.ply"),
              "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
              "property uchar red\nproperty uchar green\nproperty uchar blue\nproperty float confidence\n"
              "property float u\nproperty float v\n"
              "element face 1\nproperty list uchar int vertex_indices\nproperty uchar flags\nend_header\n"
              "0 0 0 255 0 51 1 0 0\n1 0 0 0 255 0 1 1 0\n0 1 0 0 0 255 1 0 1\n3 0 1 2 7\n");
  lm = kappa::read_mesh(dir.file("c.ply"));
  REQUIRE(lm.attributes.colour.size() == 3);
  CHECK(lm.attributes.colour[0] == Vec3(1, 0, 0.2));
  REQUIRE(lm.attributes.uv.size() == 3);
  CHECK(lm.attributes.uv[2] == std::array<double, 2>{0, 1});
  CHECK(!lm.attributes.normals);
  REQUIRE(lm.attributes.dropped.size() == 2);
  CHECK(lm.attributes.dropped[0] == "vertex properties confidence");
  CHECK(lm.attributes.dropped[1] == "face properties flags");
  // STL and OFF inputs have none.
  kappa::write_mesh(dir.file("c.off"), lm.mesh);
  CHECK(kappa::read_mesh(dir.file("c.off")).attributes.empty());
}
