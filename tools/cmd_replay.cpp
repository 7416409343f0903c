// `regrasp replay PLAN.json [--report OUT.json] [--html OUT.html] [--figures DIR] [--no-verify]
//                 [--physics [--angle-tol DEG] [--position-tol FRACTION] [--slip-tol FRACTION]
//                  [--timestep S] [--tracking-frequency W] [--controller object|joint-pd]
//                  [--object-frequency W] [--force-gain K] [--max-squeeze F]
//                  [--trials N [--seed S] [--perturb SPEC] [--min-success R] [--threads T]
//                   [--trials-report OUT.json] [--trials-figure OUT.svg|OUT.png|DIR]]] [--mjcf OUT.xml]`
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
//   --band             recompute the plan's mu_T band under contact errors (planner/mu_band.hpp;
//                      --band-delta M, --band-friction F, --band-grid N, --band-every N as for
//                      `regrasp plan`), print it per phase and draw it in --html and --figures
//                      (the plan file is not changed). A plan that has a band prints it anyway.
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
//   --trials N         with --physics: after the plain replay, N Monte Carlo replays in perturbed
//                      worlds (planner/physics_trials.hpp), run on every core (--threads T to
//                      choose; the results do not depend on it). Trial i's world is drawn from a
//                      seed derived from --seed S (default 1) and i. --perturb SPEC gives the
//                      ranges, each drawn uniformly within +-value: "friction=0.2,mass=0.15,
//                      inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02" (the default; keys
//                      may be left out, meaning 0): friction coefficient, object mass and inertia
//                      scaled by 1 + u (values < 1), each contact placed u * L along the surface
//                      from the planned point, the start position off by u * L in x and y and the
//                      start angle by 2u rad, joint torque noise of that fraction of each joint's
//                      RMS planned torque (L: the object length). A bad SPEC is one line naming the
//                      key, exit 1, before anything runs. Prints the success rate, percentiles of
//                      the final errors and slips and the failed trials; --trials-report writes all
//                      of it with every trial's draws as JSON (FORMATS.md "Physics trials report"),
//                      --trials-figure the histogram and worst-trial error figure (tools/
//                      figures.hpp), both atomically. --min-success R (default 0.95): the trials'
//                      verdict, a success rate below R fails the command.
//   --mjcf OUT.xml     write the MJCF model the physics replay uses (open it in MuJoCo's viewer),
//                      atomically; with or without --physics
//
// Order and exit code: load, verify, simulate, write every requested output, then exit 1 when the
// verification found a violation ("regrasp: plan violates ..." on stderr) or the physics check
// failed ("regrasp: plan fails the physics check: ...") or, with --trials, when the success rate
// is below --min-success ("regrasp: plan passes N of M physics trials (..%) < min-success .."):
// the nominal replay's verdict counts as without --trials. A plan that loads but
// fails verification still gets its report, viewer and figures (they are how one looks at what
// is wrong); a plan that does not load gets nothing. A plan whose embedded task is not a valid
// task file cannot be verified (exit 1, "cannot verify: task...: <cause>"); it still gets its
// viewer, but no report or figures (both need the task).
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"
#include "core/verify.hpp"
#include "planner/physics.hpp"
#include "planner/physics_trials.hpp"
#include "core/io/scene_io.hpp"
#include "planner/mu_band.hpp"
#include "tools/band_cli.hpp"
#include "tools/cli.hpp"
#include "tools/figures.hpp"
#include "tools/progress.hpp"
#include "tools/viewer_html.hpp"
#include "planner/task_io.hpp"

#include <cstdint>
#include <cstdio>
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
  bool band = false;
  BandCli band_options;
  bool physics = false;
  std::string mjcf;  // --mjcf: model output, empty = none
  std::string controller = "object";  // --controller
  std::string free_reference = "quintic";  // --free-reference
  planner::PhysicsOptions physics_options;
  // --trials
  int trials = 0;  // 0: none
  std::uint64_t seed = 1;
  std::string perturb = kDefaultPerturb;
  double min_success = 0.95;
  int threads = 0;
  std::string trials_report, trials_figure;

  static constexpr const char* kDefaultPerturb = "friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02";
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
    // The whole embedded task file is read (its planner block too), then the plan verified.
    return verify_plan(io::parse_embedded_task(p.plan.task), p.plan);
  } catch (const io::InputError& e) {
    error = std::string("cannot verify: ") + e.what();
  } catch (const std::invalid_argument& e) {
    error = std::string("cannot verify: ") + e.what();
  }
  return {};
}

