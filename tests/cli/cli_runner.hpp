// Runs the `regrasp` executable in a shell and captures exit code, stdout and stderr.
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace regrasp::test {

inline const std::string kRegraspExe = std::string(REGRASP_BINARY_DIR) + "/bin/regrasp";

inline std::string read_text(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// A fresh directory under the system temp dir, removed at scope exit.
struct ScratchDir {
  std::filesystem::path path;
  ScratchDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() / ("regrasp-test-" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~ScratchDir() { std::filesystem::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// Runs `cmd` in a shell; its exit code, or -1 when it did not exit normally.
inline int run_shell(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct CommandResult {
  int code = -1;
  std::string out, err;
};

// `args` is appended to the executable's path verbatim (quote file names yourself).
inline CommandResult run_regrasp(const std::string& args) {
  ScratchDir dir;
  const std::string out = dir.file("stdout"), err = dir.file("stderr");
  CommandResult r;
  r.code = run_shell(kRegraspExe + " " + args + " > '" + out + "' 2> '" + err + "' < /dev/null");
  r.out = read_text(out);
  r.err = read_text(err);
  return r;
}

}  // namespace regrasp::test
