// OFF reading (ASCII, token-based; and binary OFF) and writing.
//
// ASCII: '#' comments anywhere, CRLF, blank lines, records split over several lines.
// Header keyword [ST][C][N]OFF (or none: the counts come first). A vertex record is
// x y z followed by optional values (normal, colour, texture) that are skipped up to
// the end of the line; a face record is n i_1 .. i_n followed by optional colour
// values up to the end of the line.
// Binary ("OFF BINARY"): int32 counts, float32 coordinates, per face int32 n, n int32
// indices and an int32 colour count followed by that many float32. Geomview's spec is
// big-endian, but widespread writers (pmp-library) use little-endian and omit the
// colour count; the variant whose records fill the file exactly is taken (failing
// that, one followed only by padding).
#include "io_formats.h"

#include <fmt/format.h>

#include <array>
#include <optional>

namespace kappa::detail {

namespace {

struct OffHeader {
  bool texture = false, colour = false, normal = false;
};

// Parses the keyword; nullopt if `t` is not an OFF keyword.
std::optional<OffHeader> parse_keyword(std::string_view t) {
  OffHeader h;
  if (t.starts_with("ST")) { h.texture = true; t.remove_prefix(2); }
  if (t.starts_with("C")) { h.colour = true; t.remove_prefix(1); }
  if (t.starts_with("N")) { h.normal = true; t.remove_prefix(1); }
  if (t != "OFF") return std::nullopt;
  return h;
}

// One attempt at the binary body; nullopt if it does not fit the data.
std::optional<PolygonSoup> parse_binary(std::string_view bytes, size_t start, bool big,
                                        bool colour_count, const OffHeader& h, bool need_exact) {
  BinaryCursor in(bytes, start, big);
  int32_t nv, nf, ne;
  if (!in.get(nv) || !in.get(nf) || !in.get(ne) || nv < 0 || nf < 0) return std::nullopt;
  const size_t floats_per_vertex = 3 + (h.normal ? 3 : 0) + (h.colour ? 4 : 0) + (h.texture ? 2 : 0);
  if (static_cast<size_t>(nv) * 4 * floats_per_vertex + static_cast<size_t>(nf) * 16 > in.remaining())
    return std::nullopt;
  PolygonSoup soup;
  soup.points.resize(nv);
  for (int v = 0; v < nv; ++v) {
    float x, y, z;
    if (!in.get(x) || !in.get(y) || !in.get(z) || !in.skip(4 * (floats_per_vertex - 3)))
      return std::nullopt;
    soup.points[v] = Vec3(x, y, z);
  }
  soup.face_offsets.reserve(nf + 1);
  soup.face_vertices.reserve(static_cast<size_t>(nf) * 4);
  for (int f = 0; f < nf; ++f) {
    int32_t n;
    if (!in.get(n) || n < 0 || static_cast<size_t>(n) * 4 > in.remaining()) return std::nullopt;
    for (int i = 0; i < n; ++i) {
      int32_t idx;
      in.get(idx);
      soup.face_vertices.push_back(idx);
    }
    soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
    if (colour_count) {
      int32_t nc;
      if (!in.get(nc) || nc < 0 || nc > 4 || !in.skip(4 * static_cast<size_t>(nc)))
        return std::nullopt;
    }
  }
  // Trailing bytes are tolerated only as padding (whitespace or zeros) when no variant
  // fits exactly; anything else means this variant misread the data.
  const std::string_view rest = bytes.substr(in.position());
  if (need_exact ? !rest.empty() : rest.find_first_not_of(std::string_view("\0\n\r\t ", 5)) != std::string_view::npos)
    return std::nullopt;
  return soup;
}

PolygonSoup read_binary(const std::string& path, std::string_view bytes, size_t start,
                        const OffHeader& h) {
  // Geomview's layout first, then the little-endian variants seen in the wild.
  constexpr std::array<std::pair<bool, bool>, 4> variants{
      {{true, true}, {false, false}, {false, true}, {true, false}}};
  for (bool exact : {true, false})
    for (auto [big, colour_count] : variants)
      if (auto soup = parse_binary(bytes, start, big, colour_count, h, exact)) return *soup;
  throw InputError(fmt::format("{}: binary OFF data is truncated or malformed (no byte order and "
                               "face layout fits the {} bytes after the header)", path,
                               bytes.size() - start));
}

}  // namespace

PolygonSoup read_off(const std::string& path, const std::string& bytes) {
  TextCursor cur(bytes, 0, 1, true);
  std::string_view tok;
  auto fail = [&](const std::string& what) -> void {
    throw InputError(fmt::format("{}: line {}: {}", path, cur.line(), what));
  };
  auto need = [&](const char* what) {
    if (!cur.next(tok))
      throw InputError(fmt::format("{}: line {}: file ends early: expected {}", path,
                                   cur.current_line(), what));
  };
  need("the OFF header");
  OffHeader header;
  const bool headerless = !tok.empty() && (std::isdigit(static_cast<unsigned char>(tok[0])));
  if (!headerless) {
    const auto h = parse_keyword(tok);
    if (!h) {
      if (tok.ends_with("OFF") && (tok.find('4') != std::string_view::npos || tok.find('n') != std::string_view::npos))
        fail(fmt::format("unsupported OFF variant {} (only 3D [ST][C][N]OFF)", quoted(tok)));
      fail(fmt::format("expected the OFF header (OFF, COFF, NOFF, ...), found {}", quoted(tok)));
    }
    header = *h;
    if (cur.more_on_line()) {
      cur.next(tok);
      if (tok == "BINARY") {
        cur.skip_line();
        return read_binary(path, bytes, cur.position(), header);
      }
      fail(fmt::format("unexpected {} after the OFF header", quoted(tok)));
    }
    need("the vertex count");
  }
  long long nv, nf, ne = 0;
  if (!parse_int(tok, nv) || nv < 0) fail(fmt::format("expected the vertex count, found {}", quoted(tok)));
  need("the face count");
  if (!parse_int(tok, nf) || nf < 0) fail(fmt::format("expected the face count, found {}", quoted(tok)));
  if (cur.more_on_line()) {
    cur.next(tok);
    if (!parse_int(tok, ne)) fail(fmt::format("expected the edge count, found {}", quoted(tok)));
  }
  cur.skip_line();
  // Every vertex needs at least 6 bytes and every face 8: refuse absurd counts early.
  if (nv > static_cast<long long>(bytes.size()) / 6 + 1 || nf > static_cast<long long>(bytes.size()) / 8 + 1)
    fail(fmt::format("the counts ({} vertices, {} faces) do not fit a file of {} bytes", nv, nf,
                     bytes.size()));

  PolygonSoup soup;
  soup.points.resize(nv);
  const int extra = header.normal ? 3 : 0;  // read as tokens; colour/texture: rest of line
  for (long long v = 0; v < nv; ++v) {
    double c[3];
    for (int k = 0; k < 3 + extra; ++k) {
      if (!cur.next(tok))
        throw InputError(fmt::format("{}: line {}: file ends inside vertex {} (truncated file: "
                                     "{} vertices expected)", path, cur.current_line(), v, nv));
      double x;
      if (!parse_double(tok, x))
        fail(fmt::format("vertex {}: expected a number, found {}", v, quoted(tok)));
      if (k < 3) c[k] = x;
    }
    soup.points[v] = Vec3(c[0], c[1], c[2]);
    cur.skip_line();
  }
  soup.face_offsets.reserve(nf + 1);
  for (long long f = 0; f < nf; ++f) {
    if (!cur.next(tok))
      throw InputError(fmt::format("{}: line {}: file ends before face {} (truncated file: {} "
                                   "faces expected)", path, cur.current_line(), f, nf));
    long long n;
    if (!parse_int(tok, n) || n < 0)
      fail(fmt::format("face {}: expected the number of its vertices, found {}", f, quoted(tok)));
    for (long long i = 0; i < n; ++i) {
      if (!cur.next(tok))
        throw InputError(fmt::format("{}: line {}: file ends inside face {} (truncated file)",
                                     path, cur.current_line(), f));
      long long idx;
      if (!parse_int(tok, idx) || idx < INT32_MIN || idx > INT32_MAX)
        fail(fmt::format("face {}: expected a vertex index, found {}", f, quoted(tok)));
      soup.face_vertices.push_back(static_cast<int>(idx));
    }
    soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
    cur.skip_line();  // optional face colour
  }
  return soup;
}

std::string off_text(const Mesh& mesh, const std::vector<Vec3>& positions) {
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "OFF\n{} {} {}\n", mesh.num_vertices(), mesh.num_faces(),
                 mesh.num_edges());
  for (const Vec3& p : positions)
    fmt::format_to(std::back_inserter(out), "{:.17g} {:.17g} {:.17g}\n", p.x(), p.y(), p.z());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    fmt::format_to(std::back_inserter(out), "{}", mesh.face_degree(f));
    for (int v : mesh.face_vertices(f)) fmt::format_to(std::back_inserter(out), " {}", v);
    out.push_back('\n');
  }
  return fmt::to_string(out);
}

}  // namespace kappa::detail
