// Report helpers: the choice of intermediate iterations and the raster line plot.
#include <doctest/doctest.h>
#include <kappa/error.h>
#include <kappa/report.h>
#include <kappa/svg_plot.h>

#include <cmath>

using namespace kappa;

TEST_CASE("pick_intermediate: nearest captured iterations to 25/50/75% of the run, never the last") {
  CHECK(pick_intermediate({1, 2, 4, 8, 16}, 20) == std::vector<int>{4, 8, 16});
  CHECK(pick_intermediate({1, 2, 4, 8, 16, 32}, 40) == std::vector<int>{8, 16, 32});
  CHECK(pick_intermediate({1, 2, 4, 8}, 8) == std::vector<int>{2, 4});  // 8 is the last; 6 -> 4
  CHECK(pick_intermediate({1, 2}, 3) == std::vector<int>{1, 2});
  CHECK(pick_intermediate({1}, 1).empty());
  CHECK(pick_intermediate({}, 0).empty());
}

TEST_CASE("raster_line_plot: size, series colours, log axis, determinism, errors") {
  PlotOptions o;
  o.title = "energies";
  o.x_label = "iteration";
  o.y_label = "energy";
  o.log_y = true;
  Series a{"falls", {0, 1, 2, 3}, {1, 1e-2, 1e-4, 1e-6}, "#ff0000"};
  Series b{"flat", {0, 3}, {1e-3, 1e-3}, "#0000ff"};
  Series c{"not drawn", {0, 1}, {0.0, -1.0}, "#00ff00"};  // y <= 0 on a log axis
  const Image im = raster_line_plot(o, {a, b, c});
  CHECK(im.width == 720);
  CHECK(im.height == 450);
  REQUIRE(im.rgb.size() == 3u * 720 * 450);
  auto count = [&](int r, int g, int bl) {
    int n = 0;
    for (size_t i = 0; i < im.rgb.size(); i += 3) n += im.rgb[i] == r && im.rgb[i + 1] == g && im.rgb[i + 2] == bl;
    return n;
  };
  // Lines of some hundred pixels, full colour in their middle; the legend swatches too.
  CHECK(count(255, 0, 0) > 300);
  CHECK(count(0, 0, 255) > 300);
  // Only its legend swatch: 16 x 2 font pixels at font scale min(720, 450) / 220 = 2.
  CHECK(count(0, 255, 0) == 16 * 2 * 2 * 2);
  // The flat series is one horizontal line: its full-colour pixels share few rows.
  int rows_min = 1 << 30, rows_max = -1;
  for (int y = 0; y < im.height; ++y)
    for (int x = im.width / 4; x < im.width / 2; ++x) {
      const unsigned char* p = &im.rgb[3 * (static_cast<size_t>(y) * im.width + x)];
      if (p[0] == 0 && p[1] == 0 && p[2] == 255) rows_min = std::min(rows_min, y), rows_max = std::max(rows_max, y);
    }
  CHECK(rows_max - rows_min <= 2);
  CHECK(raster_line_plot(o, {a, b, c}).rgb == im.rgb);
  PlotOptions small = o;
  small.width = 100;
  CHECK_THROWS_AS(raster_line_plot(small, {a}), InputError);
  Series bad{"bad", {0, 1}, {1}, ""};
  CHECK_THROWS_AS(raster_line_plot(o, {bad}), InputError);
}
