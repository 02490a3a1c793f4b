// OBJ reading (tinyobjloader, polygons kept as polygons) with a pre-scan of the text
// for what tinyobjloader accepts silently (non-finite coordinates, indices out of
// range), and OBJ writing.
//
// Two tinyobjloader limitations are worked around by the pre-scan: its number parser is
// not correctly rounded (so "%.17g" would not read back exactly), and it rejects face
// references with empty fields such as "197//". The scan therefore keeps the exactly
// parsed coordinates and hands tinyobjloader a text whose face references are reduced
// to their vertex part; tinyobjloader then supplies the faces (groups, relative
// indices, line continuations), checked against the scan's counts.
#include "io_formats.h"

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include <cmath>

namespace kappa::detail {

namespace {

struct ObjScan {
  std::vector<Vec3> points;  // parsed with from_chars: exact
  long long num_f = 0;
  std::string text;          // the file with face references reduced to vertex indices
};

// Checks the v and f records of an OBJ text; throws naming the line.
ObjScan scan_obj(const std::string& path, const std::string& text) {
  ObjScan scan;
  scan.text.reserve(text.size());
  long long num_v = 0, num_f = 0;
  struct ForwardRef {
    int line;
    long long index;
  };
  std::vector<ForwardRef> forward;  // positive indices beyond the vertices read so far
  size_t pos = 0;
  int line = 0;
  while (pos < text.size()) {
    ++line;
    size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    std::string_view rec(text.data() + pos, end - pos);
    pos = end + 1;
    TextCursor cur(rec, 0, line, true);
    std::string_view tok;
    if (!cur.next(tok)) {
      scan.text.append(rec).push_back('\n');
      continue;
    }
    if (tok == "v") {
      scan.text.append(rec).push_back('\n');
      const long long k = num_v++;
      Vec3& p = scan.points.emplace_back();
      for (int c = 0; c < 3; ++c) {
        double x;
        if (!cur.next(tok))
          throw InputError(fmt::format("{}: line {}: vertex {} has fewer than 3 coordinates",
                                       path, line, k));
        if (!parse_double(tok, x))
          throw InputError(fmt::format("{}: line {}: vertex {}: expected a coordinate, found {}",
                                       path, line, k, quoted(tok)));
        if (!std::isfinite(x))
          throw InputError(fmt::format("{}: line {}: vertex {} has a non-finite coordinate {}",
                                       path, line, k, quoted(tok)));
        p[c] = x;
      }
    } else if (tok == "f") {
      scan.text.push_back('f');
      ++num_f;
      int corners = 0;
      long long max_index = 0;
      while (cur.next(tok)) {
        ++corners;
        const std::string_view vpart = tok.substr(0, tok.find('/'));
        long long idx;
        if (!parse_int(vpart, idx))
          throw InputError(fmt::format("{}: line {}: expected a vertex reference, found {}", path,
                                       line, quoted(tok)));
        if (idx == 0)
          throw InputError(fmt::format("{}: line {}: vertex index 0 is invalid (OBJ indices are "
                                       "1-based)", path, line));
        if (idx < 0 && num_v + idx < 0)
          throw InputError(fmt::format("{}: line {}: relative vertex index {} points before the "
                                       "first vertex (only {} vertices precede this line)",
                                       path, line, idx, num_v));
        max_index = std::max(max_index, idx);
        scan.text.push_back(' ');
        scan.text.append(vpart);
      }
      scan.text.push_back('\n');
      if (corners < 3)
        throw InputError(fmt::format("{}: line {}: face {} has {} vertices; a face needs at "
                                     "least 3", path, line, num_f - 1, corners));
      if (max_index > num_v) forward.push_back({line, max_index});
    } else {
      scan.text.append(rec).push_back('\n');
    }
  }
  for (const ForwardRef& r : forward)
    if (r.index > num_v)
      throw InputError(fmt::format("{}: line {}: face refers to vertex {}, but the file has {} "
                                   "vertices (OBJ indices are 1-based)", path, r.line, r.index,
                                   num_v));
  scan.num_f = num_f;
  return scan;
}

}  // namespace

PolygonSoup read_obj(const std::string& path, const std::string& bytes) {
  ObjScan scan = scan_obj(path, bytes);
  const long long num_v = static_cast<long long>(scan.points.size()), num_f = scan.num_f;

  tinyobj::ObjReaderConfig config;
  config.triangulate = false;
  config.vertex_color = false;
  tinyobj::ObjReader reader;
  // An empty material text: a mtllib naming a missing file must not fail the read.
  if (!reader.ParseFromString(scan.text, "", config))
    throw InputError(fmt::format("{}: {}", path, reader.Error().empty() ? "cannot parse OBJ"
                                                                        : reader.Error()));
  const auto& attrib = reader.GetAttrib();
  PolygonSoup soup;
  const size_t nv = attrib.vertices.size() / 3;
  for (const auto& shape : reader.GetShapes()) {
    size_t k = 0;
    for (const auto n : shape.mesh.num_face_vertices) {
      for (size_t i = 0; i < n; ++i) soup.face_vertices.push_back(shape.mesh.indices[k + i].vertex_index);
      k += n;
      soup.face_offsets.push_back(static_cast<int>(soup.face_vertices.size()));
    }
  }
  if (static_cast<long long>(nv) != num_v || soup.num_faces() != num_f)
    throw InputError(fmt::format("{}: tinyobjloader read {} vertices and {} faces, but the file "
                                 "has {} v and {} f records", path, nv, soup.num_faces(), num_v,
                                 num_f));
  soup.points = std::move(scan.points);
  return soup;
}

std::string obj_text(const Mesh& mesh, const std::vector<Vec3>& positions) {
  fmt::memory_buffer out;
  fmt::format_to(std::back_inserter(out), "# kappa: {} vertices, {} faces\n", mesh.num_vertices(),
                 mesh.num_faces());
  for (const Vec3& p : positions)
    fmt::format_to(std::back_inserter(out), "v {:.17g} {:.17g} {:.17g}\n", p.x(), p.y(), p.z());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    out.push_back('f');
    for (int v : mesh.face_vertices(f)) fmt::format_to(std::back_inserter(out), " {}", v + 1);
    out.push_back('\n');
  }
  return fmt::to_string(out);
}

}  // namespace kappa::detail
