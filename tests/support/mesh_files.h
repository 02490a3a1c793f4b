#pragma once
// Helpers of the mesh reader tests: a scratch folder, raw bytes in and out, binary
// values, and the reader's error message for a file.
#include <doctest/doctest.h>

#include <kappa/error.h>
#include <kappa/mesh_io.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

namespace kappa::test {

// A fresh folder under the system temp folder, removed with its contents.
struct ScratchFolder {
  std::filesystem::path path;
  explicit ScratchFolder(const std::string& prefix = "kappa_test_mesh_") {
    static int counter = 0;
    path = std::filesystem::temp_directory_path() /
           (prefix + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(path);
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Appends `value`'s bytes, big- or little-endian.
template <class T>
void put(std::string& out, T value, bool big = false) {
  char b[sizeof(T)];
  std::memcpy(b, &value, sizeof(T));
  if (big != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
  out.append(b, sizeof(T));
}

// The InputError read_mesh gives for `path`, or "(no error)".
inline std::string read_error(const std::string& path) {
  try {
    kappa::read_mesh(path);
  } catch (const kappa::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

inline bool contains(const std::string& s, const std::string& part) {
  if (s.find(part) != std::string::npos) return true;
  MESSAGE("\"" << s << "\" does not contain \"" << part << "\"");
  return false;
}

}  // namespace kappa::test
