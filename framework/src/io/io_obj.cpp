// OBJ reading and writing. The reader is one pass over the text: v records parsed
// exactly (from_chars: "%.17g" reads back bit for bit), faces of any number of corners
// with absolute or relative indices and empty fields ("197//"), checked as they come
// (non-finite coordinates, indices out of range, faces with fewer than 3 corners).
// Other records (vn, g, o, usemtl, mtllib, l, p, s, ...) are skipped.
//
// The reader also collects what is carried to the output (mesh_io.h, VertexAttributes):
// vertex colours ("v x y z r g b", when every v record has them), per-vertex texture
// coordinates (when every face corner names a vt and each vertex has one UV; a vertex
// with several, a seam, drops them with a notice) and whether the file has normals
// (vn; recomputed on output). Groups, objects and materials are noted as dropped.
#include "io_formats.h"

#include <fmt/format.h>

#include <array>
#include <climits>
#include <cmath>

namespace kappa::detail {

namespace {

struct ObjScan {
  std::vector<Vec3> points;  // parsed with from_chars: exact
  long long num_f = 0;
  std::vector<int> face_vertices, face_offsets{0};  // 0-based, as PolygonSoup has them
  std::vector<Vec3> colour;  // per v record with 6 numbers
  long long num_coloured = 0;
  std::vector<std::array<double, 2>> vt;
  long long num_vn = 0;
  // Per face corner in file order: vertex index and vt index (0-based; -1 if none).
  std::vector<std::pair<long long, long long>> corner_uv;
  bool groups = false, materials = false;
  bool missing_vt = false;   // a face corner names a vt record the file does not have
};

// Checks the v and f records of an OBJ text; throws naming the line.
ObjScan scan_obj(const std::string& path, const std::string& text) {
  ObjScan scan;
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
    if (!cur.next(tok)) continue;
    if (tok == "v") {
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
      // Optional: w (one number) or a colour r g b (three).
      double rest[4];
      int n_rest = 0;
      while (n_rest < 4 && cur.next(tok) && parse_double(tok, rest[n_rest])) ++n_rest;
      Vec3& col = scan.colour.emplace_back(Vec3::Zero());
      if (n_rest == 3 && std::isfinite(rest[0]) && std::isfinite(rest[1]) && std::isfinite(rest[2])) {
        col = Vec3(rest[0], rest[1], rest[2]);
        ++scan.num_coloured;
      }
    } else if (tok == "vt") {
      std::array<double, 2> uv{0, 0};
      for (int c = 0; c < 2 && cur.next(tok); ++c)
        if (!parse_double(tok, uv[c]) || !std::isfinite(uv[c]))
          throw InputError(fmt::format("{}: line {}: texture coordinate {}: expected a number, found {}",
                                       path, line, scan.vt.size(), quoted(tok)));
      scan.vt.push_back(uv);
    } else if (tok == "vn") {
      ++scan.num_vn;
    } else if (tok == "g" || tok == "o") {
      scan.groups = true;
    } else if (tok == "usemtl" || tok == "mtllib") {
      scan.materials = true;
    } else if (tok == "f") {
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
        // The texture part: "v/vt", "v/vt/vn"; "v//vn" and "v" have none.
        long long vt = -1;
        const size_t slash = tok.find('/');
        if (slash != std::string_view::npos) {
          std::string_view tpart = tok.substr(slash + 1);
          tpart = tpart.substr(0, tpart.find('/'));
          long long t;
          if (!tpart.empty()) {
            if (!parse_int(tpart, t) || t == 0)
              throw InputError(fmt::format("{}: line {}: expected a texture coordinate index in {}", path,
                                           line, quoted(tok)));
            vt = t > 0 ? t - 1 : static_cast<long long>(scan.vt.size()) + t;
            if (vt < 0) vt = LLONG_MAX;  // before the first vt: no such record
          }
        }
        const long long v = idx > 0 ? idx - 1 : num_v + idx;
        if (v > INT_MAX - 1)
          throw InputError(fmt::format("{}: line {}: vertex index {} is too large", path, line, idx));
        scan.corner_uv.emplace_back(v, vt);
        scan.face_vertices.push_back(static_cast<int>(v));
      }
      scan.face_offsets.push_back(static_cast<int>(scan.face_vertices.size()));
      if (corners < 3)
        throw InputError(fmt::format("{}: line {}: face {} has {} vertices; a face needs at "
                                     "least 3", path, line, num_f - 1, corners));
      if (max_index > num_v) forward.push_back({line, max_index});
    } else {
    }
  }
  for (const ForwardRef& r : forward)
    if (r.index > num_v)
      throw InputError(fmt::format("{}: line {}: face refers to vertex {}, but the file has {} "
                                   "vertices (OBJ indices are 1-based)", path, r.line, r.index,
                                   num_v));
  scan.num_f = num_f;
  // A texture index without its vt record makes the UVs unusable, not the mesh.
  for (const auto& [v, t] : scan.corner_uv) scan.missing_vt |= t >= static_cast<long long>(scan.vt.size());
  return scan;
}

