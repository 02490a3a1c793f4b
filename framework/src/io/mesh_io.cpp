// Format dispatch by extension, whole-file reading (gzip-compressed too), atomic
// writing, and the vertex attributes carried from input to output.
#include <kappa/mesh_io.h>

#include "io_formats.h"

#include <kappa/geometry.h>

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <unistd.h>

namespace kappa {

namespace {

enum class Format { kObj, kOff, kPly, kStl };

constexpr const char* kSupported =
    ".obj, .off, .ply, .stl; for reading also gzip-compressed: .obj.gz, .off.gz, .ply.gz, .stl.gz";

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

struct FileKind {
  Format format;
  bool gzip;
};

// The format of `path` by its extension (case-insensitive); a final ".gz" means gzip
// around the format of the extension before it (for reading only).
FileKind kind_of(const std::string& path, bool writing) {
  const std::string name = lower(std::filesystem::path(path).filename().string());
  size_t dot = name.rfind('.');
  std::string ext = dot == std::string::npos ? "" : name.substr(dot);
  std::string shown = ext;
  bool gzip = false;
  if (ext == ".gz" && dot > 0) {
    const size_t dot2 = name.rfind('.', dot - 1);
    if (dot2 != std::string::npos) {
      shown = name.substr(dot2);
      ext = name.substr(dot2, dot - dot2);
      gzip = true;
    }
  }
  auto format = [&]() -> std::optional<Format> {
    if (ext == ".obj") return Format::kObj;
    if (ext == ".off") return Format::kOff;
    if (ext == ".ply") return Format::kPly;
    if (ext == ".stl") return Format::kStl;
    return std::nullopt;
  }();
  if (format && gzip && writing)
    throw InputError(fmt::format("{}: writing compressed meshes is not supported; write '{}' and "
                                 "compress it", path, ext));
  if (format) return {*format, gzip};
  std::string hint;
  if (shown.ends_with(".gz") || shown.ends_with(".bz2") || shown.ends_with(".xz") ||
      shown.ends_with(".zip") || shown.ends_with(".zst")) {
    if (!shown.ends_with(".gz")) hint = "; decompress the file first";
    if (shown == ext) {  // "x.gz": no format before the compression suffix
      const size_t dot2 = dot > 0 ? name.rfind('.', dot - 1) : std::string::npos;
      if (dot2 != std::string::npos) shown = name.substr(dot2);
    }
  }
  if (shown.empty())
    throw InputError(fmt::format("{}: unsupported format (no extension; supported: {})", path,
                                 kSupported));
  throw InputError(fmt::format("{}: unsupported format '{}' (supported: {}){}", path, shown,
                               kSupported, hint));
}

// The gzip members of `data` (concatenated members are one stream, as gunzip does).
std::string gunzip(const std::string& path, const std::string& data) {
  z_stream z{};
  // 16 + MAX_WBITS: a gzip wrapper (not raw deflate or zlib) is expected.
  if (inflateInit2(&z, 16 + MAX_WBITS) != Z_OK)
    throw InputError(path + ": cannot initialise zlib");
  std::string out;
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  if (data.size() > UINT32_MAX) {
    inflateEnd(&z);
    throw InputError(path + ": compressed files of 4 GiB and more are not supported");
  }
  char buf[1 << 16];
  int rc = Z_OK;
  for (;;) {
    z.next_out = reinterpret_cast<Bytef*>(buf);
    z.avail_out = sizeof buf;
    rc = inflate(&z, Z_NO_FLUSH);
    out.append(buf, sizeof buf - z.avail_out);
    if (rc == Z_STREAM_END) {
      if (z.avail_in == 0) break;
      inflateReset(&z);  // another member follows
      continue;
    }
    if (rc != Z_OK) break;
    if (z.avail_in == 0 && z.avail_out != 0) {
      rc = Z_BUF_ERROR;  // input exhausted before the end of the stream
      break;
    }
  }
  const std::string msg = z.msg ? z.msg : "";
  const size_t at = z.total_in;
  inflateEnd(&z);
  if (rc == Z_STREAM_END) return out;
  if (rc == Z_BUF_ERROR)
    throw InputError(fmt::format("{}: truncated gzip data (the compressed stream ends after {} "
                                 "bytes, before its end marker)", path, data.size()));
  throw InputError(fmt::format("{}: corrupt gzip data near compressed byte {} (zlib: {})", path, at,
                               msg.empty() ? "error " + std::to_string(rc) : msg));
}

std::string read_bytes(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw InputError(fmt::format("{}: cannot open file ({})", path, std::strerror(errno)));
  std::string bytes;
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.append(buf, n);
  const bool failed = std::ferror(f);
  std::fclose(f);
  if (failed) throw InputError(path + ": read error");
  return bytes;
}

// Removes the temporary file unless the write was committed.
class TempFile {
 public:
  explicit TempFile(std::string path) : path_(std::move(path)) {}
  ~TempFile() {
    if (!committed_) std::remove(path_.c_str());
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const std::string& path() const { return path_; }
  void commit() { committed_ = true; }

 private:
  std::string path_;
  bool committed_ = false;
};

}  // namespace

std::string VertexAttributes::names() const {
  std::string s;
  auto add = [&](bool has, const char* name) {
    if (has) s += (s.empty() ? "" : ", ") + std::string(name);
  };
  add(!colour.empty(), "colours");
  add(!uv.empty(), "UVs");
  add(normals, "normals");
  return s;
}

PolygonSoup read_polygon_soup(const std::string& path, Fields* fields,
                              VertexAttributes* attributes) {
  const FileKind kind = kind_of(path, false);
  std::string bytes = read_bytes(path);
  if (kind.gzip) bytes = gunzip(path, bytes);
  // A UTF-8 byte order mark (editors on Windows write one) before a text format. Not for
  // STL: a binary STL's 80-byte header may start with any bytes.
  if (kind.format != Format::kStl && bytes.starts_with("\xEF\xBB\xBF")) bytes.erase(0, 3);
  if (attributes) *attributes = {};
  switch (kind.format) {
    case Format::kObj: return detail::read_obj(path, bytes, attributes);
    case Format::kOff: return detail::read_off(path, bytes);
    case Format::kPly: return detail::read_ply(path, bytes, fields, attributes);
    case Format::kStl: return detail::read_stl(path, bytes);
  }
  return {};
}

LoadedMesh read_mesh(const std::string& path) { return read_mesh(path, ReadOptions{}); }

LoadedMesh read_mesh(const std::string& path, const ReadOptions& options) {
  LoadedMesh out;
  PolygonSoup soup = read_polygon_soup(path, &out.fields, &out.attributes);
  if (options.repair) {
    const int faces_before = soup.num_faces();
    soup = repair_polygon_soup(std::move(soup), &out.repair);
    for (int v : out.repair.origin) {  // split vertices carry their origin's values
      for (Field& f : out.fields.vertex) f.values.push_back(f.values[v]);
      if (!out.attributes.colour.empty()) out.attributes.colour.push_back(out.attributes.colour[v]);
      if (!out.attributes.uv.empty()) out.attributes.uv.push_back(out.attributes.uv[v]);
    }
    if (soup.num_faces() != faces_before && !out.fields.face.empty()) {
      out.warnings.push_back(fmt::format("{}: the input's {} face properties are dropped with the repaired faces",
                                         path, out.fields.face.size()));
      out.fields.face.clear();
    }
    if (out.repair.changed()) out.warnings.push_back(path + ": repaired: " + out.repair.summary());
  }
  out.mesh = Mesh::build(std::move(soup), path, &out.warnings);
  return out;
}

void write_file_atomically(const std::string& path, const std::string& text) {
  namespace fs = std::filesystem;
  static std::atomic<unsigned> counter{0};
  const fs::path target(path);
  const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
  TempFile temp((dir / fmt::format(".{}.tmp-{}-{}", target.filename().string(), ::getpid(),
                                   counter++)).string());
  std::FILE* f = std::fopen(temp.path().c_str(), "wb");
  if (!f)
    throw InputError(fmt::format("{}: cannot create a temporary file in '{}' ({})", path,
                                 dir.string(), std::strerror(errno)));
  const bool wrote = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int write_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!wrote || !closed)
    throw InputError(fmt::format("{}: writing failed ({})", path,
                                 std::strerror(wrote ? errno : write_errno)));
  std::error_code ec;
  fs::rename(temp.path(), target, ec);
  if (ec) throw InputError(fmt::format("{}: cannot replace the file ({})", path, ec.message()));
  temp.commit();
}

namespace detail {

std::vector<Vec3> vertex_normals(const Mesh& mesh, const std::vector<Vec3>& positions) {
  std::vector<Vec3> n(mesh.num_vertices(), Vec3::Zero());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Vec3 a = face_vector_area2(mesh, positions.data(), f);
    for (int v : mesh.face_vertices(f)) n[v] += a;
  }
  for (Vec3& x : n) {
    const double len = x.norm();
    if (len > 0) x /= len;
  }
  return n;
}

}  // namespace detail

