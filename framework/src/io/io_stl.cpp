// STL reading (ASCII and binary) and writing.
//
// An STL file lists triangles, each with a facet normal and its own three corners; it
// has no shared vertices. The reader welds corners whose coordinates are exactly equal
// (after parsing; -0 equals +0) into one vertex, numbered in order of first appearance,
// and ignores the stored normals (they are recomputed where needed).
//
// Which encoding: a binary file is an 80-byte header, a little-endian uint32 triangle
// count and 50 bytes per triangle (normal, three corners as float32, a uint16 attribute
// word). Some binary writers start the header with "solid", so a file is read as ASCII
// only if it starts with "solid" and contains no NUL byte; otherwise its size must be
// exactly 84 + 50 * count.
#include "io_formats.h"

#include <fmt/format.h>

#include <array>
#include <cmath>
#include <cstring>
#include <unordered_map>

namespace kappa::detail {

namespace {

struct PointHash {
  size_t operator()(const std::array<double, 3>& p) const {
    size_t h = 1469598103934665603ull;
    for (double x : p) {
      uint64_t b;
      std::memcpy(&b, &x, sizeof b);
      h = (h ^ b) * 1099511628211ull;
      h ^= h >> 29;
    }
    return h;
  }
};

// Collects triangles and welds their corners.
class Welder {
 public:
  // Adds a triangle; returns the first two corner slots (1-based) that weld to the same
  // vertex, or {0, 0}.
  std::pair<int, int> add(const std::array<Vec3, 3>& corners) {
    int idx[3];
    for (int c = 0; c < 3; ++c) {
      std::array<double, 3> key;
      // Adding +0.0 maps -0.0 to +0.0, so the two zeros weld.
      for (int k = 0; k < 3; ++k) key[k] = corners[c][k] + 0.0;
      auto [it, inserted] = index_.try_emplace(key, static_cast<int>(soup_.points.size()));
      if (inserted) soup_.points.push_back(Vec3(key[0], key[1], key[2]));
      idx[c] = it->second;
    }
    for (int a = 0; a < 3; ++a)
      for (int b = a + 1; b < 3; ++b)
        if (idx[a] == idx[b]) return {a + 1, b + 1};
    soup_.add_face({idx[0], idx[1], idx[2]});
    return {0, 0};
  }
  int triangles() const { return soup_.num_faces(); }
  PolygonSoup take() { return std::move(soup_); }

 private:
  PolygonSoup soup_;
  std::unordered_map<std::array<double, 3>, int, PointHash> index_;
};

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i])))
      return false;
  return true;
}

std::string point_text(const Vec3& p) { return fmt::format("({:.9g}, {:.9g}, {:.9g})", p.x(), p.y(), p.z()); }

PolygonSoup read_ascii(const std::string& path, std::string_view text) {
  TextCursor in(text, 0, 1, false);
  Welder welder;
  std::string_view tok;
  int triangle = 0;  // index of the triangle being read
  auto fail = [&](const std::string& what) {
    return InputError(fmt::format("{}: line {}: {}", path, in.line(), what));
  };
  auto expect = [&](const char* word, const char* inside) {
    if (!in.next(tok))
      throw InputError(fmt::format("{}: line {}: file ends inside {} (truncated file)", path,
                                   in.line(), inside));
    if (!iequals(tok, word)) throw fail(fmt::format("expected '{}', found {}", word, quoted(tok)));
  };
  auto number = [&](const char* what) {
    if (!in.next(tok))
      throw InputError(fmt::format("{}: line {}: file ends inside triangle {} (truncated file)",
                                   path, in.line(), triangle));
    double x;
    if (!parse_double(tok, x))
      throw fail(fmt::format("triangle {}: expected {}, found {}", triangle, what, quoted(tok)));
    return x;
  };
  bool in_solid = false;
  while (in.next(tok)) {
    if (iequals(tok, "solid")) {
      if (in_solid) throw fail("'solid' inside a solid (missing 'endsolid')");
      in_solid = true;
      in.skip_line();  // the name
      continue;
    }
    if (iequals(tok, "endsolid")) {
      if (!in_solid) throw fail("'endsolid' without 'solid'");
      in_solid = false;
      if (in.more_on_line()) in.skip_line();
      continue;
    }
    if (!iequals(tok, "facet"))
      throw fail(fmt::format("expected 'facet' or 'endsolid', found {}", quoted(tok)));
    if (!in_solid) throw fail("'facet' outside a solid");
    const std::string inside = fmt::format("triangle {}", triangle);
    const int facet_line = in.line();
    expect("normal", inside.c_str());
    for (int k = 0; k < 3; ++k) number("a normal component");
    expect("outer", inside.c_str());
    expect("loop", inside.c_str());
    std::array<Vec3, 3> corners;
    for (int c = 0; c < 3; ++c) {
      expect("vertex", inside.c_str());
      for (int k = 0; k < 3; ++k) {
        const double x = number("a coordinate");
        if (!std::isfinite(x))
          throw fail(fmt::format("triangle {} has a non-finite coordinate {}", triangle, quoted(tok)));
        corners[c][k] = x;
      }
    }
    if (!in.next(tok))
      throw InputError(fmt::format("{}: line {}: file ends inside triangle {} (truncated file)", path,
                                   in.line(), triangle));
    if (iequals(tok, "vertex"))
      throw fail(fmt::format("triangle {} has more than 3 corners (STL facets are triangles)", triangle));
    if (!iequals(tok, "endloop")) throw fail(fmt::format("expected 'endloop', found {}", quoted(tok)));
    expect("endfacet", inside.c_str());
    const auto [a, b] = welder.add(corners);
    if (a)
      throw InputError(fmt::format("{}: line {}: triangle {} is degenerate: corners {} and {} are the "
                                   "same point {}", path, facet_line, triangle, a, b,
                                   point_text(corners[a - 1])));
    ++triangle;
  }
  if (in_solid)
    throw InputError(fmt::format("{}: line {}: file ends before 'endsolid' (truncated file)", path,
                                 in.line()));
  if (welder.triangles() == 0) throw InputError(path + ": the STL file has no triangles");
  return welder.take();
}

