// Colour maps: piecewise-linear interpolation between control colours.
#include <kappa/render.h>

#include <algorithm>
#include <cmath>

namespace kappa {
namespace {

using Rgb = std::array<unsigned char, 3>;

// Equally spaced control colours, interpolated linearly in sRGB.
template <size_t N>
Rgb interpolate(const Rgb (&stops)[N], double t) {
  const double s = t * static_cast<double>(N - 1);
  const size_t i = std::min(static_cast<size_t>(s), N - 2);
  const double u = s - static_cast<double>(i);
  Rgb out;
  for (int c = 0; c < 3; ++c) {
    const double v = (1.0 - u) * stops[i][c] + u * stops[i + 1][c];
    out[c] = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0, 255.0)));
  }
  return out;
}

// Green (low) -> yellow (middle) -> red (high).
constexpr Rgb kGreenRed[] = {{0, 170, 0}, {255, 230, 0}, {215, 0, 0}};

// Viridis sampled at t = k/9 (the published colour table of matplotlib's viridis).
constexpr Rgb kViridis[] = {{0x44, 0x01, 0x54}, {0x48, 0x28, 0x78}, {0x3e, 0x49, 0x89},
                            {0x31, 0x68, 0x8e}, {0x26, 0x82, 0x8e}, {0x1f, 0x9e, 0x89},
                            {0x35, 0xb7, 0x79}, {0x6e, 0xce, 0x58}, {0xb5, 0xde, 0x2b},
                            {0xfd, 0xe7, 0x25}};

}  // namespace

std::array<unsigned char, 3> colormap_rgb(ColorMap map, double t) {
  t = std::isnan(t) ? 0.0 : std::clamp(t, 0.0, 1.0);
  switch (map) {
    case ColorMap::viridis: return interpolate(kViridis, t);
    case ColorMap::green_red: break;
  }
  return interpolate(kGreenRed, t);
}

}  // namespace kappa
