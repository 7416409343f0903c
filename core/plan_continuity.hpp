// Steps of a plan's joint torques and contact forces at its regrasps (the verifier's
// `continuity` check, core/verify.hpp).
//
// A regrasp with a handover window (events[].t_contact, t_release; core/plan.hpp) loads and
// unloads its fingers smoothly, so its torques and contact forces have no step at the switch.
// The rule: let samples i-1, i be the pair around the switch (sample i is the first at or after
// the event's t; a sample at the switch belongs to the new grasp), and D_j = x_j - x_{j-1} the
// change from sample j-1 to j. For every joint torque of a finger in contact at one of the four
// samples i-2 .. i+1 (a free finger's torque follows its transit, C2 by construction but with
// the jerk of a short segment, which the rule would flag wherever it meets a switch), and for
// every finger's contact force
// (the zero vector where the finger has none; |.| its Euclidean norm),
//   |D_i| <= kSwitchStepFactor * max(|D_{i-1}|, |D_{i+1}|) + floor,
// the step at the switch against the rates on either side of it. For a signal with a bounded
// third derivative D_i = (D_{i-1} + D_{i+1}) / 2 + O(dt^3), so |D_i| <= max(|D_{i-1}|, |D_{i+1}|)
// up to that remainder; the factor leaves room for the blend's peak rate at the centre of a
// short window (the quintic's rate s'(1/2) = 1.875 is 1.78 times s'(1/4), its value one sample
// earlier in a window of four sample intervals, and closer to it in longer windows). An
// instantaneous regrasp's step is the whole difference between the two grasps' forces (on the
// baton ~200 N against a few newtons per sample inside phases), far beyond the bound.
// floor: `relative_floor` * (1 + the largest |x| of the three samples): round-off of values
// written to 17 digits, for signals that do not change at all.
//
// Events without a window (instantaneous regrasps, allowed by the format) are not checked.
// Samples too close to either end of the plan to have both neighbours are skipped.
#pragma once

#include "core/plan.hpp"

#include <string>
#include <vector>

namespace regrasp {

inline constexpr double kSwitchStepFactor = 4.0;

struct SwitchStep {
  int event = -1;
  int sample = -1;     // i: the step is from samples[i-1] to samples[i]
  double t = 0.0;      // samples[i].t
  std::string what;    // "joint \"f1/q2\" torque" or "finger \"f2\" contact force"
  double step = 0.0;   // |D_i|
  double bound = 0.0;  // the rule's right-hand side
};

// Every checked quantity of every windowed event, in event order.
std::vector<SwitchStep> switch_steps(const Plan& plan, double relative_floor);

}  // namespace regrasp
