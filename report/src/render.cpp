// Offscreen software renderer: orthographic camera, fan triangulation, z-buffered
// rasterisation at pixel centres with the top-left fill rule, 2x2 supersampling, a
// colour bar with a built-in 5x7 bitmap font, and PNG output through stb_image_write.
//
// Determinism: every pixel is written by exactly one task (the image is split into
// row bands; each band visits all triangles in input order), so the bytes do not
// depend on the number of threads or on scheduling.
#include <kappa/error.h>
#include <kappa/render.h>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace kappa {
namespace {

using Rgb = std::array<unsigned char, 3>;

constexpr Rgb kNoFieldColor{200, 200, 200};
constexpr Rgb kNanColor{105, 105, 105};
constexpr Rgb kEdgeColor{30, 30, 30};
constexpr double kAmbient = 0.35, kDiffuse = 0.65;

// ---------------------------------------------------------------------------------
// Camera

// Orthonormal camera frame: screen right, screen up, and `back` pointing from the
// scene towards the camera (right x up == back). Depth = p . back (larger is nearer).
struct Camera {
  Vec3 right, up, back;
};

Camera camera_from_angles(double az_deg, double el_deg) {
  const double az = az_deg * std::numbers::pi / 180.0, el = el_deg * std::numbers::pi / 180.0;
  Camera c;
  c.right = Vec3(std::cos(az), std::sin(az), 0.0);
  c.back = Vec3(std::sin(az) * std::cos(el), -std::cos(az) * std::cos(el), std::sin(el));
  c.up = c.back.cross(c.right).normalized();
  return c;
}

Camera parse_view(const std::string& view) {
  if (view == "iso") return camera_from_angles(45.0, 35.264389682754654);
  if (view == "front") return camera_from_angles(0.0, 0.0);
  if (view == "back") return camera_from_angles(180.0, 0.0);
  if (view == "right") return camera_from_angles(90.0, 0.0);
  if (view == "left") return camera_from_angles(-90.0, 0.0);
  if (view == "top") return camera_from_angles(0.0, 90.0);
  if (view == "bottom") return camera_from_angles(0.0, -90.0);
  double az = 0, el = 0;
  char tail = 0;
  if (std::sscanf(view.c_str(), " %lf , %lf %c", &az, &el, &tail) == 2 && std::isfinite(az) &&
      std::isfinite(el))
    return camera_from_angles(az, el);
  throw InputError(fmt::format(
      "render: unknown view '{}' (expected iso, front, back, left, right, top, bottom or 'az,el')",
      view));
}

// ---------------------------------------------------------------------------------
// 5x7 bitmap font. Each glyph is 7 rows of 5 columns, '#' = ink. Lowercase letters
// are drawn as uppercase, except 'e' which has its own glyph (used by numbers).

struct Glyph {
  char c;
  const char* rows[7];
};

constexpr Glyph kFont[] = {
    {' ', {".....", ".....", ".....", ".....", ".....", ".....", "....."}},
    {'0', {".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."}},
    {'1', {"..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'2', {".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"}},
    {'3', {"#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."}},
    {'4', {"...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."}},
    {'5', {"#####", "#....", "####.", "....#", "....#", "#...#", ".###."}},
    {'6', {"..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."}},
    {'7', {"#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."}},
    {'8', {".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."}},
    {'9', {".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."}},
    {'A', {".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'B', {"####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."}},
    {'C', {".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."}},
    {'D', {"###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."}},
    {'E', {"#####", "#....", "#....", "####.", "#....", "#....", "#####"}},
    {'F', {"#####", "#....", "#....", "####.", "#....", "#....", "#...."}},
    {'G', {".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"}},
    {'H', {"#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"}},
    {'I', {".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."}},
    {'J', {"..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."}},
    {'K', {"#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"}},
    {'L', {"#....", "#....", "#....", "#....", "#....", "#....", "#####"}},
    {'M', {"#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"}},
    {'N', {"#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"}},
    {'O', {".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'P', {"####.", "#...#", "#...#", "####.", "#....", "#....", "#...."}},
    {'Q', {".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"}},
    {'R', {"####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"}},
    {'S', {".####", "#....", "#....", ".###.", "....#", "....#", "####."}},
    {'T', {"#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."}},
    {'U', {"#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."}},
    {'V', {"#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."}},
    {'W', {"#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."}},
    {'X', {"#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"}},
    {'Y', {"#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."}},
    {'Z', {"#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"}},
    {'e', {".....", ".....", ".###.", "#...#", "#####", "#....", ".###."}},
    {'.', {".....", ".....", ".....", ".....", ".....", ".##..", ".##.."}},
    {',', {".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."}},
    {'-', {".....", ".....", ".....", "#####", ".....", ".....", "....."}},
    {'+', {".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."}},
    {'_', {".....", ".....", ".....", ".....", ".....", ".....", "#####"}},
    {':', {".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."}},
    {'=', {".....", ".....", "#####", ".....", "#####", ".....", "....."}},
    {'/', {"....#", "...#.", "...#.", "..#..", ".#...", ".#...", "#...."}},
    {'(', {"...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."}},
    {')', {".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."}},
    {'?', {".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."}},
};

const Glyph& glyph(char c) {
  if (c >= 'a' && c <= 'z' && c != 'e') c = static_cast<char>(c - 'a' + 'A');
  for (const Glyph& g : kFont)
    if (g.c == c) return g;
  for (const Glyph& g : kFont)
    if (g.c == '?') return g;
  return kFont[0];
}

constexpr int kGlyphAdvance = 6;  // 5 columns + 1 spacing, in font pixels

int text_width(const std::string& s, int scale) {
  return s.empty() ? 0 : (static_cast<int>(s.size()) * kGlyphAdvance - 1) * scale;
}

// Image with clipped pixel writes.
struct Canvas {
  Image& img;
  void set(int x, int y, Rgb c) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
    unsigned char* p = &img.rgb[3 * (static_cast<size_t>(y) * img.width + x)];
    p[0] = c[0], p[1] = c[1], p[2] = c[2];
  }
  void fill(int x0, int y0, int x1, int y1, Rgb c) {  // [x0, x1) x [y0, y1)
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) set(x, y, c);
  }
  // `s` with its top-left corner at (x, y); every font pixel is scale x scale.
  void text(const std::string& s, int x, int y, int scale, Rgb c) {
    for (char ch : s) {
      const Glyph& g = glyph(ch);
      for (int r = 0; r < 7; ++r)
        for (int k = 0; k < 5; ++k)
          if (g.rows[r][k] == '#') fill(x + k * scale, y + r * scale, x + (k + 1) * scale,
                                        y + (r + 1) * scale, c);
      x += kGlyphAdvance * scale;
    }
  }
};

// ---------------------------------------------------------------------------------
// Colour bar

std::string bar_label(double v) {
  if (v == 0.0) return "0";  // also turns -0 into 0
  return fmt::format("{:.3g}", v);
}

struct BarLayout {
  bool shown = false;
  int panel_width = 0;  // pixels at the right reserved for the bar
  int scale = 1;
  std::string labels[3];  // max, mid, min
};

BarLayout layout_bar(const RenderOptions& o, bool have_range, double lo, double hi) {
  BarLayout b;
  if (!o.color_bar || !have_range) return b;
  b.scale = std::max(1, o.height / 300);
  b.labels[0] = bar_label(hi);
  b.labels[1] = bar_label(lo + 0.5 * (hi - lo));
  b.labels[2] = bar_label(lo);
  int label_w = 0;
  for (const auto& l : b.labels) label_w = std::max(label_w, text_width(l, b.scale));
  const int s = b.scale;
  b.panel_width = 6 * s + 12 * s + 3 * s + 3 * s + label_w + 6 * s;
  // Too small an image for a legible bar: leave it out rather than cover the mesh.
  b.shown = b.panel_width <= o.width / 2 && o.height >= 40;
  if (!b.shown) b.panel_width = 0;
  return b;
}

void draw_bar(Image& img, const BarLayout& b, const RenderOptions& o) {
  Canvas cv{img};
  const int s = b.scale;
  const Rgb bg = o.background;
  const double lum = 0.299 * bg[0] + 0.587 * bg[1] + 0.114 * bg[2];
  const Rgb ink = lum < 128 ? Rgb{235, 235, 235} : Rgb{20, 20, 20};
  const int x0 = img.width - b.panel_width + 6 * s, x1 = x0 + 12 * s;
  const int y0 = static_cast<int>(std::lround(0.18 * img.height));
  const int y1 = static_cast<int>(std::lround(0.82 * img.height));  // exclusive
  // Gradient: the top row is t = 1, the bottom row t = 0.
  for (int y = y0; y < y1; ++y) {
    const double t = y1 - 1 == y0 ? 0.5 : double(y1 - 1 - y) / double(y1 - 1 - y0);
    cv.fill(x0, y, x1, y + 1, colormap_rgb(o.colormap, t));
  }
  cv.fill(x0 - 1, y0 - 1, x1 + 1, y0, ink);  // frame
  cv.fill(x0 - 1, y1, x1 + 1, y1 + 1, ink);
  cv.fill(x0 - 1, y0, x0, y1, ink);
  cv.fill(x1, y0, x1 + 1, y1, ink);
  const int ticks[3] = {y0, (y0 + y1 - 1) / 2, y1 - 1};
  for (int i = 0; i < 3; ++i) {
    cv.fill(x1 + 1, ticks[i], x1 + 1 + 3 * s, ticks[i] + std::max(1, s / 2), ink);
    cv.text(b.labels[i], x1 + 1 + 3 * s + 3 * s, ticks[i] - (7 * s) / 2, s, ink);
  }
  if (!o.field_name.empty()) {
    std::string name = o.field_name;  // all uppercase: the font's 'e' is for numbers only
    for (char& ch : name)
      if (ch >= 'a' && ch <= 'z') ch = static_cast<char>(ch - 'a' + 'A');
    const int w = text_width(name, s);
    const int x = std::max(0, std::min(x0, img.width - 6 * s - w));
    cv.text(name, x, y0 - 7 * s - 6 * s, s, ink);
  }
}

// ---------------------------------------------------------------------------------
// Rasteriser

// One triangle of the fan of a polygon, in supersampled pixel coordinates (y down),
// counter-clockwise on screen after setup so that all edge functions are positive
// inside. Edge k runs from vertex k to vertex k+1.
struct Tri {
  double x[3], y[3], z[3];
  Vec3 n[3];        // shading normals, already flipped towards the camera for back faces
  Vec3 face_n;      // fallback when the interpolated normal vanishes
  double t[3];      // colour parameter per vertex, NaN for NaN values
  double inv_len[3];  // 1 / length of edge k
  double inv_area;
  double min_x, max_x, min_y, max_y;
  unsigned char polygon_edges;  // bit k: edge k is an edge of the polygon
  bool top_left[3];             // fill rule: samples exactly on edge k belong to it
};

double edge_fn(double ax, double ay, double bx, double by, double px, double py) {
  return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

struct Scene {
  std::vector<Tri> tris;
  bool has_field = false;
  Vec3 light;  // unit, world space
  ColorMap map = ColorMap::green_red;
  bool draw_edges = false;
  double edge_half_width = 0;  // supersampled pixels
};

Rgb shade(const Scene& sc, const Tri& tr, double w0, double w1, double w2) {
  Rgb base = kNoFieldColor;
  if (sc.has_field) {
    const double t = w0 * tr.t[0] + w1 * tr.t[1] + w2 * tr.t[2];
    base = std::isnan(t) ? kNanColor : colormap_rgb(sc.map, t);
  }
  Vec3 n = w0 * tr.n[0] + w1 * tr.n[1] + w2 * tr.n[2];
  const double len = n.norm();
  n = len > 1e-12 ? Vec3(n / len) : tr.face_n;
  const double intensity = kAmbient + kDiffuse * std::max(0.0, n.dot(sc.light));
  Rgb c;
  for (int k = 0; k < 3; ++k)
    c[k] = static_cast<unsigned char>(std::lround(std::min(255.0, base[k] * intensity)));
  return c;
}

// Rasterises all triangles into rows [row0, row1) of the supersampled buffers.
void raster_band(const Scene& sc, int w, int row0, int row1, std::vector<unsigned char>& rgb,
                 std::vector<double>& depth) {
  for (const Tri& tr : sc.tris) {
    if (tr.max_y < row0 + 0.5 - 1.0 || tr.min_y > row1 - 0.5 + 1.0) continue;
    // Pixel (x, y) is sampled at (x + 0.5, y + 0.5).
    const int ya = std::max(row0, static_cast<int>(std::ceil(tr.min_y - 0.5)));
    const int yb = std::min(row1 - 1, static_cast<int>(std::floor(tr.max_y - 0.5)));
    const int xa = std::max(0, static_cast<int>(std::ceil(tr.min_x - 0.5)));
    const int xb = std::min(w - 1, static_cast<int>(std::floor(tr.max_x - 0.5)));
    for (int py = ya; py <= yb; ++py) {
      const double sy = py + 0.5;
      for (int px = xa; px <= xb; ++px) {
        const double sx = px + 0.5;
        double e[3];
        bool inside = true;
        for (int k = 0; k < 3 && inside; ++k) {
          const int j = (k + 1) % 3;
          e[k] = edge_fn(tr.x[k], tr.y[k], tr.x[j], tr.y[j], sx, sy);
          inside = e[k] > 0 || (e[k] == 0 && tr.top_left[k]);
        }
        if (!inside) continue;
        // Barycentric weight of vertex i is the edge function of the opposite edge.
        const double w0 = e[1] * tr.inv_area, w1 = e[2] * tr.inv_area, w2 = e[0] * tr.inv_area;
        const double z = w0 * tr.z[0] + w1 * tr.z[1] + w2 * tr.z[2];
        const size_t idx = static_cast<size_t>(py) * w + px;
        if (!(z > depth[idx])) continue;  // nearer wins; ties keep the earlier face
        depth[idx] = z;
        Rgb c = shade(sc, tr, w0, w1, w2);
        if (sc.draw_edges)
          for (int k = 0; k < 3; ++k)
            if ((tr.polygon_edges >> k & 1) && e[k] * tr.inv_len[k] < sc.edge_half_width)
              c = kEdgeColor;
        unsigned char* p = &rgb[3 * idx];
        p[0] = c[0], p[1] = c[1], p[2] = c[2];
      }
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------

Image render_mesh(const PolygonSoup& mesh, std::span<const double> field, bool field_per_face,
                  const RenderOptions& o) {
  if (o.width < 1 || o.height < 1 || o.width > 16384 || o.height > 16384)
    throw InputError(fmt::format("render: image size {}x{} out of range [1, 16384]", o.width, o.height));
  const Camera cam = parse_view(o.view);
  const int nv = static_cast<int>(mesh.points.size());
  const int nf = mesh.num_faces();
  if (mesh.face_offsets.empty() || mesh.face_offsets.front() != 0 ||
      mesh.face_offsets.back() != static_cast<int>(mesh.face_vertices.size()))
    throw InputError("render: face_offsets do not match face_vertices");
  for (int f = 0; f < nf; ++f) {
    const int a = mesh.face_offsets[f], b = mesh.face_offsets[f + 1];
    if (b - a < 3) throw InputError(fmt::format("render: face {} has fewer than 3 vertices", f));
    for (int i = a; i < b; ++i)
      if (mesh.face_vertices[i] < 0 || mesh.face_vertices[i] >= nv)
        throw InputError(fmt::format("render: face {} references vertex {} (mesh has {})", f,
                                     mesh.face_vertices[i], nv));
  }
  const bool has_field = !field.empty();
  if (has_field && field.size() != static_cast<size_t>(field_per_face ? nf : nv))
    throw InputError(fmt::format("render: field has {} values, expected {} ({})", field.size(),
                                 field_per_face ? nf : nv, field_per_face ? "faces" : "vertices"));

  // Colour range.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double v : field)
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  if (o.range_min) lo = *o.range_min;
  if (o.range_max) hi = *o.range_max;
  const bool have_range = has_field && std::isfinite(lo) && std::isfinite(hi);
  if (have_range && lo > hi)
    throw InputError(fmt::format("render: colour range min {} > max {}", lo, hi));
  if (has_field && !have_range && (o.range_min || o.range_max))
    throw InputError("render: colour range bounds must be finite");
  auto to_t = [&](double v) {
    if (std::isnan(v)) return v;
    if (!have_range) return 0.5;
    if (hi == lo) return v > hi ? 1.0 : v < lo ? 0.0 : 0.5;
    return std::clamp((v - lo) / (hi - lo), 0.0, 1.0);
  };

  Image img;
  img.width = o.width, img.height = o.height;
  img.rgb.resize(3 * static_cast<size_t>(o.width) * o.height);
  for (size_t i = 0; i < img.rgb.size(); i += 3)
    img.rgb[i] = o.background[0], img.rgb[i + 1] = o.background[1], img.rgb[i + 2] = o.background[2];

  const BarLayout bar = layout_bar(o, have_range, lo, hi);
  const int ss = o.antialias ? 2 : 1;
  const int area_w = o.width - bar.panel_width;

  // Faces with non-finite coordinates are skipped; their vertices do not fit the camera.
  auto finite = [](const Vec3& p) { return p.allFinite(); };
  std::vector<char> face_ok(nf, 1);
  double min_x = std::numeric_limits<double>::infinity(), max_x = -min_x, min_y = min_x, max_y = -min_x;
  for (int f = 0; f < nf; ++f) {
    for (int i = mesh.face_offsets[f]; i < mesh.face_offsets[f + 1]; ++i)
      if (!finite(mesh.points[mesh.face_vertices[i]])) face_ok[f] = 0;
    if (!face_ok[f]) continue;
    for (int i = mesh.face_offsets[f]; i < mesh.face_offsets[f + 1]; ++i) {
      const Vec3& p = mesh.points[mesh.face_vertices[i]];
      const double sx = p.dot(cam.right), sy = p.dot(cam.up);
      min_x = std::min(min_x, sx), max_x = std::max(max_x, sx);
      min_y = std::min(min_y, sy), max_y = std::max(max_y, sy);
    }
  }

  Scene sc;
  sc.has_field = has_field;
  sc.map = o.colormap;
  sc.draw_edges = o.draw_edges;
  sc.edge_half_width = 0.6 * ss;
  sc.light = (-0.25 * cam.right + 0.35 * cam.up + cam.back).normalized();

  if (std::isfinite(min_x) && area_w > 0) {
    // Fit: the projected extent fills the drawing area minus a margin on each side.
    const double margin = 0.06 * std::min(area_w, o.height);
    const double ext_x = max_x - min_x, ext_y = max_y - min_y;
    const double avail_x = std::max(1.0, area_w - 2 * margin), avail_y = std::max(1.0, o.height - 2 * margin);
    double scale = std::numeric_limits<double>::infinity();
    if (ext_x > 0) scale = std::min(scale, avail_x / ext_x);
    if (ext_y > 0) scale = std::min(scale, avail_y / ext_y);
    if (!std::isfinite(scale)) scale = 1.0;
    scale *= ss;
    const double cx = 0.5 * area_w * ss, cy = 0.5 * o.height * ss;
    const double mx = 0.5 * (min_x + max_x), my = 0.5 * (min_y + max_y);

    // Face normals (Newell, length = twice the area) and area-weighted vertex normals.
    std::vector<Vec3> face_n(nf, Vec3::Zero()), vert_n(nv, Vec3::Zero());
    for (int f = 0; f < nf; ++f) {
      if (!face_ok[f]) continue;
      const int a = mesh.face_offsets[f], b = mesh.face_offsets[f + 1];
      Vec3 c = Vec3::Zero();
      for (int i = a; i < b; ++i) c += mesh.points[mesh.face_vertices[i]];
      c /= double(b - a);
      Vec3 n = Vec3::Zero();
      for (int i = a; i < b; ++i) {
        const int j = i + 1 < b ? i + 1 : a;
        n += (mesh.points[mesh.face_vertices[i]] - c).cross(mesh.points[mesh.face_vertices[j]] - c);
      }
      face_n[f] = n;
      for (int i = a; i < b; ++i) vert_n[mesh.face_vertices[i]] += n;
    }
    for (Vec3& n : vert_n)
      if (n.norm() > 0) n.normalize();

    for (int f = 0; f < nf; ++f) {
      if (!face_ok[f]) continue;
      const int a = mesh.face_offsets[f], b = mesh.face_offsets[f + 1], deg = b - a;
      const Vec3 fn = face_n[f].norm() > 0 ? Vec3(face_n[f].normalized()) : Vec3(cam.back);
      const bool back_facing = fn.dot(cam.back) < 0;
      const double sign = back_facing ? -1.0 : 1.0;
      // Per-vertex values are interpolated with smooth shading; otherwise the face has
      // one colour: its own value, or (flat) the mean of its vertex values.
      const bool interpolate_values = has_field && !field_per_face && o.shading == Shading::smooth;
      double face_t = std::numeric_limits<double>::quiet_NaN();
      if (has_field) {
        if (field_per_face) {
          face_t = to_t(field[f]);
        } else if (o.shading == Shading::flat) {
          double sum = 0;
          for (int i = a; i < b; ++i) sum += to_t(field[mesh.face_vertices[i]]);
          face_t = sum / deg;
        }
      }
      for (int k = 1; k + 1 < deg; ++k) {
        const int corner[3] = {a, a + k, a + k + 1};
        Tri tr;
        for (int i = 0; i < 3; ++i) {
          const int v = mesh.face_vertices[corner[i]];
          const Vec3& p = mesh.points[v];
          tr.x[i] = cx + (p.dot(cam.right) - mx) * scale;
          tr.y[i] = cy - (p.dot(cam.up) - my) * scale;
          tr.z[i] = p.dot(cam.back);
          const bool smooth_n = o.shading == Shading::smooth && vert_n[v].norm() > 0;
          tr.n[i] = sign * (smooth_n ? vert_n[v] : fn);
          tr.t[i] = !has_field ? 0.0 : interpolate_values ? to_t(field[v]) : face_t;
        }
        tr.face_n = sign * fn;
        // Polygon edges of this fan triangle: (k, k+1) always, (0, 1) for the first
        // triangle, (last, 0) for the last one.
        tr.polygon_edges = 2 | (k == 1 ? 1 : 0) | (k + 2 == deg ? 4 : 0);
        double area = edge_fn(tr.x[0], tr.y[0], tr.x[1], tr.y[1], tr.x[2], tr.y[2]);
        if (!(std::abs(area) > 0)) continue;  // degenerate on screen
        if (area < 0) {  // make the edge functions positive inside: swap vertices 1 and 2
          std::swap(tr.x[1], tr.x[2]), std::swap(tr.y[1], tr.y[2]), std::swap(tr.z[1], tr.z[2]);
          std::swap(tr.n[1], tr.n[2]), std::swap(tr.t[1], tr.t[2]);
          // Old edges 0:(0,1) 1:(1,2) 2:(2,0) become new 2:(1,0) 1:(2,1) 0:(0,2).
          const unsigned char e = tr.polygon_edges;
          tr.polygon_edges = static_cast<unsigned char>((e >> 2 & 1) | (e & 2) | (e & 1) << 2);
          area = -area;
        }
        tr.inv_area = 1.0 / area;
        for (int i = 0; i < 3; ++i) {
          const int j = (i + 1) % 3;
          const double dx = tr.x[j] - tr.x[i], dy = tr.y[j] - tr.y[i];
          tr.inv_len[i] = 1.0 / std::hypot(dx, dy);
          // y grows downwards: a top edge is horizontal and runs in +x, a left edge runs up.
          tr.top_left[i] = (dy == 0 && dx > 0) || dy < 0;
        }
        tr.min_x = std::min({tr.x[0], tr.x[1], tr.x[2]}), tr.max_x = std::max({tr.x[0], tr.x[1], tr.x[2]});
        tr.min_y = std::min({tr.y[0], tr.y[1], tr.y[2]}), tr.max_y = std::max({tr.y[0], tr.y[1], tr.y[2]});
        sc.tris.push_back(tr);
      }
    }

    // Supersampled buffers over the drawing area, rasterised in independent row bands.
    const int sw = area_w * ss, sh = o.height * ss;
    std::vector<unsigned char> rgb(3 * static_cast<size_t>(sw) * sh);
    std::vector<double> depth(static_cast<size_t>(sw) * sh, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < rgb.size(); i += 3)
      rgb[i] = o.background[0], rgb[i + 1] = o.background[1], rgb[i + 2] = o.background[2];
    constexpr int kBand = 16;
    const int bands = (sh + kBand - 1) / kBand;
    tbb::parallel_for(tbb::blocked_range<int>(0, bands), [&](const tbb::blocked_range<int>& r) {
      for (int band = r.begin(); band != r.end(); ++band)
        raster_band(sc, sw, band * kBand, std::min(sh, (band + 1) * kBand), rgb, depth);
    });
    // Box filter down to the output resolution (integer arithmetic, rounded).
    for (int y = 0; y < o.height; ++y)
      for (int x = 0; x < area_w; ++x)
        for (int c = 0; c < 3; ++c) {
          int sum = 0;
          for (int dy = 0; dy < ss; ++dy)
            for (int dx = 0; dx < ss; ++dx)
              sum += rgb[3 * ((static_cast<size_t>(y) * ss + dy) * sw + x * ss + dx) + c];
          img.rgb[3 * (static_cast<size_t>(y) * o.width + x) + c] =
              static_cast<unsigned char>((sum + ss * ss / 2) / (ss * ss));
        }
  }
  if (bar.shown) draw_bar(img, bar, o);
  return img;
}

void draw_bitmap_text(Image& image, const std::string& text, int x, int y, int scale,
                      std::array<unsigned char, 3> colour) {
  if (image.rgb.size() != 3 * static_cast<size_t>(std::max(0, image.width)) * std::max(0, image.height)) return;
  Canvas{image}.text(text, x, y, std::max(1, scale), colour);
}

int bitmap_text_width(const std::string& text, int scale) { return text_width(text, std::max(1, scale)); }

void write_png(const std::string& path, const Image& image) {
  if (image.width < 1 || image.height < 1 ||
      image.rgb.size() != 3 * static_cast<size_t>(image.width) * image.height)
    throw InputError(fmt::format("write_png: '{}': image of {}x{} has {} bytes", path, image.width,
                                 image.height, image.rgb.size()));
  std::vector<unsigned char> bytes;
  auto sink = [](void* ctx, void* data, int size) {
    auto* out = static_cast<std::vector<unsigned char>*>(ctx);
    const auto* d = static_cast<const unsigned char*>(data);
    out->insert(out->end(), d, d + size);
  };
  if (!stbi_write_png_to_func(sink, &bytes, image.width, image.height, 3, image.rgb.data(),
                              image.width * 3))
    throw InputError(fmt::format("write_png: '{}': PNG encoding failed", path));
  // Unique per process and call, so concurrent writers never share a temporary.
  static std::atomic<unsigned long> counter{0};
  const std::string tmp = fmt::format("{}.tmp{}-{}", path, static_cast<long>(::getpid()), counter++);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw InputError(fmt::format("write_png: cannot write '{}'", tmp));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignore;
    std::filesystem::remove(tmp, ignore);
    throw InputError(fmt::format("write_png: cannot rename '{}' to '{}': {}", tmp, path, ec.message()));
  }
}

}  // namespace kappa
