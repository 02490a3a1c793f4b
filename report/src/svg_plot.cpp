// SVG line plots: axes with ticks and grid, labels, title, legend, one path per series.
#include <kappa/error.h>
#include <kappa/svg_plot.h>

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace kappa {
namespace {

constexpr const char* kPalette[] = {"#2166ac", "#d6604d", "#1b9e77", "#7570b3", "#e6ab02",
                                    "#66a61e", "#a6761d", "#e7298a", "#666666", "#17a3b8"};

// The smallest of 1, 2, 5 times a power of ten that is >= x (x > 0).
double nice_step(double x) {
  const double p = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= x * (1 - 1e-12)) return m * p;
  return 10 * p;
}

// An axis: data interval [lo, hi] (in log10 units for a log axis) and its ticks.
struct Axis {
  double lo = 0, hi = 1;
  std::vector<double> ticks;   // major, in axis units
  std::vector<double> minor;   // log axes only
  bool log = false;
};

Axis linear_axis(double lo, double hi) {
  Axis a;
  if (!(lo <= hi)) lo = 0, hi = 1;  // no data
  if (lo == hi) {
    const double d = lo == 0 ? 1.0 : 0.1 * std::abs(lo);
    lo -= d, hi += d;
  }
  const double step = nice_step((hi - lo) / 5);
  // The tolerance keeps a bound that lies on a tick (up to rounding) from adding a tick.
  const long k0 = std::lround(std::floor(lo / step + 1e-9));
  const long k1 = std::lround(std::ceil(hi / step - 1e-9));
  a.lo = k0 * step, a.hi = k1 * step;
  for (long k = k0; k <= k1; ++k) a.ticks.push_back(k * step);
  return a;
}

Axis log_axis(double lo, double hi) {  // lo, hi: positive data bounds
  Axis a;
  a.log = true;
  if (!(lo <= hi)) lo = 1, hi = 10;
  const double d0 = std::floor(std::log10(lo) + 1e-12), d1 = std::ceil(std::log10(hi) - 1e-12);
  a.lo = d0, a.hi = std::max(d1, d0 + 1);
  const int decades = static_cast<int>(a.hi - a.lo);
  const int stride = std::max(1, (decades + 7) / 8);
  for (int k = 0; k <= decades; k += stride) a.ticks.push_back(a.lo + k);
  if (decades <= 6)
    for (int k = 0; k < decades; ++k)
      for (int m = 2; m <= 9; ++m) a.minor.push_back(a.lo + k + std::log10(double(m)));
  return a;
}

std::string tick_label(double v, double step) {
  if (std::abs(v) < 1e-9 * step) v = 0;
  return fmt::format("{:.6g}", v);
}

struct Axes {
  Axis x, y;
};
// Points that can be drawn: finite, and positive on a log y axis.
bool drawable_point(const PlotOptions& o, double x, double y) {
  return std::isfinite(x) && std::isfinite(y) && (!o.log_y || y > 0);
}
// Checks the options and series (errors name `who`) and fits the axes to every
// drawable point.
Axes fit_axes(const char* who, const PlotOptions& o, const std::vector<Series>& series) {
  if (o.width < 200 || o.height < 200)
    throw InputError(fmt::format("{}: size {}x{} is below 200x200", who, o.width, o.height));
  for (const Series& s : series)
    if (s.x.size() != s.y.size())
      throw InputError(fmt::format("{}: series '{}' has {} x and {} y values", who, s.name, s.x.size(), s.y.size()));
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const Series& s : series)
    for (size_t i = 0; i < s.x.size(); ++i)
      if (drawable_point(o, s.x[i], s.y[i])) {
        x0 = std::min(x0, s.x[i]), x1 = std::max(x1, s.x[i]);
        y0 = std::min(y0, s.y[i]), y1 = std::max(y1, s.y[i]);
      }
  return {linear_axis(x0, x1), o.log_y ? log_axis(y0, y1) : linear_axis(y0, y1)};
}

std::string num(double v) { return fmt::format("{:.2f}", v); }

}  // namespace

