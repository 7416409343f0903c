#include "core/io/atomic_write.hpp"

#include "core/io/json_reader.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace regrasp::io {
namespace {

std::string errno_text() { return std::strerror(errno); }

std::string directory_of(const std::string& filename) {
  const auto slash = filename.rfind('/');
  if (slash == std::string::npos) return ".";
  if (slash == 0) return "/";
  return filename.substr(0, slash);
}

std::string base_of(const std::string& filename) {
  const auto slash = filename.rfind('/');
  return slash == std::string::npos ? filename : filename.substr(slash + 1);
}

// Permissions a plain open(O_CREAT, 0666) would give, honouring the umask (mkstemp uses 0600).
mode_t default_mode() {
  const mode_t mask = ::umask(0);
  ::umask(mask);
  return static_cast<mode_t>(0666 & ~mask);
}

// Writes one temporary file next to `filename`; returns its name. Throws on failure (no file left).
std::string write_temp(const std::string& filename, const std::string& contents) {
  if (filename.empty()) throw OutputError("cannot write a file with an empty name");
  const std::string base = base_of(filename);
  if (base.empty() || base == "." || base == "..")
    throw OutputError("cannot write '" + filename + "': not a file name");
  std::string tmpl = directory_of(filename) + "/." + base + ".tmp.XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  const int fd = ::mkstemp(buf.data());
  if (fd < 0) throw OutputError("cannot write '" + filename + "': " + errno_text());
  const std::string tmp(buf.data());
  auto fail = [&](const std::string& what) {
    const std::string why = errno_text();
    ::close(fd);
    ::unlink(tmp.c_str());
    throw OutputError("cannot write '" + filename + "': " + what + ": " + why);
  };
  if (::fchmod(fd, default_mode()) != 0) fail("chmod");
  const char* p = contents.data();
  std::size_t left = contents.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write");
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync");
  if (::close(fd) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    throw OutputError("cannot write '" + filename + "': close: " + why);
  }
  return tmp;
}

}  // namespace

void write_file_atomic(const std::string& filename, const std::string& contents) {
  write_files_atomic({{filename, contents}});
}

void write_files_atomic(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> temps;
  try {
    for (const auto& [name, contents] : files) temps.push_back(write_temp(name, contents));
  } catch (...) {
    for (const auto& t : temps) ::unlink(t.c_str());
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (::rename(temps[i].c_str(), files[i].first.c_str()) != 0) {
      const std::string why = errno_text();
      for (std::size_t j = i; j < temps.size(); ++j) ::unlink(temps[j].c_str());
      throw OutputError("cannot write '" + files[i].first + "': rename: " + why);
    }
  }
}

void check_finite(const nlohmann::json& value, const std::string& path) {
  if (value.is_number_float()) {
    const double v = value.get<double>();
    if (!std::isfinite(v))
      throw OutputError((path.empty() ? std::string("(root)") : path) +
                            ": refusing to write a non-finite number (" +
                            (std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf")) + ")",
                        path);
  } else if (value.is_object()) {
    for (auto it = value.begin(); it != value.end(); ++it)
      check_finite(it.value(), child_path(path, it.key().c_str()));
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) check_finite(value[i], child_path(path, i));
  }
}

std::string dump_json_checked(const nlohmann::json& value, int indent) {
  check_finite(value);
  return value.dump(indent, ' ', false, nlohmann::json::error_handler_t::strict) + "\n";
}

}  // namespace regrasp::io