// Colours, per-vertex UVs and normals of a scan, or notes on why they are dropped.
void collect_attributes(ObjScan& scan, VertexAttributes& a) {
  const size_t nv = scan.points.size();
  if (scan.num_coloured == static_cast<long long>(nv) && nv > 0)
    a.colour = std::move(scan.colour);
  else if (scan.num_coloured > 0)
    a.dropped.push_back("colours (only some v records have r g b)");
  size_t with_uv = 0;
  for (const auto& c : scan.corner_uv) with_uv += c.second >= 0;
  if (scan.missing_vt) {
    a.dropped.push_back("UVs (a face refers to a vt record the file does not have)");
  } else if (with_uv > 0 && with_uv < scan.corner_uv.size()) {
    a.dropped.push_back("UVs (only some face corners have a vt index)");
  } else if (with_uv > 0) {
    std::vector<long long> of(nv, -1);
    bool seam = false;
    for (const auto& [v, t] : scan.corner_uv) {
      if (of[v] < 0) of[v] = t;
      else if (scan.vt[of[v]] != scan.vt[t]) seam = true;
    }
    if (seam) {
      a.dropped.push_back("UVs (a vertex has several texture coordinates: a seam)");
    } else {
      a.uv.assign(nv, {0.0, 0.0});
      for (size_t v = 0; v < nv; ++v)
        if (of[v] >= 0) a.uv[v] = scan.vt[of[v]];
    }
  }
  a.normals = scan.num_vn > 0;
  if (scan.groups) a.dropped.push_back("groups and objects (g/o)");
  if (scan.materials) a.dropped.push_back("materials (mtllib/usemtl)");
}

}  // namespace

PolygonSoup read_obj(const std::string& path, const std::string& bytes,
                     VertexAttributes* attributes) {
  ObjScan scan = scan_obj(path, bytes);
  if (attributes) collect_attributes(scan, *attributes);
  PolygonSoup soup;
  soup.face_vertices = std::move(scan.face_vertices);
  soup.face_offsets = std::move(scan.face_offsets);
  soup.points = std::move(scan.points);
  return soup;
}

std::string obj_text(const Mesh& mesh, const std::vector<Vec3>& positions,
                     const VertexAttributes& attributes) {
  fmt::memory_buffer out;
  auto o = std::back_inserter(out);
  fmt::format_to(o, "# kappa: {} vertices, {} faces\n", mesh.num_vertices(), mesh.num_faces());
  const bool colour = !attributes.colour.empty(), uv = !attributes.uv.empty();
  for (size_t v = 0; v < positions.size(); ++v) {
    const Vec3& p = positions[v];
    fmt::format_to(o, "v {:.17g} {:.17g} {:.17g}", p.x(), p.y(), p.z());
    if (colour) {
      const Vec3& c = attributes.colour[v];
      fmt::format_to(o, " {:.9g} {:.9g} {:.9g}", c.x(), c.y(), c.z());
    }
    out.push_back('\n');
  }
  if (uv)
    for (const auto& t : attributes.uv) fmt::format_to(o, "vt {:.17g} {:.17g}\n", t[0], t[1]);
  if (attributes.normals)
    for (const Vec3& n : vertex_normals(mesh, positions))
      fmt::format_to(o, "vn {:.9g} {:.9g} {:.9g}\n", n.x(), n.y(), n.z());
  // Every vertex has its own vt and vn, with its own index.
  const char* ref = uv && attributes.normals ? " {0}/{0}/{0}" : uv ? " {0}/{0}" : attributes.normals ? " {0}//{0}" : " {0}";
  for (int f = 0; f < mesh.num_faces(); ++f) {
    out.push_back('f');
    for (int v : mesh.face_vertices(f)) fmt::format_to(o, fmt::runtime(ref), v + 1);
    out.push_back('\n');
  }
  return fmt::to_string(out);
}

}  // namespace kappa::detail
