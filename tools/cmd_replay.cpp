// `regrasp replay PLAN.json [--report OUT.json] [--html OUT.html] [--figures DIR] [--no-verify]
//                 [--physics [--angle-tol DEG] [--position-tol FRACTION] [--slip-tol FRACTION]
//                  [--timestep S] [--tracking-frequency W] [--controller object|joint-pd]
//                  [--object-frequency W] [--force-gain K]] [--mjcf OUT.xml]`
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
//   --physics          after the verification, replay the plan in MuJoCo (planner/physics.hpp):
//                      the plan's torques plus feedback drive a simulated hand, and the object
//                      must end within --angle-tol (default 2 deg) and --position-tol (default
//                      0.02 of the object's length) of the planned final pose, no contact may slip
//                      more than --slip-tol (default 0.01 of the length) or be lost, MuJoCo must not
//                      warn. --timestep overrides the integration step (default 0.5 ms),
//                      --tracking-frequency the PD gains' natural frequency. --controller picks
//                      the hand's controller (planner/physics_controller.hpp): object (default:
//                      the loop is closed on the object's pose through the holding fingers,
//                      natural frequency --object-frequency, default 50 rad/s, internal-force
//                      feedback gain --force-gain, default 0.25, squeeze guard up to
//                      --max-squeeze times the plan's internal force, default 3; the fingers out
//                      of the grasp on
//                      PD at --tracking-frequency, default 100 rad/s) or joint-pd (every joint on
//                      PD at --tracking-frequency, default the task's planner.servo_frequency,
//                      else 20 rad/s). The summary is printed after the verification's; with
//                      --report the JSON report
//                      gets a "physics" member (the whole report is {"physics": ...} with
//                      --no-verify). Planar plans only.
//   --mjcf OUT.xml     write the MJCF model the physics replay uses (open it in MuJoCo's viewer),
//                      atomically; with or without --physics
//
// Order and exit code: load, verify, simulate, write every requested output, then exit 1 when the
// verification found a violation ("regrasp: plan violates ..." on stderr) or the physics check
// failed ("regrasp: plan fails the physics check: ..."). A plan that loads but
// fails verification still gets its report, viewer and figures (they are how one looks at what
// is wrong); a plan that does not load gets nothing. A plan whose embedded task is not a valid
// task file cannot be verified (exit 1, "cannot verify: task...: <cause>"); it still gets its
// viewer, but no report or figures (both need the task).
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"
#include "core/verify.hpp"
#include "planner/physics.hpp"
#include "tools/cli.hpp"
#include "tools/figures.hpp"
#include "tools/viewer_html.hpp"

#include <iostream>
#include <memory>
#include <optional>
#include <string>

