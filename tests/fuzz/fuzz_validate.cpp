// libFuzzer: mesh validation (Mesh::build, framework/src/mesh/mesh_validate.cpp) on
// polygon soups made from the bytes: a few points on a small grid (so that duplicates,
// collinear and coplanar corners are common) and faces whose corner indices may be out
// of range, repeated or few. Build either succeeds or throws kappa::Error.
#include <kappa/error.h>
#include <kappa/mesh.h>

#include <cstdint>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace kappa;
  if (size < 2) return 0;
  size_t at = 0;
  auto next = [&]() -> int { return at < size ? data[at++] : 0; };
  PolygonSoup soup;
  const int num_points = next() % 64;
  for (int i = 0; i < num_points; ++i) soup.points.emplace_back(next() % 8, next() % 8, next() % 4);
  while (at < size) {
    const int corners = next() % 8;  // 0 to 7: also too few
    for (int c = 0; c < corners; ++c) soup.face_vertices.push_back(next() - 2);  // -2 .. 253: also out of range
    soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
  }
  try {
    const Mesh mesh = Mesh::build(std::move(soup), "fuzz");
    (void)mesh.num_edges();
  } catch (const kappa::Error&) {
  }
  return 0;
}
