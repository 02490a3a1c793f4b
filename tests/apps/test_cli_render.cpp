// `kappa render` end to end: a PLY sphere with a field 0 on its lower and 1 on its upper
// half renders green below and red above, at the requested size, identically twice;
// bad input gives one error, a non-zero exit and leaves an existing output alone.
#include <doctest/doctest.h>

#include <kappa/testing/analytic.h>
#include <kappa/mesh_io.h>

#include "cli_run.h"

#include <cmath>
#include <numbers>

// In the namespace of cli_run.h, not `using namespace`: a unity batch of the suite also
// holds the files of tests/support/cli.h, whose names (TempDir, read_text, ...) would clash.
namespace kappa::cli_test {

namespace {

Mesh uv_sphere() { return Mesh::build(kappa::test::uv_sphere(), "sphere"); }

// Writes the sphere with a vertex field "half" and a face field "face_half" (0 below
// the equator, 1 above).
void write_sphere(const std::filesystem::path& path) {
  const Mesh m = uv_sphere();
  Fields f;
  std::vector<double> v, fv;
  for (const Vec3& p : m.positions()) v.push_back(p.z() > 0 ? 1.0 : 0.0);
  const PolygonSoup s = m.soup();
  for (int k = 0; k < s.num_faces(); ++k) {
    double z = 0;
    for (int i = s.face_offsets[k]; i < s.face_offsets[k + 1]; ++i) z += s.points[s.face_vertices[i]].z();
    fv.push_back(z > 0 ? 1.0 : 0.0);
  }
  f.add_vertex("half", v);
  f.add_face("face_half", fv);
  write_mesh(path.string(), m, f);
}

bool white(std::array<int, 3> c) { return c[0] == 255 && c[1] == 255 && c[2] == 255; }

// The sphere's silhouette in the left part of the image (the colour bar is at the right)
// and the pixels a quarter of its height below its top and above its bottom.
struct Halves {
  std::array<int, 3> upper{}, lower{};
  int height = 0;
};
Halves halves(const Png& im) {
  int x0 = im.width, x1 = -1, y0 = im.height, y1 = -1;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width * 3 / 4; ++x)
      if (!white(im.at(x, y))) x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
  Halves h;
  if (x1 < 0) return h;
  const int cx = (x0 + x1) / 2, q = (y1 - y0) / 4;
  h.upper = im.at(cx, y0 + q), h.lower = im.at(cx, y1 - q);
  h.height = y1 - y0 + 1;
  return h;
}

bool reddish(std::array<int, 3> c) { return c[0] > 100 && c[0] > 2 * c[1] && c[0] > 2 * c[2]; }
bool greenish(std::array<int, 3> c) { return c[1] > 80 && c[1] > 2 * c[0] && c[1] > 2 * c[2]; }

}  // namespace

TEST_CASE("kappa render: a half-0/half-1 vertex field is green below and red above, deterministically") {
  TempDir t("render");
  write_sphere(t / "sphere.ply");
  for (const char* shading : {"", " --flat"}) {
    CAPTURE(shading);
    const auto r = run_kappa("render " + shell_quote(t / "sphere.ply") + " --field half --view front --size 320x240" +
                             shading + " -o " + shell_quote(t / "a.png"));
    REQUIRE_MESSAGE(r.status == 0, r.output);
    CHECK(r.output.find("a.png") != std::string::npos);
    const Png im = read_png(t / "a.png");
    REQUIRE(im.width == 320);
    REQUIRE(im.height == 240);
    const Halves h = halves(im);
    CHECK(h.height > 150);  // the fit leaves a 6% margin: about 240 * 0.88
    CHECK_MESSAGE(reddish(h.upper), h.upper[0], " ", h.upper[1], " ", h.upper[2]);
    CHECK_MESSAGE(greenish(h.lower), h.lower[0], " ", h.lower[1], " ", h.lower[2]);
    // The colour bar at the right: red at its top, green at its bottom.
    bool bar_red = false, bar_green = false;
    for (int x = im.width * 3 / 4; x < im.width; ++x) {
      bar_red |= reddish(im.at(x, static_cast<int>(0.19 * im.height)));
      bar_green |= greenish(im.at(x, static_cast<int>(0.81 * im.height)));
    }
    CHECK(bar_red);
    CHECK(bar_green);
    // Same input, same bytes.
    const auto r2 = run_kappa("render " + shell_quote(t / "sphere.ply") + " --field half --view front --size 320x240" +
                              shading + " -o " + shell_quote(t / "b.png"));
    REQUIRE(r2.status == 0);
    CHECK(read_text(t / "a.png") == read_text(t / "b.png"));
  }
}