namespace regrasp::cli {
namespace {

struct ReplayOptions {
  std::string plan;
  std::string report;   // --report: verification report, empty = none
  std::string html;     // --html: viewer output, empty = none
  std::string figures;  // --figures: directory, empty = none
  bool no_verify = false;
  bool physics = false;
  std::string mjcf;  // --mjcf: model output, empty = none
  std::string controller = "object";  // --controller
  planner::PhysicsOptions physics_options;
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

// The physics report; `error` is set instead when the plan cannot be simulated.
std::optional<planner::PhysicsReport> simulate(const LoadedPlan& p, const planner::PhysicsOptions& o,
                                               std::string& error) {
  try {
    return planner::simulate_plan(p.plan, o);
  } catch (const planner::PhysicsError& e) {
    error = e.what();
  } catch (const io::InputError& e) {
    error = std::string("cannot simulate: ") + e.what();
  } catch (const std::invalid_argument& e) {
    error = std::string("cannot simulate: ") + e.what();
  }
  return std::nullopt;
}

// The verification report (when verified) with the physics report as its "physics" member.
void write_report(const VerifyReport* r, const planner::PhysicsReport* physics, const std::string& out) {
  try {
    io::Json doc = r ? report_to_json(*r) : io::Json::object();
    if (physics) doc["physics"] = planner::physics_report_to_json(*physics);
    io::write_file_atomic(out, io::dump_json_checked(doc, 1));
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  }
}

void write_mjcf(const LoadedPlan& p, const planner::PhysicsOptions& o, const std::string& out) {
  try {
    io::write_file_atomic(out, planner::build_mjcf(p.plan, o));
  } catch (const planner::PhysicsError& e) {
    throw Failure(std::string("mjcf: ") + e.what());
  } catch (const io::InputError& e) {
    throw Failure(std::string("mjcf: ") + e.what());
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
  }
  std::optional<planner::PhysicsReport> physics;
  std::string physics_error;
  if (o.physics && error.empty()) {
    physics = simulate(p, o.physics_options, physics_error);
    if (physics) std::cout << planner::format_physics_report(*physics) << std::flush;
    else std::cout << "physics: " << physics_error << "\n" << std::flush;
  }
  if (!o.report.empty() && error.empty() && (!o.no_verify || physics))
    write_report(o.no_verify ? nullptr : &report, physics ? &*physics : nullptr, o.report);
  if (!o.mjcf.empty()) write_mjcf(p, o.physics_options, o.mjcf);
  if (!o.html.empty()) write_html(p, o.html);
  if (!o.figures.empty() && error.empty()) write_figures(p, o.figures);
  if (!error.empty()) throw Failure(o.plan + ": " + error);
  std::string failure;
  if (!o.no_verify && !report.ok()) {
    std::string which;
    for (const CheckResult& c : report.checks)
      if (c.violations > 0) which += (which.empty() ? "" : ", ") + c.name + " (" + std::to_string(c.violations) + ")";
    failure = "plan violates " + which;
  }
  if (!physics_error.empty()) failure += (failure.empty() ? "" : "; ") + physics_error;
  else if (physics && !physics->ok())
    failure += (failure.empty() ? "" : "; ") + std::string("plan fails the physics check: ") + physics->failures.front() +
               (physics->failures.size() > 1 ? " (and " + std::to_string(physics->failures.size() - 1) + " more)" : "");
  if (!failure.empty()) throw Failure(o.plan + ": " + failure);
}

void setup_replay(CLI::App& sub) {
  auto o = std::make_shared<ReplayOptions>();
  sub.add_option("plan", o->plan, "plan file (regrasp-plan/1)")->required();
  sub.add_option("--report", o->report, "write the verification report (with --physics: and the physics report) as JSON to this file");
  sub.add_option("--html", o->html, "write a self-contained HTML viewer of the plan to this file");
  sub.add_option("--figures", o->figures, "write the strobe and mu_T(phi) figures (PNG, SVG) into this directory");
  sub.add_flag("--no-verify", o->no_verify, "skip the verification (write the outputs only)");
  auto* ph = sub.add_flag("--physics", o->physics, "replay the plan in MuJoCo and check that the object follows it");
  sub.add_option("--mjcf", o->mjcf, "write the MuJoCo model (MJCF) of the physics replay to this file");
  planner::PhysicsOptions& po = o->physics_options;
  sub.add_option("--angle-tol", po.angle_tolerance_deg, "physics: final angle tolerance (deg)")
      ->capture_default_str()->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--position-tol", po.position_tolerance, "physics: final position tolerance (fraction of the object length)")
      ->capture_default_str()->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--slip-tol", po.slip_tolerance, "physics: slip threshold per contact (fraction of the object length)")
      ->capture_default_str()->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--timestep", po.timestep, "physics: integration timestep (s)")->capture_default_str()->check(CLI::PositiveNumber);
  sub.add_option("--tracking-frequency", po.tracking_frequency,
                 "physics: natural frequency of the joints' PD tracking (rad/s; joint-pd default: the task's planner.servo_frequency, else 20; object: the free fingers', default 100)")
      ->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--controller", o->controller,
                 "physics: object (closes the loop on the object's pose through the holding fingers, default) or joint-pd")
      ->needs(ph);
  sub.add_option("--object-frequency", po.object_control.frequency,
                 "physics: natural frequency of the object controller's loop (rad/s)")
      ->capture_default_str()->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--force-gain", po.object_control.force_gain,
                 "physics: the object controller's internal-force feedback gain (0: none)")
      ->capture_default_str()->check(CLI::NonNegativeNumber)->needs(ph);
  sub.add_option("--max-squeeze", po.object_control.max_squeeze,
                 "physics: the object controller's largest factor on the plan's internal force to keep the cone margins (1: never)")
      ->capture_default_str()->check(CLI::Range(1.0, 100.0))->needs(ph);
  sub.callback([o]() {
    const auto controller = planner::parse_controller(o->controller);
    if (!controller) throw Failure("--controller: expected joint-pd or object, found '" + o->controller + "'");
    o->physics_options.controller = *controller;
    // The verification report needs the verification; the physics one can stand alone.
    if (o->no_verify && !o->report.empty() && !o->physics)
      throw Failure("--report needs the verification or --physics (drop --no-verify)");
    run_replay(*o);
  });
}

const bool registered =
    add_command("replay", "verify a plan against the model; --physics MuJoCo check, --html viewer, --figures paper figures",
                &setup_replay);

}  // namespace
}  // namespace regrasp::cli
