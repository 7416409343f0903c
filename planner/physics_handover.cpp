// Handover windows in the physics replay (planner/physics_handover.hpp).
#include "planner/physics_handover.hpp"
#include "planner/physics_internal.hpp"

#include <limits>

namespace regrasp::planner {
namespace {
using detail::kTimeEps;  // s: io::kSampleRateTolerance, as in the rest of the replay
}

HandoverTimeline::HandoverTimeline(const Plan& plan, const Scene& scene) : plan_(plan) {
  const int nf = static_cast<int>(scene.fingers.size());
  phase_holds_.assign(plan.phases.size(), std::vector<int>(static_cast<std::size_t>(nf), 0));
  for (std::size_t p = 0; p < plan.phases.size(); ++p)
    for (const std::string& f : plan.phases[p].fingers) {
      const int j = scene.finger_index(f);
      if (j >= 0) phase_holds_[p][static_cast<std::size_t>(j)] = 1;
    }
  for (const PlanEvent& e : plan.events) {
    regrasp_.push_back(scene.finger_index(e.regrasp));
    release_.push_back(scene.finger_index(e.release));
  }
}

int HandoverTimeline::phase_at(double t) const {
  return regrasp::phase_at(plan_.phases, t, kTimeEps, /*clamp=*/true);
}

std::vector<int> HandoverTimeline::holds(double t) const {
  std::vector<int> h = phase_holds_.empty() ? std::vector<int>() : phase_holds_[static_cast<std::size_t>(phase_at(t))];
  for (std::size_t e = 0; e < plan_.events.size(); ++e) {
    const PlanEvent& ev = plan_.events[e];
    if (!ev.t_contact || !ev.t_release) continue;
    if (regrasp_[e] >= 0 && t + kTimeEps >= *ev.t_contact && t + kTimeEps < ev.t) h[static_cast<std::size_t>(regrasp_[e])] = 1;
    if (release_[e] >= 0 && t + kTimeEps >= ev.t && t <= *ev.t_release + kTimeEps) h[static_cast<std::size_t>(release_[e])] = 1;
  }
  return h;
}

bool HandoverTimeline::steps_between(double ta, double tb) const {
  for (const PlanEvent& ev : plan_.events)
    if (ev.t > ta + kTimeEps && ev.t <= tb + kTimeEps && !(ev.t_contact && ev.t_release)) return true;
  return false;
}

double HandoverTimeline::period_start(int finger, int p) const {
  const PlanPhase& ph = plan_.phases[static_cast<std::size_t>(p)];
  if (p > 0) {
    const auto e = static_cast<std::size_t>(p - 1);
    if (e < plan_.events.size() && regrasp_[e] == finger && plan_.events[e].t_contact) return *plan_.events[e].t_contact;
  }
  return ph.t_start;
}

double HandoverTimeline::period_end(int finger, int p) const {
  const PlanPhase& ph = plan_.phases[static_cast<std::size_t>(p)];
  const auto e = static_cast<std::size_t>(p);
  if (e < plan_.events.size() && release_[e] == finger && plan_.events[e].t_release) return *plan_.events[e].t_release;
  return ph.t_end;
}

double HandoverTimeline::loss_start(int finger, int p) const {
  if (p > 0) {
    const auto e = static_cast<std::size_t>(p - 1);
    if (e < plan_.events.size() && regrasp_[e] == finger && plan_.events[e].t_contact) return plan_.events[e].t;
  }
  return plan_.phases[static_cast<std::size_t>(p)].t_start;
}

double HandoverTimeline::loss_end(int finger, int p) const {
  const auto e = static_cast<std::size_t>(p);
  if (e < plan_.events.size() && release_[e] == finger && plan_.events[e].t_release) return plan_.events[e].t;
  if (e + 1 >= plan_.phases.size()) return std::numeric_limits<double>::infinity();
  return plan_.phases[e].t_end;
}

}  // namespace regrasp::planner