std::string svg_line_plot(const PlotOptions& o, const std::vector<Series>& series) {
  auto drawable = [&](double x, double y) { return drawable_point(o, x, y); };
  const Axes axes = fit_axes("svg_line_plot", o, series);
  const Axis& ax = axes.x;
  const Axis& ay = axes.y;

  // Plot area in pixels.
  const double left = 78, right = o.width - 20.0, top = o.title.empty() ? 20.0 : 42.0,
               bottom = o.height - 52.0;
  auto px = [&](double x) { return left + (x - ax.lo) / (ax.hi - ax.lo) * (right - left); };
  auto py = [&](double y) {
    const double u = o.log_y ? std::log10(y) : y;
    return bottom - (u - ay.lo) / (ay.hi - ay.lo) * (bottom - top);
  };
  auto py_axis = [&](double u) { return bottom - (u - ay.lo) / (ay.hi - ay.lo) * (bottom - top); };

  std::string svg;
  svg += fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}\" height=\"{1}\" viewBox=\"0 0 {0} {1}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n",
      o.width, o.height);
  svg += fmt::format("<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>\n", o.width, o.height);
  if (!o.title.empty())
    svg += fmt::format("<text x=\"{}\" y=\"26\" text-anchor=\"middle\" font-size=\"15\">{}</text>\n",
                       num(0.5 * (left + right)), xml_escape(o.title));

  // Grid and ticks.
  svg += "<g stroke=\"#dddddd\" stroke-width=\"1\">\n";
  for (double t : ax.ticks)
    svg += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n", num(px(t)), num(top), num(bottom));
  for (double t : ay.ticks)
    svg += fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", num(py_axis(t)), num(left), num(right));
  svg += "</g>\n<g stroke=\"black\" stroke-width=\"1\">\n";
  for (double t : ax.ticks)
    svg += fmt::format("<line x1=\"{0}\" y1=\"{1}\" x2=\"{0}\" y2=\"{2}\"/>\n", num(px(t)), num(bottom), num(bottom + 5));
  for (double t : ay.ticks)
    svg += fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", num(py_axis(t)), num(left - 5), num(left));
  for (double t : ay.minor)
    svg += fmt::format("<line x1=\"{1}\" y1=\"{0}\" x2=\"{2}\" y2=\"{0}\"/>\n", num(py_axis(t)), num(left - 3), num(left));
  svg += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\"/>\n", num(left), num(top),
                     num(right - left), num(bottom - top));
  svg += "</g>\n";

  // Tick labels.
  const double xstep = ax.ticks.size() > 1 ? ax.ticks[1] - ax.ticks[0] : 1.0;
  for (double t : ax.ticks)
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", num(px(t)), num(bottom + 19),
                       xml_escape(tick_label(t, xstep)));
  const double ystep = ay.ticks.size() > 1 ? ay.ticks[1] - ay.ticks[0] : 1.0;
  for (double t : ay.ticks) {
    if (o.log_y)
      svg += fmt::format(
          "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">10<tspan dy=\"-6\" font-size=\"9\">{}</tspan></text>\n",
          num(left - 8), num(py_axis(t) + 4), static_cast<long>(std::lround(t)));
    else
      svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\n", num(left - 8),
                         num(py_axis(t) + 4), xml_escape(tick_label(t, ystep)));
  }
  if (!o.x_label.empty())
    svg += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", num(0.5 * (left + right)),
                       num(o.height - 12.0), xml_escape(o.x_label));
  if (!o.y_label.empty())
    svg += fmt::format(
        "<text x=\"16\" y=\"{0}\" text-anchor=\"middle\" transform=\"rotate(-90 16 {0})\">{1}</text>\n",
        num(0.5 * (top + bottom)), xml_escape(o.y_label));

  // Series.
  auto colour = [&](size_t i) {
    return series[i].colour.empty() ? std::string(kPalette[i % std::size(kPalette)]) : series[i].colour;
  };
  for (size_t i = 0; i < series.size(); ++i) {
    const Series& s = series[i];
    std::string d;
    for (size_t k = 0; k < s.x.size(); ++k) {
      if (!drawable(s.x[k], s.y[k])) continue;
      d += fmt::format("{}{},{}", d.empty() ? "M" : " L", num(px(s.x[k])), num(py(s.y[k])));
    }
    svg += fmt::format(
        "<path class=\"series\" d=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"1.8\" "
        "stroke-linejoin=\"round\"><title>{}</title></path>\n",
        d, xml_escape(colour(i)), xml_escape(s.name));
  }

  // Legend.
  if (o.legend && !series.empty()) {
    size_t longest = 0;
    for (const Series& s : series) longest = std::max(longest, s.name.size());
    const double w = 42 + 7.0 * longest, h = 8 + 18.0 * series.size();
    const double lx = right - 10 - w, ly = top + 10;
    svg += fmt::format(
        "<g><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"white\" fill-opacity=\"0.9\" "
        "stroke=\"#999999\"/>\n",
        num(lx), num(ly), num(w), num(h));
    for (size_t i = 0; i < series.size(); ++i) {
      const double y = ly + 15 + 18.0 * i;
      svg += fmt::format("<line x1=\"{0}\" y1=\"{2}\" x2=\"{1}\" y2=\"{2}\" stroke=\"{3}\" stroke-width=\"2.5\"/>\n",
                         num(lx + 8), num(lx + 30), num(y - 4), xml_escape(colour(i)));
      svg += fmt::format("<text x=\"{}\" y=\"{}\">{}</text>\n", num(lx + 36), num(y), xml_escape(series[i].name));
    }
    svg += "</g>\n";
  }
  svg += "</svg>\n";
  return svg;
}