// run(), or nothing with `error` set when the plan cannot be simulated.
template <class Run>
auto simulated(Run run, std::string& error) -> std::optional<decltype(run())> {
  try {
    return run();
  } catch (const planner::PhysicsError& e) {
    error = e.what();
  } catch (const io::InputError& e) {
    error = std::string("cannot simulate: ") + e.what();
  } catch (const std::invalid_argument& e) {
    error = std::string("cannot simulate: ") + e.what();
  }
  return std::nullopt;
}

// The physics report; `error` is set instead when the plan cannot be simulated.
std::optional<planner::PhysicsReport> simulate(const LoadedPlan& p, const planner::PhysicsOptions& o,
                                               std::string& error) {
  return simulated([&] { return planner::simulate_plan(p.plan, o); }, error);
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

// The trials (the nominal replay is theirs); `error` is set instead when the plan cannot be
// simulated.
std::optional<planner::TrialsReport> simulate_trials(const LoadedPlan& p, const ReplayOptions& o, std::string& error) {
  planner::TrialsOptions to;
  to.trials = o.trials;
  to.seed = o.seed;
  to.ranges = planner::parse_perturbation_ranges(o.perturb);  // checked in the callback already
  to.threads = o.threads;
  to.min_success = o.min_success;
  ProgressLine line;
  if (line.active())
    to.progress = [&line](int done, int total) {
      line.show("physics trials: " + std::to_string(done) + " / " + std::to_string(total));
    };
  return simulated([&] { return planner::run_physics_trials(p.plan, o.physics_options, to); }, error);
}

void write_trials_outputs(const planner::TrialsReport& t, const ReplayOptions& o) {
  try {
    if (!o.trials_report.empty())
      io::write_file_atomic(o.trials_report, io::dump_json_checked(planner::trials_report_to_json(t), 1));
    if (!o.trials_figure.empty())
      for (const std::string& f : write_trials_figure(t, o.trials_figure)) std::cout << "wrote " << f << "\n";
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  } catch (const FigureError& e) {
    throw Failure(std::string("trials figure: ") + e.what());
  }
}

// The band recomputed into the plan (and its document) for the viewer and the figures.
void add_band(LoadedPlan& p, const planner::BandOptions& options) {
  try {
    planner::add_plan_band(io::parse_embedded_task(p.plan.task), p.plan, options);
    p.doc = io::plan_to_json(p.plan);
  } catch (const io::InputError& e) {
    throw Failure(std::string("--band: task.") + e.what());
  } catch (const std::invalid_argument& e) {
    throw Failure(std::string("--band: ") + e.what());
  }
}

void run_replay(const ReplayOptions& o) {
  LoadedPlan p = load_plan(o.plan);
  if (o.band) add_band(p, o.band_options.options());  // the options were checked in the callback
  VerifyReport report;
  std::string error;
  if (!o.no_verify) {
    report = verify(p, error);
    if (error.empty()) std::cout << format_report(report) << std::flush;
    else std::cout << "verify: " << error << "\n" << std::flush;
  }
  std::optional<planner::PhysicsReport> physics;
  std::string physics_error;
  std::optional<planner::TrialsReport> trials;
  if (o.physics && error.empty()) {
    if (o.trials > 0) {
      trials = simulate_trials(p, o, physics_error);
      if (trials) physics = trials->nominal;
    } else {
      physics = simulate(p, o.physics_options, physics_error);
    }
    if (physics) std::cout << planner::format_physics_report(*physics) << std::flush;
    else std::cout << "physics: " << physics_error << "\n" << std::flush;
    if (trials) std::cout << planner::format_trials_report(*trials) << std::flush;
  }
  if (p.plan.summary.mu_T_band) {
    const PlanBandSettings& b = *p.plan.summary.mu_T_band;
    std::cout << "mu_T band: contacts +-" << b.delta << " m along the surface (" << b.grid
              << " offsets each), holding at " << 100.0 * (1.0 - b.friction_fraction) << " % of mu\n";
    for (const std::string& line : planner::band_report(p.plan)) std::cout << "  " << line << "\n";
    std::cout << std::flush;
  }
  if (!o.report.empty() && error.empty() && (!o.no_verify || physics))
    write_report(o.no_verify ? nullptr : &report, physics ? &*physics : nullptr, o.report);
  if (!o.mjcf.empty()) write_mjcf(p, o.physics_options, o.mjcf);
  if (!o.html.empty()) write_html(p, o.html);
  if (!o.figures.empty() && error.empty()) write_figures(p, o.figures);
  if (trials) write_trials_outputs(*trials, o);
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
  if (trials && !trials->passed_threshold()) {
    char rate[160];
    std::snprintf(rate, sizeof rate, "plan passes %d of %d physics trials (%.1f %%) < min-success %.3g %%", trials->passed,
                  o.trials, 100.0 * trials->success_rate, 100.0 * o.min_success);
    failure += (failure.empty() ? "" : "; ") + std::string(rate);
  }
  if (!failure.empty()) throw Failure(o.plan + ": " + failure);
}

void setup_replay(CLI::App& sub) {
  auto o = std::make_shared<ReplayOptions>();
  sub.add_option("plan", o->plan, "plan file (regrasp-plan/1)")->required();
  sub.add_option("--report", o->report, "write the verification report (with --physics: and the physics report) as JSON to this file");
  sub.add_option("--html", o->html, "write a self-contained HTML viewer of the plan to this file");
  sub.add_option("--figures", o->figures, "write the strobe and mu_T(phi) figures (PNG, SVG) into this directory");
  sub.add_flag("--no-verify", o->no_verify, "skip the verification (write the outputs only)");
  auto* band = sub.add_flag("--band", o->band,
                            "recompute the mu_T band under contact errors, print it per phase and draw it in --html / --figures");
  o->band_options.add(sub, band);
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
  sub.add_option("--share-floor", po.object_control.share_floor,
                 "physics: the object controller's load shares: the corrective wrench is shared in proportion to the plan's normal forces plus this fraction of their mean (0: equal shares, the plain pseudo-inverse)")
      ->capture_default_str()->check(CLI::NonNegativeNumber)->needs(ph);
  sub.add_option("--seek-speed", po.object_control.seek_speed,
                 "physics: the object controller's guarded approach: speed along the plan's inward normal of a holding finger that has not touched (m/s; 0: none)")
      ->capture_default_str()->check(CLI::NonNegativeNumber)->needs(ph);
  sub.add_option("--free-reference", o->free_reference,
                 "physics: the object controller's fingers that touch nothing: quintic (the quintic Hermite of the samples' "
                 "q, qd, qdd with the finger's inverse dynamics as feedforward) or cubic (joint PD's: cubic Hermite of q, qd, "
                 "torque linear between samples)")
      ->capture_default_str()->check(CLI::IsMember({"quintic", "cubic"}))->needs(ph);
  auto* tr = sub.add_option("--trials", o->trials, "physics: also replay in N perturbed worlds (Monte Carlo; see --perturb)")
                 ->check(CLI::PositiveNumber)->needs(ph);
  sub.add_option("--seed", o->seed, "physics trials: seed of the draws (trial i's from (seed, i))")->capture_default_str()->needs(tr);
  sub.add_option("--perturb", o->perturb,
                 "physics trials: ranges key=value,...: friction, mass, inertia (scales 1 + u, value < 1), contact "
                 "(placement along the surface, fraction of the object length L), start (position, fraction of L, and "
                 "angle up to 2 value rad), torque_noise (fraction of each joint's RMS planned torque); each drawn uniformly "
                 "within +-value, missing keys 0")
      ->capture_default_str()->needs(tr);
  sub.add_option("--min-success", o->min_success, "physics trials: fail when the success rate is below this (0-1)")
      ->capture_default_str()->check(CLI::Range(0.0, 1.0))->needs(tr);
  sub.add_option("--threads", o->threads, "physics trials: threads (default: one per core; the results do not depend on it)")
      ->check(CLI::PositiveNumber)->needs(tr);
  sub.add_option("--trials-report", o->trials_report, "physics trials: write the trials report as JSON to this file")->needs(tr);
  sub.add_option("--trials-figure", o->trials_figure,
                 "physics trials: write the error histograms and worst trials' traces to this .svg / .png file, or as "
                 "trials.png and trials.svg into this directory")
      ->needs(tr);
  sub.callback([o]() {
    const auto controller = planner::parse_controller(o->controller);
    if (!controller) throw Failure("--controller: expected joint-pd or object, found '" + o->controller + "'");
    o->physics_options.controller = *controller;
    o->physics_options.object_control.free_computed_torque = o->free_reference == "quintic";
    if (o->trials > 0) {
      try {
        (void)planner::parse_perturbation_ranges(o->perturb);
      } catch (const std::invalid_argument& e) {
        throw Failure(e.what());
      }
    }
    if (o->band) (void)o->band_options.options();  // a bad value fails before anything runs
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
