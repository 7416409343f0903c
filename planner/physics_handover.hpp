// The physics replay's view of a plan's handover windows (planner/physics.hpp, core/plan.hpp
// events[].t_contact / t_release): who holds the object at each time and where the feedforward
// torques may be interpolated.
//
// A finger holds at t when the phase at t lists it, or when t lies in an event's window on its
// side of the switch: the regrasping finger from t_contact (its fingertip's contact becomes
// active there), the releasing finger until t_release (inactive after it). Between two samples
// the feedforward is linear in time unless an instantaneous event (one without a window) lies
// between them: there every holding finger's force steps, and each side keeps its own sample's
// torque. A windowed event's torques are continuous (planner/handover.hpp), so it is
// interpolated like the inside of a phase. A plan without windows replays as before.
//
// The contact-loss criterion of a holding period that starts (ends) in a window counts only
// from (until) the switch, see loss_start / loss_end.
#pragma once

#include "core/model.hpp"
#include "core/plan.hpp"

#include <vector>

namespace regrasp::planner {

class HandoverTimeline {
 public:
  // `scene` gives the finger indices of the plan's names (the embedded task's hand).
  HandoverTimeline(const Plan& plan, const Scene& scene);

  // Phase whose [t_start, t_end) holds t (the last one is closed); a sample at an event's t
  // belongs to the phase that starts there.
  int phase_at(double t) const;
  // 1 for each finger (hand order) that holds at t, else 0.
  std::vector<int> holds(double t) const;
  // Whether the feedforward steps between the samples at ta < tb (an instantaneous event in
  // (ta, tb]); false when both lie in one phase or only windowed events separate them.
  bool steps_between(double ta, double tb) const;
  // A holding period of `finger` that starts with phase p (ends with phase p): its start is the
  // window's t_contact when the switch into p regrasps it, else the phase's t_start (its end is
  // the window's t_release when the switch out of p releases it, else the phase's t_end).
  double period_start(int finger, int p) const;
  double period_end(int finger, int p) const;
  // Where such a period's contact losses count: from the switch (not t_contact) when it starts
  // with a windowed regrasp, until the switch (not t_release) when it ends with a windowed
  // release, else its own bounds (the last period's end is open: +infinity). In the other half
  // of the window the finger's share of the blended force, a(t) or 1 - a(t), is below one half
  // and falls to zero at the window's end: a fingertip that barely touches there may leave the
  // surface by the object's pose error without anything being lost.
  double loss_start(int finger, int p) const;
  double loss_end(int finger, int p) const;

 private:
  const Plan& plan_;
  std::vector<std::vector<int>> phase_holds_;  // [phase][finger]
  std::vector<int> regrasp_, release_;         // per event: finger index (-1 unknown)
};

}  // namespace regrasp::planner
