// A progress line for long commands (plan, replay --trials): one line on stderr, rewritten in
// place, and only when stderr is a terminal (logs and pipes get nothing). Cleared when done.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <string>

namespace regrasp::cli {

class ProgressLine {
 public:
  ProgressLine() : tty_(isatty(STDERR_FILENO) == 1) {}
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  ~ProgressLine() { clear(); }

  bool active() const { return tty_; }
  // Replaces the line with `text` (cut to 100 characters).
  void show(const std::string& text) {
    if (!tty_) return;
    std::fprintf(stderr, "\r\033[K%s", text.substr(0, 100).c_str());
    std::fflush(stderr);
    shown_ = true;
  }
  void clear() {
    if (!shown_) return;
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    shown_ = false;
  }

 private:
  bool tty_ = false;
  bool shown_ = false;
};

}  // namespace regrasp::cli
