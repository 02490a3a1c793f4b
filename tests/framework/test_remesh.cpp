// remesh_isotropic (framework/src/mesh/remesh.cpp): topology kept, edge lengths near the
// target, no flipped faces, a fixed boundary, specks collapsed, bad input refused.
#include <kappa/error.h>
#include <kappa/generate.h>
#include <kappa/geometry.h>
#include <kappa/mesh_io.h>
#include <kappa/remesh.h>
#include <kappa/test_meshes.h>
#include <kappa/testing/meshes.h>
#include <kappa/testing/shared_data.h>

#include <doctest/doctest.h>

#include "mesh_topology.h"

#include <cmath>
#include <map>
#include <utility>

using namespace kappa;

namespace {

Mesh perturbed_sphere(int subdivisions, double perturb) {
  return test::generated("sphere", {{"subdivisions", subdivisions}}, perturb, false, "random", 7);
}

// Faces whose normal points inwards on a star-shaped closed surface about the origin.
int inward_faces(const Mesh& m) {
  int n = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const auto fv = m.face_vertices(f);
    const Vec3 c = (m.position(fv[0]) + m.position(fv[1]) + m.position(fv[2])) / 3.0;
    n += face_vector_area2(m, m.positions().data(), f).dot(c) <= 0;
  }
  return n;
}

double fraction_within(const Mesh& m, double lo, double hi) {
  int in = 0;
  for (int e = 0; e < m.num_edges(); ++e) {
    const double l = (m.position(m.to(2 * e)) - m.position(m.from(2 * e))).norm();
    in += l >= lo && l <= hi;
  }
  return static_cast<double>(in) / m.num_edges();
}

}  // namespace

TEST_CASE("remesh_isotropic: a perturbed sphere stays a closed manifold sphere with edges near L") {
  const Mesh input = perturbed_sphere(3, 0.02);  // 642 vertices
  for (const double scale : {0.5, 1.0, 2.0}) {
    CAPTURE(scale);
    const double L = scale * mean_edge_length(input, input.positions().data());
    RemeshStats stats;
    const Mesh out = remesh_isotropic(input, input.positions(), {L, 5, 0.5}, &stats);
    CHECK(out.boundary_loops().empty());
    CHECK(test::euler_characteristic(out) == 2);
    CHECK(inward_faces(out) == 0);
    // Most edges within [4/5 L, 4/3 L] (the scheme's band; a few sit just outside it).
    CHECK(fraction_within(out, 0.8 * L * 0.999, 4.0 / 3.0 * L * 1.001) > 0.9);
    if (scale < 1) CHECK(stats.splits > 0);
    if (scale > 1) CHECK(stats.collapses > 0);
    // Vertex count follows the area: about A / (sqrt(3)/4 L^2) / 2 vertices.
    const double expected = 4 * M_PI / (std::sqrt(3.0) / 4 * L * L) / 2;
    CHECK(out.num_vertices() > 0.6 * expected);
    CHECK(out.num_vertices() < 1.4 * expected);
    // Still on the unit sphere within the perturbation.
    for (const Vec3& p : out.positions()) CHECK(std::abs(p.norm() - 1.0) < 0.05);
  }
}

TEST_CASE("remesh_isotropic: a speck of tiny faces is collapsed away") {
  Mesh input = perturbed_sphere(3, 0.0);
  std::vector<Vec3> p = input.positions();
  // Shrink the vertices near the north pole into a speck of 1e-5 of their size.
  const Vec3 pole(0, 0, 1);
  int shrunk = 0;
  for (Vec3& x : p)
    if ((x - pole).norm() < 0.3) {
      x = pole + 1e-5 * (x - pole);
      ++shrunk;
    }
  REQUIRE(shrunk > 5);
  const double L = mean_edge_length(input, input.positions().data());
  const Mesh out = remesh_isotropic(input, p, {L, 5, 0.5});
  CHECK(test::euler_characteristic(out) == 2);
  double shortest = INFINITY;
  for (int e = 0; e < out.num_edges(); ++e)
    shortest = std::min(shortest, (out.position(out.to(2 * e)) - out.position(out.from(2 * e))).norm());
  CHECK(shortest > 0.05 * L);
}

TEST_CASE("remesh_isotropic: the boundary of an open mesh stays fixed") {
  const Mesh input = Mesh::build(test_meshes::grid(8, false, [](double x, double y) { return 0.1 * x * y; }));
  std::map<std::pair<double, double>, Vec3> boundary;
  int boundary_edges = 0;
  for (int v = 0; v < input.num_vertices(); ++v)
    if (input.is_boundary_vertex(v)) boundary[{input.position(v).x(), input.position(v).y()}] = input.position(v);
  for (int e = 0; e < input.num_edges(); ++e) boundary_edges += input.is_boundary_edge(e);
  for (const double scale : {0.5, 2.0}) {
    CAPTURE(scale);
    const double L = scale * mean_edge_length(input, input.positions().data());
    const Mesh out = remesh_isotropic(input, input.positions(), {L, 5, 0.5});
    CHECK(test::euler_characteristic(out) == 1);
    REQUIRE(out.boundary_loops().size() == 1);
    CHECK(out.boundary_loops()[0].size() == boundary.size());
    int out_boundary_edges = 0;
    for (int e = 0; e < out.num_edges(); ++e) out_boundary_edges += out.is_boundary_edge(e);
    CHECK(out_boundary_edges == boundary_edges);
    for (int v = 0; v < out.num_vertices(); ++v) {
      if (!out.is_boundary_vertex(v)) continue;
      const auto it = boundary.find({out.position(v).x(), out.position(v).y()});
      REQUIRE(it != boundary.end());
      CHECK(it->second == out.position(v));  // bit for bit
    }
    // Every face keeps facing +z (the surface is a graph over the plane).
    for (int f = 0; f < out.num_faces(); ++f) CHECK(face_vector_area2(out, out.positions().data(), f).z() > 0);
  }
}

TEST_CASE("remesh_isotropic: bad input is refused") {
  const Mesh tri = Mesh::build(test_meshes::bump_triangles());
  CHECK_THROWS_AS(remesh_isotropic(tri, tri.positions(), {0.0}), InputError);
  CHECK_THROWS_AS(remesh_isotropic(tri, tri.positions(), {NAN}), InputError);
  const Mesh quads = Mesh::build(test_meshes::bump_quads());
  CHECK_THROWS_WITH_AS(remesh_isotropic(quads, quads.positions(), {0.5}),
                       doctest::Contains("triangle mesh"), InputError);
}

// Splitting the edges a split has just made in the same pass chased a fan of slivers
// without end here at half the mean edge length (memory grew until the process was killed).
TEST_CASE("remesh_isotropic: decimated-knight at half, one and two mean edge lengths" *
          kappa::test::needs_shared("closed/decimated-knight.off")) {
  const Mesh input = read_mesh(kappa::test::shared_data("closed/decimated-knight.off")).mesh;
  const double mean = mean_edge_length(input, input.positions().data());
  int previous = 1 << 30;
  for (const double scale : {0.5, 1.0, 2.0}) {
    CAPTURE(scale);
    const Mesh out = remesh_isotropic(input, input.positions(), {scale * mean, 5, 0.5});
    CHECK(test::euler_characteristic(out) == 2);
    CHECK(out.boundary_loops().empty());
    CHECK(fraction_within(out, 0.8 * scale * mean * 0.999, 4.0 / 3.0 * scale * mean * 1.001) > 0.8);
    CHECK(out.num_vertices() < previous);
    previous = out.num_vertices();
  }
}