std::string xml_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace kappa

// ---------------------------------------------------------------------------------
// Raster version

namespace kappa {
namespace {

using Rgb = std::array<unsigned char, 3>;

Rgb parse_colour(const std::string& c, size_t index) {
  auto hex = [](char ch) -> int {
    if (ch >= '0' && ch <= '9') return ch - '0';
    if (ch >= 'a' && ch <= 'f') return ch - 'a' + 10;
    if (ch >= 'A' && ch <= 'F') return ch - 'A' + 10;
    return -1;
  };
  const std::string s = c.size() == 7 && c[0] == '#' ? c : std::string(kPalette[index % std::size(kPalette)]);
  Rgb out{};
  for (int k = 0; k < 3; ++k) {
    const int hi = hex(s[1 + 2 * k]), lo = hex(s[2 + 2 * k]);
    if (hi < 0 || lo < 0) return parse_colour(kPalette[index % std::size(kPalette)], index);
    out[k] = static_cast<unsigned char>(16 * hi + lo);
  }
  return out;
}

struct Raster {
  Image& img;
  void blend(int x, int y, Rgb c, double a) {
    if (x < 0 || y < 0 || x >= img.width || y >= img.height || a <= 0) return;
    a = std::min(a, 1.0);
    unsigned char* p = &img.rgb[3 * (static_cast<size_t>(y) * img.width + x)];
    for (int k = 0; k < 3; ++k) p[k] = static_cast<unsigned char>(std::lround(p[k] * (1 - a) + c[k] * a));
  }
  void fill(int x0, int y0, int x1, int y1, Rgb c) {  // [x0, x1) x [y0, y1)
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) blend(x, y, c, 1.0);
  }
  // A polyline of width `w` pixels, anti-aliased by the distance of each pixel centre to
  // the nearest segment; each pixel is blended once with its largest coverage.
  void polyline(const std::vector<std::array<double, 2>>& pts, double w, Rgb c) {
    if (pts.empty()) return;
    std::vector<float> cover(static_cast<size_t>(img.width) * img.height, 0.0f);
    const double r = 0.5 * w;
    auto segment = [&](std::array<double, 2> a, std::array<double, 2> b) {
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min(a[0], b[0]) - r - 1)));
      const int x1 = std::min(img.width - 1, static_cast<int>(std::ceil(std::max(a[0], b[0]) + r + 1)));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min(a[1], b[1]) - r - 1)));
      const int y1 = std::min(img.height - 1, static_cast<int>(std::ceil(std::max(a[1], b[1]) + r + 1)));
      const double dx = b[0] - a[0], dy = b[1] - a[1], len2 = dx * dx + dy * dy;
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
          const double px = x + 0.5 - a[0], py = y + 0.5 - a[1];
          const double t = len2 > 0 ? std::clamp((px * dx + py * dy) / len2, 0.0, 1.0) : 0.0;
          const double d = std::hypot(px - t * dx, py - t * dy);
          const float cv = static_cast<float>(std::clamp(r + 0.5 - d, 0.0, 1.0));
          float& slot = cover[static_cast<size_t>(y) * img.width + x];
          slot = std::max(slot, cv);
        }
    };
    if (pts.size() == 1) segment(pts[0], pts[0]);
    for (size_t i = 1; i < pts.size(); ++i) segment(pts[i - 1], pts[i]);
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) blend(x, y, c, cover[static_cast<size_t>(y) * img.width + x]);
  }
};

std::string upper(std::string s) {
  for (char& ch : s)
    if (ch >= 'a' && ch <= 'z') ch = static_cast<char>(ch - 'a' + 'A');
  return s;
}

}  // namespace

