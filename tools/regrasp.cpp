// The `regrasp` command line: registers every subcommand (cmd_*.cpp) and dispatches.
#include "tools/cli.hpp"

#include <cstdio>
#include <exception>
#include <iostream>
#include <map>
#include <utility>

namespace regrasp::cli {
namespace {
struct Entry {
  std::string description;
  Setup setup;
};
std::map<std::string, Entry>& registry() {
  static std::map<std::string, Entry> r;
  return r;
}
int g_exit_code = 0;
}  // namespace

bool add_command(const std::string& name, const std::string& description, Setup setup) {
  registry()[name] = Entry{description, std::move(setup)};
  return true;
}

void set_exit_code(int code) { g_exit_code = code; }

}  // namespace regrasp::cli

int main(int argc, char** argv) {
  using namespace regrasp::cli;
  CLI::App app{"regrasp: task-oriented accuracy measure, contact optimisation and regrasp planning"};
  app.require_subcommand(1);
  for (auto& [name, entry] : registry()) {
    CLI::App* sub = app.add_subcommand(name, entry.description);
    entry.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const Failure& e) {
    std::cerr << "regrasp: " << e.what() << "\n";
    return e.code;
  } catch (const std::exception& e) {
    std::cerr << "regrasp: " << e.what() << "\n";
    return 1;
  }
  std::fflush(stdout);
  return g_exit_code;
}