TEST_CASE("kappa render: face fields, viridis, view and edges options") {
  TempDir t("render_face");
  write_sphere(t / "sphere.ply");
  auto r = run_kappa("render " + shell_quote(t / "sphere.ply") + " --field face_half --view front --size 300x300 -o " +
                     shell_quote(t / "f.png"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  Halves h = halves(read_png(t / "f.png"));
  CHECK(reddish(h.upper));
  CHECK(greenish(h.lower));
  // Viridis: 1 is yellow (high red and green), 0 is dark purple (blue above green).
  r = run_kappa("render " + shell_quote(t / "sphere.ply") +
                " --field half --colormap viridis --edges --view 0,0 --size 300x300 -o " + shell_quote(t / "v.png"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  h = halves(read_png(t / "v.png"));
  CHECK(h.upper[0] > h.upper[2]);
  CHECK(h.upper[1] > h.upper[2]);
  CHECK(h.lower[2] > h.lower[1]);
  // From the top the sphere shows only its upper, red half.
  r = run_kappa("render " + shell_quote(t / "sphere.ply") + " --field half --view top --size 300x300 -o " +
                shell_quote(t / "top.png"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  h = halves(read_png(t / "top.png"));
  CHECK(reddish(h.upper));
  CHECK(reddish(h.lower));
  // --range pins the colours: with [1, 2] both halves are at the low end, green.
  r = run_kappa("render " + shell_quote(t / "sphere.ply") + " --field half --range 1,2 --view front --size 300x300 -o " +
                shell_quote(t / "r.png"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  h = halves(read_png(t / "r.png"));
  CHECK(greenish(h.upper));
  CHECK(greenish(h.lower));
}

TEST_CASE("kappa render: bad input is one error, a non-zero exit, and no output") {
  TempDir t("render_bad");
  write_sphere(t / "sphere.ply");
  {
    std::ofstream keep(t / "keep.png");
    keep << "previous";
  }
  const std::string in = shell_quote(t / "sphere.ply"), out = " -o " + shell_quote(t / "keep.png");
  auto r = run_kappa("render " + in + " --field nope" + out);
  CHECK(r.status != 0);
  CHECK(r.output.find("no field 'nope'") != std::string::npos);
  CHECK(r.output.find("half (vertex)") != std::string::npos);
  CHECK(r.output.find("face_half (face)") != std::string::npos);
  for (const char* bad : {" --size 300", " --size 0x10", " --size 10xabc", " --range 2,1", " --range 1",
                          " --colormap jet", " --view sideways"}) {
    CAPTURE(bad);
    r = run_kappa("render " + in + " --field half" + bad + out);
    CHECK(r.status != 0);
    CHECK(r.output.find("error") != std::string::npos);
  }
  r = run_kappa("render " + shell_quote(t / "missing.ply") + out);
  CHECK(r.status != 0);
  CHECK(read_text(t / "keep.png") == "previous");
  // An OBJ has no fields.
  write_mesh((t / "sphere.obj").string(), uv_sphere());
  r = run_kappa("render " + shell_quote(t / "sphere.obj") + " --field half -o " + shell_quote(t / "o.png"));
  CHECK(r.status != 0);
  CHECK(r.output.find("available: none") != std::string::npos);
  CHECK(!std::filesystem::exists(t / "o.png"));
  // Without a field: a grey mesh, no bar.
  r = run_kappa("render " + shell_quote(t / "sphere.obj") + " --size 200x100 -o " + shell_quote(t / "o.png"));
  REQUIRE_MESSAGE(r.status == 0, r.output);
  const Png im = read_png(t / "o.png");
  CHECK(im.width == 200);
  CHECK(im.height == 100);
  const Halves h = halves(im);
  CHECK(std::abs(h.upper[0] - h.upper[1]) < 8);
  CHECK(std::abs(h.upper[1] - h.upper[2]) < 8);
}

}  // namespace kappa::cli_test
