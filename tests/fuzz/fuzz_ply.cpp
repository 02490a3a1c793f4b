// libFuzzer: the PLY reader, ASCII and binary (framework/src/io/io_ply.cpp), with its
// fields and attributes, validation, write and read back.
#include "fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace kappa;
  return fuzz::read_mesh_bytes(
      data, size,
      [](const std::string& b) {
        Fields fields;
        VertexAttributes attributes;
        return detail::read_ply("fuzz.ply", b, &fields, &attributes);
      },
      [](const Mesh& m) { return detail::ply_bytes("fuzz.ply", m, m.positions(), {}, {}); });
}
