// Tests of the software renderer, the colour maps, PNG output and the SVG plot writer.
#include <doctest/doctest.h>

#include <kappa/testing/analytic.h>
#include <kappa/error.h>
#include <kappa/render.h>
#include <kappa/svg_plot.h>

#include <Eigen/Geometry>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <numbers>

using namespace kappa;

namespace {
using kappa::test::uv_sphere;

Vec3 centroid(const PolygonSoup& s, int f) {
  Vec3 c = Vec3::Zero();
  for (int i = s.face_offsets[f]; i < s.face_offsets[f + 1]; ++i) c += s.points[s.face_vertices[i]];
  return c / (s.face_offsets[f + 1] - s.face_offsets[f]);
}

std::array<int, 3> pixel(const Image& im, int x, int y) {
  const unsigned char* p = &im.rgb[3 * (static_cast<size_t>(y) * im.width + x)];
  return {p[0], p[1], p[2]};
}

bool is(const Image& im, int x, int y, std::array<unsigned char, 3> c) {
  const auto p = pixel(im, x, y);
  return p[0] == c[0] && p[1] == c[1] && p[2] == c[2];
}

// Bounding box of the non-background pixels with x < x_end.
struct Box {
  int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1;
  double cx() const { return 0.5 * (x0 + x1 + 1); }
  double cy() const { return 0.5 * (y0 + y1 + 1); }
};
Box foreground(const Image& im, int x_end, std::array<unsigned char, 3> bg) {
  Box b;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < x_end; ++x)
      if (!is(im, x, y, bg)) b.x0 = std::min(b.x0, x), b.x1 = std::max(b.x1, x), b.y0 = std::min(b.y0, y),
                             b.y1 = std::max(b.y1, y);
  return b;
}

std::vector<double> z_sign_field(const PolygonSoup& s) {
  std::vector<double> f;
  for (const Vec3& p : s.points) f.push_back(p.z() > 0 ? 1.0 : 0.0);
  return f;
}

size_t count(const std::string& hay, const std::string& needle) {
  size_t n = 0;
  for (size_t p = hay.find(needle); p != std::string::npos; p = hay.find(needle, p + 1)) ++n;
  return n;
}

}  // namespace

TEST_CASE("uv_sphere test generator winds outwards") {
  const PolygonSoup s = uv_sphere();
  CHECK(s.num_faces() == 32 * 15);
  for (int f = 0; f < s.num_faces(); ++f) {
    const int a = s.face_offsets[f];
    const Vec3 n = (s.points[s.face_vertices[a + 1]] - s.points[s.face_vertices[a]])
                       .cross(s.points[s.face_vertices[a + 2]] - s.points[s.face_vertices[a]]);
    REQUIRE(n.dot(centroid(s, f)) > 0);
  }
}

TEST_CASE("colour maps") {
  using C = std::array<unsigned char, 3>;
  const C v0 = colormap_rgb(ColorMap::viridis, 0.0), v1 = colormap_rgb(ColorMap::viridis, 1.0);
  for (int c = 0; c < 3; ++c) {
    CHECK(std::abs(v0[c] - C{68, 1, 84}[c]) <= 2);
    CHECK(std::abs(v1[c] - C{253, 231, 37}[c]) <= 2);
  }
  // Mid viridis is the teal #21918c of matplotlib, up to the interpolation.
  const C vm = colormap_rgb(ColorMap::viridis, 0.5);
  CHECK(std::abs(vm[0] - 0x21) <= 6);
  CHECK(std::abs(vm[1] - 0x91) <= 6);
  CHECK(std::abs(vm[2] - 0x8c) <= 6);
  const C g = colormap_rgb(ColorMap::green_red, 0.0), y = colormap_rgb(ColorMap::green_red, 0.5),
          r = colormap_rgb(ColorMap::green_red, 1.0);
  CHECK(g[1] > 120);
  CHECK(g[0] < 20);
  CHECK(y[0] > 200);
  CHECK(y[1] > 200);
  CHECK(y[2] < 40);
  CHECK(r[0] > 180);
  CHECK(r[1] < 20);
  // Clamping and NaN.
  CHECK(colormap_rgb(ColorMap::green_red, -3.0) == g);
  CHECK(colormap_rgb(ColorMap::green_red, 7.0) == r);
  CHECK(colormap_rgb(ColorMap::viridis, std::nan("")) == v0);
}

