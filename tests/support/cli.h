#pragma once
// Running the kappa executable from tests: exit status, stdout and stderr.
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace kappa::test {

struct CommandResult {
  int status = -1;
  std::string out, err;
};

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh temporary folder, removed at scope exit.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char tmpl[] = "/tmp/kappa-test-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

// Lines of a captured output (its newline characters).
inline int count_lines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Runs `kappa ARGS` in `dir` (arguments are passed through the shell: quote them), with
// the environment assignments `env` (e.g. "KAPPA_THREADS=2") if given.
inline CommandResult kappa(const std::string& args, const TempDir& dir, const std::string& env = "") {
  const std::string out = dir / ".stdout", err = dir / ".stderr";
  const std::string cmd = "cd '" + dir.path.string() + "' && " + (env.empty() ? "" : "env " + env + " ") + "'" +
                          std::string(KAPPA_EXECUTABLE) + "' " + args +
                          " > '" + out + "' 2> '" + err + "' < /dev/null";
  CommandResult r;
  const int s = std::system(cmd.c_str());
  r.status = WIFEXITED(s) ? WEXITSTATUS(s) : -1;
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

}  // namespace kappa::test
