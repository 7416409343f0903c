// Subcommand registry of the `regrasp` command line. Each cmd_*.cpp registers itself:
//
//   static const bool registered = regrasp::cli::add_command("measure", &setup_measure);
//
// where setup_measure(CLI::App& sub) declares the options and sets sub.callback(...). A callback
// reports failure by throwing regrasp::cli::Failure (printed as one line on stderr, exit 1) or by
// calling regrasp::cli::set_exit_code.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <stdexcept>
#include <string>

namespace regrasp::cli {

using Setup = std::function<void(CLI::App& sub)>;

bool add_command(const std::string& name, const std::string& description, Setup setup);

// A user-facing failure: the message is printed as "regrasp: <message>".
struct Failure : std::runtime_error {
  int code;
  explicit Failure(const std::string& what, int exit_code = 1)
      : std::runtime_error(what), code(exit_code) {}
};

void set_exit_code(int code);

}  // namespace regrasp::cli