TEST_CASE("render_mesh: sphere, per-vertex field, front view") {
  const PolygonSoup s = uv_sphere();
  const std::vector<double> field = z_sign_field(s);
  RenderOptions o;
  o.width = 320, o.height = 240, o.view = "front", o.field_name = "z_sign";
  const Image im = render_mesh(s, field, false, o);
  REQUIRE(im.width == 320);
  REQUIRE(im.height == 240);
  REQUIRE(im.rgb.size() == 320u * 240u * 3u);

  // Corners are background.
  for (auto [x, y] : {std::pair{0, 0}, {319, 0}, {0, 239}, {319, 239}}) CHECK(is(im, x, y, o.background));

  // The sphere sits in the left part (the bar takes the right), as a disc filling the
  // height minus the 6% margins: 240 * 0.88 = 211 pixels across.
  const Box b = foreground(im, 240, o.background);
  CHECK(b.y1 - b.y0 + 1 == doctest::Approx(211).epsilon(0.02));
  CHECK(b.x1 - b.x0 + 1 == doctest::Approx(b.y1 - b.y0 + 1).epsilon(0.02));
  CHECK(b.cy() == doctest::Approx(120).epsilon(0.01));
  CHECK(b.cx() < 150);  // centred in the area left of the colour bar
  CHECK(b.cx() > 120);
  const double R = 0.5 * (b.y1 - b.y0 + 1);

  const auto lower = pixel(im, int(b.cx()), int(b.cy() + 0.5 * R));
  const auto upper = pixel(im, int(b.cx()), int(b.cy() - 0.5 * R));
  CHECK(lower[1] > lower[0]);  // green low values below the equator
  CHECK(upper[0] > upper[1]);  // red high values above
  // Lambert: near the limb facing away from the light (upper left) it is darker.
  const auto limb = pixel(im, int(b.cx() + 0.9 * R), int(b.cy() - 0.3 * R));
  const auto centre = pixel(im, int(b.cx() - 0.1 * R), int(b.cy() - 0.3 * R));
  CHECK(limb[0] + 20 < centre[0]);

  // Colour bar: red strip at the top, green at the bottom, dark label pixels.
  bool red_top = false, green_bottom = false;
  int ink = 0;
  for (int x = 240; x < 320; ++x) {
    const auto t = pixel(im, x, int(0.18 * 240) + 2), u = pixel(im, x, int(0.82 * 240) - 3);
    red_top |= t[0] > 180 && t[1] < 40;
    green_bottom |= u[1] > 140 && u[0] < 30;
    for (int y = 0; y < 240; ++y) {
      const auto p = pixel(im, x, y);
      ink += p[0] < 60 && p[1] < 60 && p[2] < 60;
    }
  }
  CHECK(red_top);
  CHECK(green_bottom);
  CHECK(ink > 100);

  // Deterministic: identical bytes on a second run.
  CHECK(render_mesh(s, field, false, o).rgb == im.rgb);
}

TEST_CASE("render_mesh: views") {
  const PolygonSoup s = uv_sphere();
  const std::vector<double> field = z_sign_field(s);
  RenderOptions o;
  o.width = 160, o.height = 120, o.color_bar = false;
  o.view = "top";
  Image im = render_mesh(s, field, false, o);
  auto c = pixel(im, 80, 60);
  CHECK(c[0] > 150);  // looking down at the red upper hemisphere
  CHECK(c[1] < 60);
  o.view = "bottom";
  im = render_mesh(s, field, false, o);
  c = pixel(im, 80, 60);
  CHECK(c[1] > 100);
  CHECK(c[0] < 30);
  // Named views equal their angles.
  o.view = "right";
  const Image right = render_mesh(s, field, false, o);
  o.view = " 90 , 0 ";
  CHECK(render_mesh(s, field, false, o).rgb == right.rgb);
  // A field varying with x: red on the right of the front view, all red from the right.
  std::vector<double> fx;
  for (const Vec3& p : s.points) fx.push_back(p.x());
  o.view = "right";
  c = pixel(render_mesh(s, fx, false, o), 80, 60);
  CHECK(c[0] > 150);
  CHECK(c[1] < 60);
  o.view = "front";
  const Image front = render_mesh(s, fx, false, o);
  CHECK(pixel(front, 110, 60)[0] > pixel(front, 110, 60)[1]);
  CHECK(pixel(front, 50, 60)[1] > pixel(front, 50, 60)[0]);
  o.view = "sideways";
  CHECK_THROWS_AS(render_mesh(s, field, false, o), InputError);
  o.view = "10,20,30";
  CHECK_THROWS_AS(render_mesh(s, field, false, o), InputError);
}

