// The task the planner takes: a manipulation task (core/model.hpp ManipulationTask: scene,
// motion, phases, grasp size, initial fingers) and the settings of how to plan it, the task
// file's `planner` block (core/io/FORMATS.md "Task file"). The reader and writer of the whole
// task file are in planner/task_io.hpp.
//
// The core never sees these settings: the verifier checks a plan against the manipulation task,
// whatever settings planned it.
#pragma once

#include "core/holding.hpp"
#include "core/model.hpp"

#include <algorithm>
#include <optional>
#include <string>

namespace regrasp {

// The squeeze margin scales with the load unless the task sets it: this fraction of the
// object's weight m |g|, and at least kDefaultSqueezeMargin newtons (default_squeeze_margin). A
// fixed 1 N left a contact of a 3 kg polygon at 3 N, which joint torque noise of 2 % unloads.
inline constexpr double kDefaultSqueezeWeightFraction = 0.1;
// Handover window length (s) by default (PlannerSettings::handover_time).
inline constexpr double kDefaultHandoverTime = 0.1;

// What the sequence search optimises (the task file's planner.objective):
//   Paper  "paper":  the sum of mu_T at the initial grasp and at every regrasp, each under its
//                    phase's T (the paper's choice);
//   MinMu  "min_mu": the smallest mu_T over the whole motion.
enum class Objective { Paper, MinMu };

// The file's name of an objective, and the objective of a name (std::nullopt for any other).
const char* objective_name(Objective objective);
std::optional<Objective> objective_from_name(const std::string& name);

struct PlannerSettings {
  unsigned seed = 1;
  // s, wall-clock safeguard over the whole plan_task call (every search, transit and check):
  // reaching it is an error, never a different plan. The work budgets (planner/plan_task.hpp)
  // decide results; 300 s lies above the slowest suite task on a 2-core machine (182 s).
  double time_limit = 300.0;
  int iterations = 0;        // 0: planner default (iteration-based termination when > 0)
  double sample_rate = 100.0;  // Hz
  Objective objective = Objective::Paper;
  // The mu_T that the search, the contact optimiser and the objective use (the plan reports both).
  MeasureScale measure = MeasureScale::Raw;
  // The search's contact lattice: each face of the object split into this many cells; the
  // search picks cells, the contact optimiser places each contact within its cell.
  int cells_per_face = 12;
  // Every regrasp must raise mu_T (after, under the new phase's T, above before, under the old).
  // Off by default: the paper observes it on the baton, it is not a physical requirement.
  bool require_improvement = false;
  // Handover window (s): a regrasp is an interval of about this length centred on the switch, in
  // which the regrasping finger arrives and loads, the internal force moves from the outgoing
  // grasp's to the incoming grasp's and the releasing finger unloads and leaves
  // (planner/handover.hpp). 0: instantaneous regrasps.
  double handover_time = kDefaultHandoverTime;
  // Regrasps the planner may insert inside a phase (same T) when the given switches admit no
  // sequence.
  int max_extra_regrasps = 2;
  // Joint servos the plan will be executed with (rad/s, 0: not modelled): every grasp must stay
  // statically stable under joint PD of this natural frequency (core/stiffness.hpp), keeping at
  // least min_stiffness_ratio of the servos' own stiffness. The physics replay uses it as its
  // default tracking frequency.
  double servo_frequency = 0.0;
  double min_stiffness_ratio = 0.25;
  // Cone margin (N) of the plan's contact forces: the internal force is the smallest squeeze that
  // reaches it (planner/schedule.hpp), in the narrowed cones at the worst load (ForceMargins).
  // Unset: default_squeeze_margin of the task's object (squeeze_margin(const Task&)).
  std::optional<double> squeeze_margin;
  // Uncertainty the plan's holding forces are robust to (ForceMargins): the friction coefficient
  // may be lower by this fraction, the object's mass and inertia off by this fraction.
  double friction_margin = kDefaultFrictionMargin;
  double mass_margin = kDefaultMassMargin;
};

// A task file: the manipulation task and the planner's settings. Everything that takes a
// ManipulationTask (the verifier, the dynamics of a plan) takes a Task as well.
struct Task : ManipulationTask {
  PlannerSettings planner;
};

// The squeeze margin when a task does not set one: kDefaultSqueezeWeightFraction of the object's
// weight, at least kDefaultSqueezeMargin (N).
inline double default_squeeze_margin(const Scene& scene) {
  return std::max(kDefaultSqueezeMargin, kDefaultSqueezeWeightFraction * scene.object.mass * scene.gravity.norm());
}
// The squeeze margin a task plans with: its own, else the default for its object.
inline double squeeze_margin(const Task& task) {
  return task.planner.squeeze_margin ? *task.planner.squeeze_margin : default_squeeze_margin(task.scene);
}

}  // namespace regrasp
