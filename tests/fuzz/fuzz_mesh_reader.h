#pragma once
// One libFuzzer body for the mesh readers: the bytes as a file of one format. A reader
// either returns a polygon soup or throws kappa::Error (a clear one-line message); any
// other exception, a crash, a leak or a sanitizer report is a finding. A soup that reads
// is validated (Mesh::build), and a mesh that builds is written and read back with the
// same faces.
#include <kappa/error.h>
#include <kappa/mesh.h>

#include <io/io_formats.h>

#include <cstdint>
#include <cstdlib>
#include <string>

namespace kappa::fuzz {

template <class Read, class Write>
int read_mesh_bytes(const uint8_t* data, size_t size, Read read, Write write) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  PolygonSoup soup;
  try {
    soup = read(bytes);
  } catch (const kappa::Error&) {
    return 0;
  }
  Mesh mesh;
  try {
    mesh = Mesh::build(std::move(soup), "fuzz");
  } catch (const kappa::Error&) {
    return 0;
  }
  const std::string written = write(mesh);
  PolygonSoup again = read(written);  // our own output must read back (no throw allowed)
  if (again.num_faces() != mesh.num_faces() || again.points.size() != static_cast<size_t>(mesh.num_vertices()))
    std::abort();
  return 0;
}

}  // namespace kappa::fuzz