TEST_CASE("render_mesh: per-face field, flat shading, NaN, edges") {
  const PolygonSoup s = uv_sphere();
  std::vector<double> field;
  for (int f = 0; f < s.num_faces(); ++f) {
    const Vec3 c = centroid(s, f);
    field.push_back(c.z() > 0.8 ? std::nan("") : c.x() > 0 ? 5.0 : -5.0);
  }
  RenderOptions o;
  o.width = 200, o.height = 200, o.view = "front", o.shading = Shading::flat, o.color_bar = false;
  const Image im = render_mesh(s, field, true, o);
  const auto left = pixel(im, 70, 110), right = pixel(im, 130, 110), top = pixel(im, 100, 22);
  CHECK(left[1] > left[0]);    // x < 0: the low value, green
  CHECK(right[0] > right[1]);  // x > 0: red
  CHECK(top[0] == top[1]);     // NaN cap: grey
  CHECK(top[1] == top[2]);
  CHECK(top[0] > 20);
  CHECK(top[0] < 110);

  // Edges: grey-dark line pixels appear inside the disc only when asked for.
  auto dark_grey = [&](const Image& img) {
    int n = 0;
    for (int y = 40; y < 180; ++y)
      for (int x = 40; x < 160; ++x) {
        const auto p = pixel(img, x, y);
        n += p[0] < 90 && std::abs(p[0] - p[1]) < 12 && std::abs(p[1] - p[2]) < 12;
      }
    return n;
  };
  CHECK(dark_grey(im) == 0);
  o.draw_edges = true;
  const Image edged = render_mesh(s, field, true, o);
  CHECK(dark_grey(edged) > 500);

  // Explicit range: with [-5, 15] the value 5 is the middle, yellow.
  o.draw_edges = false;
  o.range_min = -5.0, o.range_max = 15.0;
  const auto mid = pixel(render_mesh(s, field, true, o), 130, 110);
  CHECK(mid[0] > 100);
  CHECK(mid[1] > 100);
  CHECK(mid[2] < 30);
}

TEST_CASE("render_mesh: errors and edge cases") {
  PolygonSoup s = uv_sphere(5, 8);
  RenderOptions o;
  o.width = 64, o.height = 48;
  std::vector<double> wrong(s.points.size() + 1, 0.0);
  CHECK_THROWS_AS(render_mesh(s, wrong, false, o), InputError);
  CHECK_THROWS_AS(render_mesh(s, wrong, true, o), InputError);
  o.range_min = 2.0, o.range_max = 1.0;
  std::vector<double> ok(s.points.size(), 0.0);
  CHECK_THROWS_AS(render_mesh(s, ok, false, o), InputError);
  o.range_min.reset(), o.range_max.reset();
  o.width = 0;
  CHECK_THROWS_AS(render_mesh(s, {}, false, o), InputError);
  o.width = 64;
  PolygonSoup bad = s;
  bad.face_vertices[4] = 1000;
  CHECK_THROWS_AS(render_mesh(bad, {}, false, o), InputError);

  // No field: uniform grey (r == g == b) and no colour bar; empty mesh: background only.
  const Image grey = render_mesh(s, {}, false, o);
  const auto c = pixel(grey, 32, 24);
  CHECK(c[0] == c[1]);
  CHECK(c[1] == c[2]);
  CHECK(c[0] > 100);
  PolygonSoup empty;
  o.background = {10, 20, 30};
  const Image bg = render_mesh(empty, {}, false, o);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x) REQUIRE(is(bg, x, y, o.background));
}

