#pragma once
// Reading and writing meshes. Formats by extension (case-insensitive):
//   .obj  (faces of any degree; vertex colours "v x y z r g b", vt, vn);
//   .off  (ASCII, with comments, CRLF, records split over lines; and binary OFF);
//   .ply  (ASCII and binary little/big endian);
//   .stl  (ASCII and binary). STL stores every triangle with its own three corners:
//         the reader welds corners with exactly equal coordinates (bit for bit, after
//         parsing; -0 and +0 are equal) into one vertex, numbered in order of first
//         appearance, and nothing else (near-equal corners stay apart).
// Reading also accepts any of these gzip-compressed (.obj.gz, .off.gz, .ply.gz,
// .stl.gz); messages then count lines and bytes of the decompressed data. Writing
// compressed files is not supported.
// Readers validate through Mesh::build and throw InputError naming the file, the line,
// byte or element, and the problem. docs/formats.md describes each format's details.
#include <kappa/export.h>
#include <kappa/fields.h>
#include <kappa/mesh.h>
#include <kappa/mesh_repair.h>

#include <array>
#include <string>
#include <vector>

namespace kappa {

// Per-vertex attributes of an OBJ or PLY input that the writers carry to a result with
// the input's connectivity (same vertices and faces). Normals are not stored: a file
// that had normals gets normals recomputed from the written positions.
struct KAPPA_API VertexAttributes {
  std::vector<Vec3> colour;                 // RGB in [0, 1] per vertex; empty if none
  std::vector<std::array<double, 2>> uv;    // texture coordinates per vertex; empty if none
  bool normals = false;                     // the input had vertex normals
  // What the input had that is not carried (e.g. "groups (g/o)", "per-corner texture
  // coordinates"), for a one-line notice.
  std::vector<std::string> dropped;

  bool empty() const { return colour.empty() && uv.empty() && !normals; }
  // The attributes present, e.g. "colours, UVs, normals" ("" if none).
  std::string names() const;
};

struct KAPPA_API LoadedMesh {
  Mesh mesh;
  Fields fields;                      // vertex/face properties found in a PLY (besides x y z)
  VertexAttributes attributes;        // colours, UVs, normals of an OBJ or PLY
  std::vector<std::string> warnings;  // e.g. unreferenced vertices kept in place
  RepairReport repair;                // what read_mesh(path, {.repair = true}) changed
};

struct KAPPA_API ReadOptions {
  // Repair the soup before validating it (kappa/mesh_repair.h); the attributes and
  // vertex fields of split vertices are copied, face fields are dropped if faces were.
  bool repair = false;
};

// Reads the polygon soup of a file without validating the mesh.
KAPPA_API PolygonSoup read_polygon_soup(const std::string& path, Fields* fields = nullptr,
                              VertexAttributes* attributes = nullptr);
// Reads and validates.
KAPPA_API LoadedMesh read_mesh(const std::string& path);
KAPPA_API LoadedMesh read_mesh(const std::string& path, const ReadOptions& options);

// Writes `mesh` with `positions` (same count and order as the mesh's vertices),
// optional fields and optional vertex attributes (each of the mesh's vertex count).
// .obj ignores fields and writes colours ("v x y z r g b"), UVs (vt) and normals (vn);
// .ply writes fields as float64 properties (the field named "quality" too, which
// MeshLab colours by) and attributes as red green blue (uchar), nx ny nz, s t (float);
// .off and .stl write neither (see attributes_not_written). .stl is binary STL,
// polygons split into fan triangles. The file is written to a temporary name in the
// same folder and renamed, so a failure leaves an existing file untouched. Throws
// InputError for an unknown extension or unwritable folder, and refuses (InputError,
// nothing written) non-finite coordinates and infinite field values; NaN in a field
// marks a value that is undefined there (e.g. a curvature without a fit at a vertex)
// and is written as such.
KAPPA_API void write_mesh(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                const Fields& fields = {}, const VertexAttributes& attributes = {});
inline void write_mesh(const std::string& path, const Mesh& mesh, const Fields& fields = {}) {
  write_mesh(path, mesh, mesh.positions(), fields);
}

// STL in either encoding (write_mesh writes binary). Atomic like write_mesh.
enum class StlEncoding { kBinary, kAscii };
KAPPA_API void write_stl(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
               StlEncoding encoding);

// The attributes of `attributes` that a file named `path` cannot hold (by its format),
// e.g. "colours, UVs" for an .off or .stl output; "" if all are written.
KAPPA_API std::string attributes_not_written(const std::string& path, const VertexAttributes& attributes);

// Writes `text` to `path` atomically (temporary file in the same folder, then rename).
KAPPA_API void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace kappa
