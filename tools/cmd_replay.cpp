// `regrasp replay PLAN.json [--html OUT.html]`
//
// Reads a plan file (FORMATS.md "Plan file", strict: a bad plan is one line on stderr with the
// JSON path, exit 1, no output) and runs the requested replay actions in order. Each action is a
// small function taking the validated plan; more actions (e.g. re-checking the plan against the
// model) are added by declaring an option in setup_replay() and a step in run_replay().
//
//   --html OUT.html   write the self-contained browser viewer (tools/viewer_html.hpp), atomically
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"
#include "tools/cli.hpp"
#include "tools/viewer_html.hpp"

#include <memory>
#include <string>

namespace regrasp::cli {
namespace {

struct ReplayOptions {
  std::string plan;
  std::string html;  // --html: viewer output, empty = none
};

// The validated plan, both as the struct and as the canonical document.
struct LoadedPlan {
  Plan plan;
  io::Json doc;
};

LoadedPlan load_plan(const std::string& filename) {
  try {
    LoadedPlan p;
    p.plan = io::read_plan_file(filename);
    p.doc = io::plan_to_json(p.plan);
    return p;
  } catch (const io::InputError& e) {
    throw Failure(filename + ": " + e.what());
  }
}

void write_html(const LoadedPlan& p, const std::string& out) {
  try {
    io::write_file_atomic(out, render_viewer_html(p.doc));
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  }
}

void run_replay(const ReplayOptions& o) {
  const LoadedPlan p = load_plan(o.plan);
  if (!o.html.empty()) write_html(p, o.html);
}

void setup_replay(CLI::App& sub) {
  auto o = std::make_shared<ReplayOptions>();
  sub.add_option("plan", o->plan, "plan file (regrasp-plan/1)")->required();
  sub.add_option("--html", o->html, "write a self-contained HTML viewer of the plan to this file");
  sub.callback([o]() { run_replay(*o); });
}

const bool registered = add_command("replay", "replay a plan: --html writes a browser viewer", &setup_replay);

}  // namespace
}  // namespace regrasp::cli
