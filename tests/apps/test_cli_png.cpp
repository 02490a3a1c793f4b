// PNG decoding for the CLI tests (stb_image, static so it cannot clash with other users).
#define STB_IMAGE_STATIC
#define STB_IMAGE_IMPLEMENTATION
#define STBI_ONLY_PNG
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wrestrict"
#include <stb_image.h>
#pragma GCC diagnostic pop

#include "cli_run.h"

namespace kappa::cli_test {

Png read_png(const std::filesystem::path& p) {
  Png out;
  int w = 0, h = 0, n = 0;
  unsigned char* data = stbi_load(p.string().c_str(), &w, &h, &n, 3);
  if (!data) return out;
  out.width = w, out.height = h;
  out.rgb.assign(data, data + 3 * static_cast<size_t>(w) * h);
  stbi_image_free(data);
  return out;
}

}  // namespace kappa::cli_test
