#pragma once
// Self-contained SVG line plots (e.g. energy per term class against iteration).
//
// The output is one standalone SVG document: no scripts, external fonts, images or
// links; the only URL in it is the SVG namespace in the xmlns attribute.
#include <kappa/export.h>
#include <kappa/render.h>

#include <string>
#include <vector>

namespace kappa {

struct KAPPA_API Series {
  std::string name;          // legend entry
  std::vector<double> x, y;  // same length; drawn in the given order
  std::string colour;        // any SVG colour ("#d62728", "teal"); empty: from a palette by index
};

struct KAPPA_API PlotOptions {
  std::string title, x_label, y_label;
  bool log_y = false;  // decade ticks; points with y <= 0 are left out
  int width = 720, height = 450;  // pixels, each >= 200
  bool legend = true;  // box at the top right of the plot area
};

// Axes fit the drawable points (linear axes on "nice" 1-2-5 ticks, the log axis on whole
// decades). Each series becomes exactly one <path> element (class "series"); points with
// a non-finite coordinate (or y <= 0 on a log axis) are left out and the line joins
// their neighbours. Throws InputError if a series has x and y of different lengths or
// the size is too small.
KAPPA_API std::string svg_line_plot(const PlotOptions& options, const std::vector<Series>& series);

// The same plot as an image (for README pictures and viewers without SVG): the same
// axes, ticks and legend, text in the renderer's bitmap font (upper case), the y label
// written horizontally above the axis, anti-aliased lines. Series colours must be
// "#rrggbb" (others fall back to the palette). Deterministic; same errors as above.
KAPPA_API Image raster_line_plot(const PlotOptions& options, const std::vector<Series>& series);

// Escapes & < > " ' for XML and HTML text and attribute values.
KAPPA_API std::string xml_escape(const std::string& s);

}  // namespace kappa