TEST_CASE("write_png") {
  const PolygonSoup s = uv_sphere();
  RenderOptions o;
  o.width = 123, o.height = 77, o.view = "iso";
  const Image im = render_mesh(s, z_sign_field(s), false, o);
  const std::string path = "/tmp/kappa_test_render_" + std::to_string(::getpid()) + ".png";
  write_png(path, im);
  std::ifstream in(path, std::ios::binary);
  const std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  REQUIRE(bytes.size() > 33);
  const unsigned char sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  for (int i = 0; i < 8; ++i) CHECK(bytes[i] == sig[i]);
  CHECK(std::string(bytes.begin() + 12, bytes.begin() + 16) == "IHDR");
  auto be32 = [&](int at) {
    return (uint32_t(bytes[at]) << 24) | (uint32_t(bytes[at + 1]) << 16) | (uint32_t(bytes[at + 2]) << 8) | bytes[at + 3];
  };
  CHECK(be32(16) == 123u);
  CHECK(be32(20) == 77u);
  CHECK(bytes[24] == 8);  // bit depth
  CHECK(bytes[25] == 2);  // colour type RGB
  for (const auto& e : std::filesystem::directory_iterator("/tmp"))  // no temporary left behind
    CHECK(e.path().string().find(path + ".tmp") == std::string::npos);
  std::filesystem::remove(path);
  CHECK_THROWS_AS(write_png("/nonexistent-dir-kappa/x.png", im), InputError);
  CHECK_THROWS_AS(write_png(path, Image{}), InputError);
}

TEST_CASE("svg_line_plot") {
  PlotOptions o;
  o.title = "Energy per class";
  o.x_label = "iteration";
  o.y_label = "energy";
  o.log_y = true;
  Series a{"planarity", {0, 1, 2, 3}, {10.0, 1.0, 0.1, 0.002}, ""};
  Series b{"fairness <smooth>", {0, 1, 2, 3}, {5.0, 0.0, 0.5, 0.05}, "#ff0000"};
  const std::string svg = svg_line_plot(o, {a, b});
  CHECK(svg.rfind("<svg xmlns=\"http://www.w3.org/2000/svg\"", 0) == 0);
  CHECK(count(svg, "<path") == 2);
  CHECK(count(svg, "http") == 1);
  CHECK(count(svg, "planarity") >= 1);
  CHECK(svg.find("fairness &lt;smooth&gt;") != std::string::npos);
  CHECK(svg.find("<smooth>") == std::string::npos);
  CHECK(svg.find("Energy per class") != std::string::npos);
  CHECK(svg.find(">iteration<") != std::string::npos);
  CHECK(svg.find("#ff0000") != std::string::npos);
  // Decades from 1e-3 to 1e1.
  for (const char* d : {">-3</tspan>", ">-2</tspan>", ">-1</tspan>", ">0</tspan>", ">1</tspan>"})
    CHECK(svg.find(d) != std::string::npos);
  CHECK(svg.find(">-4</tspan>") == std::string::npos);
  CHECK(svg.find(">2</tspan>") == std::string::npos);
  // The zero of series b is left out on the log axis: 3 points -> "M" + 2 " L".
  const size_t pb = svg.find("<path", svg.find("<path") + 1);
  const std::string path_b = svg.substr(pb, svg.find("/path>", pb) - pb);
  CHECK(count(path_b, " L") == 2);
  CHECK(svg.find("</svg>") != std::string::npos);

  // Linear axes: x from 0 to 3 on steps of 1, y from 0 to 10 on steps of 2.
  o.log_y = false;
  const std::string lin = svg_line_plot(o, {a});
  CHECK(lin.find("\"middle\">3</text>") != std::string::npos);  // x tick labels are centred
  CHECK(lin.find("\"middle\">4</text>") == std::string::npos);
  CHECK(lin.find("\"end\">10</text>") != std::string::npos);     // y tick labels end at the axis
  CHECK(lin.find(">0.5</text>") == std::string::npos);
  CHECK(lin.find(">8</text>") != std::string::npos);
  CHECK(lin.find(">10</text>") != std::string::npos);
  CHECK(lin.find(">12</text>") == std::string::npos);
  CHECK(count(lin, "<path") == 1);

  Series bad{"bad", {0, 1}, {1}, ""};
  CHECK_THROWS_AS(svg_line_plot(o, {bad}), InputError);
}