PolygonSoup read_binary(const std::string& path, std::string_view bytes) {
  if (bytes.size() < 84)
    throw InputError(fmt::format("{}: {} bytes are too few for a binary STL file (its header and "
                                 "triangle count take 84) and it is not ASCII STL (which starts "
                                 "with 'solid')", path, bytes.size()));
  BinaryCursor in(bytes, 80, false);
  uint32_t count = 0;
  in.get(count);
  const uint64_t needed = 84 + 50ull * count;
  if (bytes.size() < needed)
    throw InputError(fmt::format("{}: truncated binary STL: the header announces {} triangles "
                                 "({} bytes), but the file has {} bytes ({} whole triangles)",
                                 path, count, needed, bytes.size(), (bytes.size() - 84) / 50));
  if (bytes.size() > needed)
    throw InputError(fmt::format("{}: binary STL of {} bytes, but its header announces {} "
                                 "triangles ({} bytes): a wrong count or trailing data", path,
                                 bytes.size(), count, needed));
  if (count == 0) throw InputError(path + ": the STL file has no triangles");
  Welder welder;
  for (uint32_t t = 0; t < count; ++t) {
    const size_t at = in.position();
    in.skip(12);  // the stored normal
    std::array<Vec3, 3> corners;
    for (int c = 0; c < 3; ++c)
      for (int k = 0; k < 3; ++k) {
        float x;
        in.get(x);
        if (!std::isfinite(x))
          throw InputError(fmt::format("{}: byte {}: triangle {} has a non-finite coordinate", path,
                                       at, t));
        corners[c][k] = x;
      }
    in.skip(2);  // attribute byte count
    const auto [a, b] = welder.add(corners);
    if (a)
      throw InputError(fmt::format("{}: byte {}: triangle {} is degenerate: corners {} and {} are "
                                   "the same point {}", path, at, t, a, b, point_text(corners[a - 1])));
  }
  return welder.take();
}

template <class T>
void put_le(std::string& out, T value) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if constexpr (std::endian::native == std::endian::big) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

}  // namespace

PolygonSoup read_stl(const std::string& path, const std::string& bytes) {
  size_t start = 0;
  while (start < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[start]))) ++start;
  const bool starts_solid = bytes.size() - start >= 5 && iequals(std::string_view(bytes).substr(start, 5), "solid");
  if (starts_solid && bytes.find('\0') == std::string::npos) return read_ascii(path, bytes);
  return read_binary(path, bytes);
}

std::string stl_bytes(const Mesh& mesh, const std::vector<Vec3>& positions, StlEncoding encoding) {
  // Polygons become fans from their first corner.
  struct Triangle {
    int a, b, c;
  };
  std::vector<Triangle> triangles;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const auto fv = mesh.face_vertices(f);
    for (size_t k = 1; k + 1 < fv.size(); ++k) triangles.push_back({fv[0], fv[k], fv[k + 1]});
  }
  auto normal = [&](const Triangle& t) {
    const Vec3 n = (positions[t.b] - positions[t.a]).cross(positions[t.c] - positions[t.a]);
    const double len = n.norm();
    return len > 0 ? Vec3(n / len) : Vec3::Zero();
  };
  if (encoding == StlEncoding::kAscii) {
    fmt::memory_buffer out;
    fmt::format_to(std::back_inserter(out), "solid kappa\n");
    for (const Triangle& t : triangles) {
      const Vec3 n = normal(t);
      fmt::format_to(std::back_inserter(out), "  facet normal {:.9g} {:.9g} {:.9g}\n    outer loop\n", n.x(),
                     n.y(), n.z());
      for (int v : {t.a, t.b, t.c})
        fmt::format_to(std::back_inserter(out), "      vertex {:.17g} {:.17g} {:.17g}\n", positions[v].x(),
                       positions[v].y(), positions[v].z());
      fmt::format_to(std::back_inserter(out), "    endloop\n  endfacet\n");
    }
    fmt::format_to(std::back_inserter(out), "endsolid kappa\n");
    return fmt::to_string(out);
  }
  std::string out = fmt::format("binary STL written by kappa, {} triangles", triangles.size());
  out.resize(80, ' ');  // the header must not start with "solid"
  out.reserve(84 + 50 * triangles.size());
  put_le(out, static_cast<uint32_t>(triangles.size()));
  for (const Triangle& t : triangles) {
    const Vec3 n = normal(t);
    for (int k = 0; k < 3; ++k) put_le(out, static_cast<float>(n[k]));
    for (int v : {t.a, t.b, t.c})
      for (int k = 0; k < 3; ++k) put_le(out, static_cast<float>(positions[v][k]));
    put_le(out, static_cast<uint16_t>(0));
  }
  return out;
}

}  // namespace kappa::detail
