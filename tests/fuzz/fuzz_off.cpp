// libFuzzer: the OFF reader, ASCII and binary (framework/src/io/io_off.cpp), validation,
// write and read back.
#include "fuzz_mesh_reader.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace kappa;
  return fuzz::read_mesh_bytes(
      data, size, [](const std::string& b) { return detail::read_off("fuzz.off", b); },
      [](const Mesh& m) { return detail::off_text(m, m.positions()); });
}
