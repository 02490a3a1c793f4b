// Format dispatch by extension, whole-file reading, atomic writing.
#include <kappa/mesh_io.h>

#include "io_formats.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <unistd.h>

namespace kappa {

namespace {

enum class Format { kObj, kOff, kPly };

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

// The format of `path` by its extension (case-insensitive).
Format format_of(const std::string& path) {
  const std::string name = lower(std::filesystem::path(path).filename().string());
  const size_t dot = name.rfind('.');
  const std::string ext = dot == std::string::npos ? "" : name.substr(dot);
  if (ext == ".obj") return Format::kObj;
  if (ext == ".off") return Format::kOff;
  if (ext == ".ply") return Format::kPly;
  std::string shown = ext;
  std::string hint;
  if (ext == ".gz" || ext == ".bz2" || ext == ".xz" || ext == ".zip" || ext == ".zst") {
    const size_t dot2 = dot > 0 ? name.rfind('.', dot - 1) : std::string::npos;
    if (dot2 != std::string::npos) shown = name.substr(dot2);
    hint = "; decompress the file first";
  }
  if (ext.empty())
    throw InputError(fmt::format("{}: unsupported format (no extension; supported: .obj, .off, "
                                 ".ply)", path));
  throw InputError(fmt::format("{}: unsupported format '{}' (supported: .obj, .off, .ply){}", path,
                               shown, hint));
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

PolygonSoup read_polygon_soup(const std::string& path, Fields* fields) {
  const Format format = format_of(path);
  const std::string bytes = read_bytes(path);
  switch (format) {
    case Format::kObj: return detail::read_obj(path, bytes);
    case Format::kOff: return detail::read_off(path, bytes);
    case Format::kPly: return detail::read_ply(path, bytes, fields);
  }
  return {};
}

LoadedMesh read_mesh(const std::string& path) {
  LoadedMesh out;
  PolygonSoup soup = read_polygon_soup(path, &out.fields);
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

void write_mesh(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                const Fields& fields) {
  const Format format = format_of(path);
  if (static_cast<int>(positions.size()) != mesh.num_vertices())
    throw InputError(fmt::format("{}: {} positions given for a mesh of {} vertices", path,
                                 positions.size(), mesh.num_vertices()));
  switch (format) {
    case Format::kObj: write_file_atomically(path, detail::obj_text(mesh, positions)); break;
    case Format::kOff: write_file_atomically(path, detail::off_text(mesh, positions)); break;
    case Format::kPly:
      write_file_atomically(path, detail::ply_bytes(path, mesh, positions, fields));
      break;
  }
}

}  // namespace kappa
