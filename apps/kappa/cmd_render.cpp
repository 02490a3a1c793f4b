// kappa render: a mesh as a PNG, optionally coloured by a vertex or face field of a PLY.
#include "commands.h"
#include "run_job.h"  // check_outputs

#include <kappa/error.h>
#include <kappa/mesh_io.h>
#include <kappa/render.h>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace kappa::cli {

namespace {

struct RenderArgs {
  std::string input, output, field, view = "iso", size = "800x600", colormap = "green-red", range;
  bool flat = false, edges = false, no_bar = false;
};

// A finite number filling all of `s`.
bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  errno = 0;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && errno == 0 && std::isfinite(out);
}

void parse_size(const std::string& s, int& w, int& h) {
  const auto x = s.find_first_of("xX");
  double a = 0, b = 0;
  if (x == std::string::npos || !parse_number(s.substr(0, x), a) || !parse_number(s.substr(x + 1), b) ||
      a != std::floor(a) || b != std::floor(b) || a < 1 || b < 1 || a > 16384 || b > 16384)
    throw InputError(fmt::format("--size '{}': expected WIDTHxHEIGHT, each a whole number in [1, 16384]", s));
  w = static_cast<int>(a), h = static_cast<int>(b);
}

std::string field_list(const Fields& f) {
  std::string s;
  for (const auto& v : f.vertex) s += (s.empty() ? "" : ", ") + v.name + " (vertex)";
  for (const auto& v : f.face) s += (s.empty() ? "" : ", ") + v.name + " (face)";
  return s.empty() ? "none" : s;
}

}  // namespace

void add_render(CLI::App& app, GlobalOptions& g) {
  auto a = std::make_shared<RenderArgs>();
  auto* c = app.add_subcommand("render", "render a mesh to a PNG (offscreen, deterministic), coloured by a field");
  c->add_option("input", a->input, "mesh (.obj, .off, .ply, .stl, also gzip-compressed; fields come from PLY properties)")
      ->required()
      ->type_name("MESH");
  c->add_option("-o,--output", a->output, "PNG to write")->required()->type_name("OUT.png");
  c->add_option("--field", a->field, "vertex or face property of the PLY to colour by")->type_name("NAME");
  c->add_option("--view", a->view, "iso, front, back, left, right, top, bottom or AZ,EL in degrees")
      ->capture_default_str();
  c->add_option("--size", a->size, "image size")->type_name("WxH")->capture_default_str();
  c->add_option("--colormap", a->colormap, "green-red (thesis: green low, red high) or viridis")
      ->capture_default_str();
  c->add_option("--range", a->range, "colour range (default: the field's min and max)")->type_name("MIN,MAX");
  c->add_flag("--flat", a->flat, "one shade per face (default: smooth)");
  c->add_flag("--edges", a->edges, "draw the polygon edges");
  c->add_flag("--no-bar", a->no_bar, "leave out the colour bar");
  c->final_callback([a] {
    RenderOptions o;
    parse_size(a->size, o.width, o.height);
    o.view = a->view;
    o.shading = a->flat ? Shading::flat : Shading::smooth;
    o.draw_edges = a->edges;
    o.color_bar = !a->no_bar;
    if (a->colormap == "green-red" || a->colormap == "green_red")
      o.colormap = ColorMap::green_red;
    else if (a->colormap == "viridis")
      o.colormap = ColorMap::viridis;
    else
      throw InputError(fmt::format("--colormap '{}': expected green-red or viridis", a->colormap));
    if (!a->range.empty()) {
      const auto comma = a->range.find(',');
      double lo = 0, hi = 0;
      if (comma == std::string::npos || !parse_number(a->range.substr(0, comma), lo) ||
          !parse_number(a->range.substr(comma + 1), hi) || lo > hi)
        throw InputError(fmt::format("--range '{}': expected MIN,MAX with finite MIN <= MAX", a->range));
      o.range_min = lo, o.range_max = hi;
    }
    check_outputs({{a->output, OutputPath::png, "-o"}}, {a->input});
    Fields fields;
    const PolygonSoup soup = read_polygon_soup(a->input, &fields);
    if (soup.num_faces() == 0) throw InputError(fmt::format("'{}' has no faces to render", a->input));
    std::vector<double> values;
    bool per_face = false;
    if (!a->field.empty()) {
      if (const Field* f = fields.find_vertex(a->field)) {
        values = f->values;
      } else if (const Field* ff = fields.find_face(a->field)) {
        values = ff->values, per_face = true;
      } else {
        throw InputError(fmt::format("'{}' has no field '{}'; available: {}", a->input, a->field,
                                     field_list(fields)));
      }
      o.field_name = a->field;
    }
    const Image img = render_mesh(soup, values, per_face, o);
    write_png(a->output, img);
    std::string range;
    if (!values.empty()) {
      double lo = INFINITY, hi = -INFINITY;
      for (double v : values)
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      if (o.range_min) lo = *o.range_min, hi = *o.range_max;
      range = fmt::format(", {} '{}' in [{:.4g}, {:.4g}]", per_face ? "face field" : "vertex field", a->field, lo, hi);
    }
    std::printf("kappa: wrote %s (%dx%d, view %s%s)\n", a->output.c_str(), o.width, o.height, o.view.c_str(),
                range.c_str());
  });
  (void)g;
}

}  // namespace kappa::cli
