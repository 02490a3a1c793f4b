// libFuzzer: the OBJ reader (framework/src/io/io_obj.cpp), validation, write and read back.
#include "fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace kappa;
  return fuzz::read_mesh_bytes(
      data, size, [](const std::string& b) { return detail::read_obj("fuzz.obj", b, nullptr); },
      [](const Mesh& m) { return detail::obj_text(m, m.positions(), {}); });
}