namespace {

void check_write(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                 const Fields& fields, const VertexAttributes& attributes) {
  const size_t nv = mesh.num_vertices();
  if (positions.size() != nv)
    throw InputError(fmt::format("{}: {} positions given for a mesh of {} vertices", path,
                                 positions.size(), nv));
  for (size_t v = 0; v < positions.size(); ++v)
    if (!positions[v].allFinite())
      throw InputError(fmt::format("{}: vertex {} has non-finite coordinates ({}, {}, {}); nothing was written", path,
                                   v, positions[v].x(), positions[v].y(), positions[v].z()));
  for (const auto* list : {&fields.vertex, &fields.face})
    for (const auto& f : *list)
      for (size_t i = 0; i < f.values.size(); ++i)
        if (std::isinf(f.values[i]))
          throw InputError(fmt::format("{}: field '{}' is infinite at {} {}; nothing was written", path, f.name,
                                       list == &fields.vertex ? "vertex" : "face", i));
  if (!attributes.colour.empty() && attributes.colour.size() != nv)
    throw InputError(fmt::format("{}: {} vertex colours given for a mesh of {} vertices", path,
                                 attributes.colour.size(), nv));
  if (!attributes.uv.empty() && attributes.uv.size() != nv)
    throw InputError(fmt::format("{}: {} texture coordinates given for a mesh of {} vertices", path,
                                 attributes.uv.size(), nv));
}

}  // namespace

void write_mesh(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                const Fields& fields, const VertexAttributes& attributes) {
  const Format format = kind_of(path, true).format;
  check_write(path, mesh, positions, fields, attributes);
  switch (format) {
    case Format::kObj:
      write_file_atomically(path, detail::obj_text(mesh, positions, attributes));
      break;
    case Format::kOff: write_file_atomically(path, detail::off_text(mesh, positions)); break;
    case Format::kPly:
      write_file_atomically(path, detail::ply_bytes(path, mesh, positions, fields, attributes));
      break;
    case Format::kStl:
      write_file_atomically(path, detail::stl_bytes(mesh, positions, StlEncoding::kBinary));
      break;
  }
}

void write_stl(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
               StlEncoding encoding) {
  if (kind_of(path, true).format != Format::kStl)
    throw InputError(fmt::format("{}: write_stl needs a file name ending in .stl", path));
  check_write(path, mesh, positions, {}, {});
  write_file_atomically(path, detail::stl_bytes(mesh, positions, encoding));
}

std::string attributes_not_written(const std::string& path, const VertexAttributes& attributes) {
  const Format format = kind_of(path, true).format;
  if (format == Format::kObj || format == Format::kPly) return "";
  return attributes.names();
}

}  // namespace kappa
