#pragma once
// Running the kappa executable from tests: a temporary folder per test, the command's
// exit status and its combined output, and PNG decoding for checking pictures.
#include <fmt/format.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace kappa::cli_test {

struct CommandResult {
  int status = -1;  // exit status, -1 if the process did not exit normally
  std::string output;  // stdout and stderr
};

inline CommandResult run_command(const std::string& command) {
  CommandResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

inline std::string shell_quote(const std::filesystem::path& p) { return fmt::format("'{}'", p.string()); }

inline CommandResult run_kappa(const std::string& args) {
  return run_command(fmt::format("'{}' {}", KAPPA_EXECUTABLE, args));
}

// A fresh folder under the system temp folder, removed at the end of the scope.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name) {
    path = std::filesystem::temp_directory_path() / fmt::format("kappa_test_{}_{}", name, ::getpid());
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::filesystem::path operator/(const std::string& s) const { return path / s; }
};

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct Png {
  int width = 0, height = 0;
  std::vector<unsigned char> rgb;  // 3 bytes per pixel, top row first
  std::array<int, 3> at(int x, int y) const {
    const unsigned char* q = &rgb[3 * (static_cast<size_t>(y) * width + x)];
    return {q[0], q[1], q[2]};
  }
};

// Decodes a PNG (stb_image, in test_cli_png.cpp); width 0 if it cannot be read.
Png read_png(const std::filesystem::path& p);

}  // namespace kappa::cli_test
