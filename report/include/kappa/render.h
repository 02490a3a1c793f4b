#pragma once
// Deterministic offscreen software rendering of polygon meshes coloured by a scalar
// field, for figures and regression pictures (no GPU, no display).
//
// Contract: the output depends only on the inputs, not on the thread count or the
// machine's load; rendering the same input twice gives identical bytes.
#include <kappa/export.h>
#include <kappa/mesh.h>

#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace kappa {

// green_red: low green -> yellow -> high red (thesis style). viridis: matplotlib's.
enum class ColorMap { green_red, viridis };
// flat: one normal per polygon (Newell normal). smooth: area-weighted vertex normals,
// interpolated per pixel; per-vertex fields are interpolated before colour mapping.
enum class Shading { flat, smooth };

struct KAPPA_API RenderOptions {
  int width = 800, height = 600;  // output size in pixels, each >= 1
  // Viewing direction: iso | front | back | left | right | top | bottom, or "az,el" in
  // degrees. z is up. "0,0" == front: the camera sits at -y looking along +y, x to
  // the right. Azimuth turns the camera counter-clockwise about +z (right == "90,0"),
  // elevation lifts it (top == "0,90": x right, y up). iso == "45,35.264" (from +x,-y,+z).
  std::string view = "iso";
  Shading shading = Shading::smooth;
  bool draw_edges = false;  // polygon edges (not the fan diagonals) as dark lines
  ColorMap colormap = ColorMap::green_red;
  bool color_bar = true;   // vertical bar at the right with the field name, min, mid, max
  std::string field_name;  // label of the bar (lowercase is drawn as uppercase)
  // Colour range; values outside are clamped. Default: min/max of the finite values.
  std::optional<double> range_min, range_max;
  std::array<unsigned char, 3> background{255, 255, 255};
  bool antialias = true;  // 2x2 supersampling of the mesh (the bar is drawn unsampled)
};

// Row-major RGB, 3 bytes per pixel, top row first: pixel (x, y) starts at 3*(y*width+x).
struct KAPPA_API Image {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;
};

// Renders the faces of `mesh` (fan-triangulated) with an orthographic camera fitted to
// the projected vertices of the faces, z-buffered, Lambert + ambient lighting from a
// fixed light near the camera, two-sided. `field` holds one value per point
// (field_per_face == false) or per face (true); empty -> uniform light grey and no bar.
// NaN values are drawn dark grey (a triangle touching a NaN vertex value is all grey).
// Throws InputError for: a field of the wrong size, an out-of-range face index, a face
// of fewer than 3 vertices, a bad size or view string, range_min > range_max.
// Faces with non-finite coordinates are skipped.
KAPPA_API Image render_mesh(const PolygonSoup& mesh, std::span<const double> field,
                  bool field_per_face, const RenderOptions& options);

// Writes `image` as PNG to a temporary file next to `path`, then renames it onto
// `path` (readers never see a partial file). Throws InputError on failure.
KAPPA_API void write_png(const std::string& path, const Image& image);

// The colour of t in [0, 1] (clamped; NaN -> t = 0).
KAPPA_API std::array<unsigned char, 3> colormap_rgb(ColorMap map, double t);

// Draws `text` with the colour bar's 5x7 bitmap font (lowercase drawn as uppercase,
// except 'e', which numbers use) with its top-left corner at (x, y); every font pixel is
// scale x scale image pixels; pixels outside the image are skipped. Characters the font
// lacks are drawn as '?'.
KAPPA_API void draw_bitmap_text(Image& image, const std::string& text, int x, int y, int scale,
                      std::array<unsigned char, 3> colour);
// Width in pixels of draw_bitmap_text(text, scale); 7 * scale is its height.
KAPPA_API int bitmap_text_width(const std::string& text, int scale);

}  // namespace kappa
