// `regrasp replay PLAN.json [--report OUT.json] [--html OUT.html] [--figures DIR] [--no-verify]`
//
// Reads a plan file (FORMATS.md "Plan file", strict: a bad plan, a NaN included, is one line on
// stderr with the JSON path, exit 1, no output), verifies it against the model (core/verify.hpp:
// every sample recomputed from the embedded task), prints the verification summary on stdout,
// and then writes the requested outputs:
//
//   --report OUT.json  the verification report as JSON (core/verify.hpp report_to_json), atomically
//   --html OUT.html    the self-contained browser viewer (tools/viewer_html.hpp), atomically
//   --figures DIR      Fig. 8(a)-style strobe picture and Fig. 8(b)-style mu_T(phi) plot, PNG and
//                      SVG, via gnuplot (tools/figures.hpp), atomically into DIR
//   --no-verify        skip the verification (outputs of hand-made, non-physical plans)
//
// Order and exit code: load, verify, write every requested output, then exit 1 when the
// verification found a violation ("regrasp: plan violates ..." on stderr). A plan that loads but
// fails verification still gets its report, viewer and figures (they are how one looks at what
// is wrong); a plan that does not load gets nothing. A plan whose embedded task is not a valid
// task file cannot be verified (exit 1, "cannot verify: task...: <cause>"); it still gets its
// viewer, but no report or figures (both need the task).
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"
#include "core/verify.hpp"
#include "tools/cli.hpp"
#include "tools/figures.hpp"
#include "tools/viewer_html.hpp"

#include <iostream>
#include <memory>
#include <string>

namespace regrasp::cli {
namespace {

struct ReplayOptions {
  std::string plan;
  std::string report;   // --report: verification report, empty = none
  std::string html;     // --html: viewer output, empty = none
  std::string figures;  // --figures: directory, empty = none
  bool no_verify = false;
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

// The verification report; `error` is set instead when the plan cannot be verified at all (its
// embedded task is not a valid task file, or its geometry is rejected by the model).
VerifyReport verify(const LoadedPlan& p, std::string& error) {
  try {
    return verify_plan(p.plan);
  } catch (const io::InputError& e) {
    error = std::string("cannot verify: ") + e.what();
  } catch (const std::invalid_argument& e) {
    error = std::string("cannot verify: ") + e.what();
  }
  return {};
}

void write_report(const VerifyReport& r, const std::string& out) {
  try {
    io::write_file_atomic(out, io::dump_json_checked(report_to_json(r), 1));
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  }
}

void write_html(const LoadedPlan& p, const std::string& out) {
  try {
    io::write_file_atomic(out, render_viewer_html(p.doc));
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  }
}

void write_figures(const LoadedPlan& p, const std::string& dir) {
  try {
    for (const std::string& f : write_plan_figures(p.plan, dir)) std::cout << "wrote " << f << "\n";
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  } catch (const FigureError& e) {
    throw Failure(std::string("figures: ") + e.what());
  } catch (const io::InputError& e) {
    throw Failure(std::string("figures: ") + e.what());
  }
}

void run_replay(const ReplayOptions& o) {
  const LoadedPlan p = load_plan(o.plan);
  VerifyReport report;
  std::string error;
  if (!o.no_verify) {
    report = verify(p, error);
    if (error.empty()) std::cout << format_report(report) << std::flush;
    else std::cout << "verify: " << error << "\n" << std::flush;
    if (!o.report.empty() && error.empty()) write_report(report, o.report);
  }
  if (!o.html.empty()) write_html(p, o.html);
  if (!o.figures.empty() && error.empty()) write_figures(p, o.figures);
  if (!error.empty()) throw Failure(o.plan + ": " + error);
  if (!o.no_verify && !report.ok()) {
    std::string which;
    for (const CheckResult& c : report.checks)
      if (c.violations > 0) which += (which.empty() ? "" : ", ") + c.name + " (" + std::to_string(c.violations) + ")";
    throw Failure(o.plan + ": plan violates " + which);
  }
}

void setup_replay(CLI::App& sub) {
  auto o = std::make_shared<ReplayOptions>();
  sub.add_option("plan", o->plan, "plan file (regrasp-plan/1)")->required();
  sub.add_option("--report", o->report, "write the verification report as JSON to this file");
  sub.add_option("--html", o->html, "write a self-contained HTML viewer of the plan to this file");
  sub.add_option("--figures", o->figures, "write the strobe and mu_T(phi) figures (PNG, SVG) into this directory");
  auto* nv = sub.add_flag("--no-verify", o->no_verify, "skip the verification (write the outputs only)");
  nv->excludes(sub.get_option("--report"));
  sub.callback([o]() { run_replay(*o); });
}

const bool registered =
    add_command("replay", "verify a plan against the model; --html viewer, --figures paper figures", &setup_replay);

}  // namespace
}  // namespace regrasp::cli