Image raster_line_plot(const PlotOptions& o, const std::vector<Series>& series) {
  auto drawable = [&](double x, double y) { return drawable_point(o, x, y); };
  const Axes axes = fit_axes("raster_line_plot", o, series);
  const Axis& ax = axes.x;
  const Axis& ay = axes.y;

  Image img;
  img.width = o.width, img.height = o.height;
  img.rgb.assign(3 * static_cast<size_t>(o.width) * o.height, 255);
  Raster rs{img};
  const int s = std::max(1, std::min(o.width, o.height) / 220);  // font scale
  const Rgb ink{20, 20, 20}, grid{221, 221, 221};

  const double ystep = ay.ticks.size() > 1 ? ay.ticks[1] - ay.ticks[0] : 1.0;
  auto ylabel = [&](double t) {
    return o.log_y ? fmt::format("1e{}", static_cast<long>(std::lround(t))) : tick_label(t, ystep);
  };
  int label_w = 0;
  for (double t : ay.ticks) label_w = std::max(label_w, bitmap_text_width(ylabel(t), s));
  const int left = label_w + 12 * s, right = o.width - 10 * s;
  const int top = (o.title.empty() ? 8 : 20) * s + (o.y_label.empty() ? 0 : 12 * s);
  const int bottom = o.height - (o.x_label.empty() ? 16 : 28) * s;
  auto px = [&](double x) { return left + (x - ax.lo) / (ax.hi - ax.lo) * (right - left); };
  auto py_axis = [&](double u) { return bottom - (u - ay.lo) / (ay.hi - ay.lo) * (bottom - top); };
  auto py = [&](double y) { return py_axis(o.log_y ? std::log10(y) : y); };
  auto ipx = [](double v) { return static_cast<int>(std::lround(v)); };

  if (!o.title.empty()) {
    const std::string t = upper(o.title);
    draw_bitmap_text(img, t, (o.width - bitmap_text_width(t, s)) / 2, 6 * s, s, ink);
  }
  if (!o.y_label.empty()) draw_bitmap_text(img, upper(o.y_label), 4 * s, top - 11 * s, s, ink);
  if (!o.x_label.empty()) {
    const std::string t = upper(o.x_label);
    draw_bitmap_text(img, t, (left + right - bitmap_text_width(t, s)) / 2, o.height - 9 * s, s, ink);
  }
  // Grid, frame, ticks, tick labels.
  for (double t : ax.ticks) rs.fill(ipx(px(t)), top, ipx(px(t)) + 1, bottom, grid);
  for (double t : ay.ticks) rs.fill(left, ipx(py_axis(t)), right, ipx(py_axis(t)) + 1, grid);
  rs.fill(left, top, right + 1, top + 1, ink);
  rs.fill(left, bottom, right + 1, bottom + 1, ink);
  rs.fill(left, top, left + 1, bottom + 1, ink);
  rs.fill(right, top, right + 1, bottom + 1, ink);
  const double xstep = ax.ticks.size() > 1 ? ax.ticks[1] - ax.ticks[0] : 1.0;
  for (double t : ax.ticks) {
    const int x = ipx(px(t));
    rs.fill(x, bottom, x + 1, bottom + 3 * s, ink);
    const std::string l = tick_label(t, xstep);
    draw_bitmap_text(img, l, x - bitmap_text_width(l, s) / 2, bottom + 5 * s, s, ink);
  }
  for (double t : ay.ticks) {
    const int y = ipx(py_axis(t));
    rs.fill(left - 3 * s, y, left, y + 1, ink);
    const std::string l = ylabel(t);
    draw_bitmap_text(img, l, left - 5 * s - bitmap_text_width(l, s), y - (7 * s) / 2, s, ink);
  }
  for (double t : ay.minor) {
    const int y = ipx(py_axis(t));
    rs.fill(left - 2 * s, y, left, y + 1, ink);
  }
  // Series, clipped to the plot area by construction (the axes contain every point).
  for (size_t i = 0; i < series.size(); ++i) {
    std::vector<std::array<double, 2>> pts;
    for (size_t k = 0; k < series[i].x.size(); ++k)
      if (drawable(series[i].x[k], series[i].y[k])) pts.push_back({px(series[i].x[k]), py(series[i].y[k])});
    rs.polyline(pts, 1.5 * s, parse_colour(series[i].colour, i));
  }
  // Legend.
  if (o.legend && !series.empty()) {
    int name_w = 0;
    for (const Series& se : series) name_w = std::max(name_w, bitmap_text_width(upper(se.name), s));
    const int w = 30 * s + name_w, h = 4 * s + 12 * s * static_cast<int>(series.size());
    const int lx = right - 6 * s - w, ly = top + 6 * s;
    rs.fill(lx, ly, lx + w, ly + h, Rgb{255, 255, 255});
    rs.fill(lx, ly, lx + w, ly + 1, Rgb{153, 153, 153});
    rs.fill(lx, ly + h - 1, lx + w, ly + h, Rgb{153, 153, 153});
    rs.fill(lx, ly, lx + 1, ly + h, Rgb{153, 153, 153});
    rs.fill(lx + w - 1, ly, lx + w, ly + h, Rgb{153, 153, 153});
    for (size_t i = 0; i < series.size(); ++i) {
      const int y = ly + 4 * s + 12 * s * static_cast<int>(i);
      rs.fill(lx + 4 * s, y + 3 * s, lx + 20 * s, y + 5 * s, parse_colour(series[i].colour, i));
      draw_bitmap_text(img, upper(series[i].name), lx + 24 * s, y + s, s, ink);
    }
  }
  return img;
}

}  // namespace kappa
