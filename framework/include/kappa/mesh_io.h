#pragma once
// Reading and writing meshes. Formats by extension: .obj (tinyobjloader), .off
// (ASCII, with comments, CRLF, records split over lines; and binary OFF), .ply (ASCII
// and binary little/big endian). Readers validate through Mesh::build and throw
// InputError naming the file, the line or element, and the problem.
#include <kappa/fields.h>
#include <kappa/mesh.h>

#include <string>
#include <vector>

namespace kappa {

struct LoadedMesh {
  Mesh mesh;
  Fields fields;                      // vertex/face properties found in a PLY (besides x y z)
  std::vector<std::string> warnings;  // e.g. unreferenced vertices kept in place
};

// Reads the polygon soup of a file without validating the mesh.
PolygonSoup read_polygon_soup(const std::string& path, Fields* fields = nullptr);
// Reads and validates.
LoadedMesh read_mesh(const std::string& path);

// Writes `mesh` with `positions` (same count and order as the mesh's vertices) and
// optional fields. .obj ignores fields; .ply writes them as float64 properties (the
// field named "quality" too, which MeshLab colours by). The file is written to a
// temporary name in the same folder and renamed, so a failure leaves an existing
// file untouched. Throws InputError for an unknown extension or unwritable folder, and
// refuses (InputError, nothing written) non-finite coordinates and infinite field
// values; NaN in a field marks a value that is undefined there (e.g. a curvature
// without a fit at a vertex) and is written as such.
void write_mesh(const std::string& path, const Mesh& mesh, const std::vector<Vec3>& positions,
                const Fields& fields = {});
inline void write_mesh(const std::string& path, const Mesh& mesh, const Fields& fields = {}) {
  write_mesh(path, mesh, mesh.positions(), fields);
}

// Writes `text` to `path` atomically (temporary file in the same folder, then rename).
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace kappa
