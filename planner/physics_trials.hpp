// Monte Carlo physics replay (`regrasp replay PLAN --physics --trials N`): the plan replayed in
// N perturbed worlds (planner/physics.hpp, PhysicsPerturbation), each drawn from a seed, to see
// how robust its success is to a world that differs from the plan's model.
//
// Ranges (PerturbationRanges, the `--perturb` string "friction=0.2,mass=0.15,..."): every key is
// a non-negative fraction v and each trial draws its value uniformly in [-v, v):
//   friction      scale of the friction coefficient 1 + u (v < 1)
//   mass          scale of the object's mass 1 + u (v < 1)
//   inertia       scale of the object's planar inertia 1 + u, independent of the mass (v < 1)
//   contact       each holding period's contact placement error, u * L along the surface
//                 (PhysicsPerturbation::contact_offset), drawn per period
//   start         the object's start position error, x and y each u * L, and its start angle error
//                 2 u rad (its ends, L / 2 from the centre, move by up to v * L too); on the 1.2 m
//                 baton start = 0.002 is +-2.4 mm and +-0.23 deg
//   torque_noise  the amplitude of the joint torque noise as a fraction of each joint's RMS
//                 planned torque (PhysicsPerturbation::torque_noise: held per sample interval);
//                 not drawn, only its seed is
// L is the object length (PhysicsReport::object_length). Uniform because the ranges are bounds
// of what is not known (a tolerance, a calibration class), not measured spreads.
//
// Seeds: trial i (0-based) uses seed_i = splitmix64(S + splitmix64(i)) for S = TrialsOptions::seed
// and draws, from std::mt19937_64(seed_i) with an explicit map of its 64-bit outputs to [0, 1)
// (planner/physics_random.hpp), in this order: friction, mass, inertia, start x, start y, start
// angle, the torque noise seed, then one contact offset per holding period. Every value is drawn
// whatever the ranges (a zero range gives 0), so the draws of one key do not depend on the
// others' ranges, and the results depend on (plan, options, S, i) only: trials run in parallel
// (one thread per core by default, each replay with its own mjModel and mjData) and the report is
// the same for any thread count.
//
// A trial passes when its replay does (PhysicsReport::ok()). The report holds the nominal
// (unperturbed) replay, every trial's draws and figures, the success rate and percentiles of the
// final position and angle errors and of the largest slip (linear interpolation between order
// statistics, the sorted values x_0..x_{n-1}: p -> x at rank p / 100 * (n - 1)), the failed
// trials, and the pose error traces of the worst few (the most failure criteria first, then the
// largest final error relative to its tolerance).
#pragma once

#include "planner/physics.hpp"

#include <nlohmann/json.hpp>

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace regrasp::planner {

struct PerturbationRanges {
  double friction = 0.0, mass = 0.0, inertia = 0.0, contact = 0.0, start = 0.0, torque_noise = 0.0;
};

// Parses "key=value,key=value" (keys as in PerturbationRanges; each at most once; values finite
// and >= 0, friction, mass and inertia < 1). Throws std::invalid_argument with one line naming
// the offending key, e.g. "--perturb: friction: 1.5 must be < 1 (a scale 1 + u must stay > 0)".
PerturbationRanges parse_perturbation_ranges(const std::string& text);
std::string format_perturbation_ranges(const PerturbationRanges& r);  // the canonical string

// Trial i's seed and draw (see the file comment); `periods` is the number of holding periods.
std::uint64_t trial_seed(std::uint64_t seed, int trial);
PhysicsPerturbation draw_perturbation(const PerturbationRanges& ranges, std::uint64_t trial_seed, int periods);

struct TrialsOptions {
  int trials = 100;
  std::uint64_t seed = 1;
  PerturbationRanges ranges;
  int threads = 0;          // 0: std::thread::hardware_concurrency()
  int worst_traces = 5;     // pose error traces kept for the worst trials
  double min_success = 0.95;  // passed() threshold on the success rate
  // Called after each trial with the number done so far (from the worker threads, one call at a
  // time), e.g. for a progress line.
  std::function<void(int done, int total)> progress;
};

// One trial's pose error against the plan at the trace samples.
struct TrialTracePoint {
  double t = 0.0, position_error = 0.0, angle_error = 0.0;  // s, m, rad
};

struct TrialResult {
  int index = 0;
  std::uint64_t seed = 0;
  PhysicsPerturbation drawn;
  bool ok = false;
  std::vector<std::string> failures;  // PhysicsReport::failures
  std::string error;                  // the replay threw (a PhysicsError): not ok
  double final_position_error = 0.0, final_angle_error = 0.0;  // m, rad
  double max_position_error = 0.0, max_angle_error = 0.0;      // m, rad
  double max_slip = 0.0;  // m: the largest max_slip over the contact periods
  double wall_seconds = 0.0;
  std::vector<TrialTracePoint> trace;  // kept for the worst trials only
};

struct Percentiles {
  double p50 = 0.0, p90 = 0.0, p99 = 0.0, max = 0.0;
};

struct TrialsReport {
  TrialsOptions options;  // threads: the number actually used
  PhysicsReport nominal;
  std::vector<TrialResult> trials;  // index order
  int passed = 0;
  double success_rate = 0.0;
  Percentiles final_position_error, final_angle_error, max_slip;  // m, rad, m
  std::vector<int> worst;  // trial indices, worst first (their traces are kept)
  double wall_seconds = 0.0;  // the whole run, nominal included

  bool passed_threshold() const { return success_rate >= options.min_success; }
};

// Percentiles as in the file comment (all zero for no values).
Percentiles percentiles(std::vector<double> values);

// Runs the nominal replay and options.trials perturbed ones. `base` is every trial's options
// (its perturbation is replaced by the draw). The plan's embedded task is parsed once and every
// replay runs on it (simulate_plan's Task form). Throws as simulate_plan when the nominal replay
// cannot run; a trial that throws is a failed trial.
TrialsReport run_physics_trials(const Plan& plan, const PhysicsOptions& base, const TrialsOptions& options);

// {format: "regrasp-physics-trials/1", ...} (core/io/FORMATS.md "Physics trials report").
nlohmann::json trials_report_to_json(const TrialsReport& report);

// A few lines: ranges, rate, percentiles, the first failed trials, wall time.
std::string format_trials_report(const TrialsReport& report);

}  // namespace regrasp::planner
