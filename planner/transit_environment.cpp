// The collision context of a transit (planner/transit.hpp): who holds the object at time t (the
// grasp of the phase that holds then, both grasps' fingers inside a handover window,
// planner/handover.hpp), the contacting fingers' joints by kinematic closure
// (planner/schedule.hpp), the other free fingers, the joint limits and the free finger's
// clearance (its tip excluded near the object, the verifier's collision rule); and the folded
// configurations near the finger's base where a free end of a transit, or a finger that is never
// used, may wait.
#include "planner/transit_internal.hpp"

#include "core/collision.hpp"
#include "core/constants.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace regrasp::planner::transit_internal {

Environment::Environment(const TransitRequest& req)
    : scene(req.scene),
      profile(req.profile),
      phases(req.phases),
      finger(req.finger),
      min_clearance(req.min_clearance),
      handover_time(req.handover_time),
      others(req.others),
      parked(req.parked) {
  if (scene && scene->dimension == 2) shape = std::make_shared<const PlanarShape>(scene->object.shape);
}

double Environment::clearance_at(const FingerVec& q, double t) const {
  const Finger& f = scene->fingers[finger];
  for (int j = 0; j < f.dofs(); ++j)
    if (!f.joint_limits.empty() && (q[j] < f.joint_limits[j].lo || q[j] > f.joint_limits[j].hi))
      return -1.0;
  // The grasp that holds at t (a sample at a switch belongs to the new grasp); the phases'
  // start times are computed once (time_at is a bisection).
  if (starts.empty()) {
    for (std::size_t i = 0; i < phases->size(); ++i) starts.push_back(profile->time_at((*phases)[i].from));
    windows = phase_windows(*profile, handover_time, *phases);
  }
  int p = 0;
  for (std::size_t i = 1; i < starts.size(); ++i)
    if (t >= starts[i]) p = static_cast<int>(i);
  // Inside a handover window both grasps' fingers hold: the phase's and the other side's.
  std::vector<Contact> holding = (*phases)[static_cast<std::size_t>(p)].contacts;
  const auto add = [&](std::size_t other) {
    for (const Contact& c : (*phases)[other].contacts)
      if (std::none_of(holding.begin(), holding.end(), [&](const Contact& h) { return h.finger == c.finger; }))
        holding.push_back(c);
  };
  if (p > 0 && t <= windows[static_cast<std::size_t>(p) - 1].t_release) add(static_cast<std::size_t>(p) - 1);
  if (static_cast<std::size_t>(p) + 1 < phases->size() && t >= windows[static_cast<std::size_t>(p)].t_contact)
    add(static_cast<std::size_t>(p) + 1);
  std::vector<FingerState> states;
  for (const Contact& c : holding) {
    if (c.finger == finger) continue;
    FingerState s;
    if (!contact_joint_angles(*scene, *profile, c, t, s.q)) return -1.0;
    s.finger = c.finger;
    s.in_contact = true;
    states.push_back(s);
  }
  if (others)
    for (const FreeMotion& m : *others)
      if (m.finger != finger && t >= m.t_start && t <= m.t_end) {
        FingerState o;
        o.finger = m.finger;
        o.q = m.state(t).q;
        o.in_contact = false;
        states.push_back(o);
      }
  if (parked)
    for (const FingerState& o : *parked)
      if (o.finger != finger) states.push_back(o);
  FingerState me;
  me.finger = finger;
  me.q = q;
  // Free: near the object its tip is excluded by the collision rule (core/collision.hpp), as in
  // the verifier.
  me.in_contact = false;
  // Only pairs that involve the free finger matter here: the grasp's own clearance was
  // checked by the grasp check. Compute the free finger against the object and each other. Each
  // finger's links are computed once and the shape is the environment's: the same checks as
  // clearance() of each state list below, without repeating its forward kinematics.
  const Pose pose = profile->pose(t);
  const std::vector<LinkCapsule> my_links = finger_links(f, me.q);
  double best = std::numeric_limits<double>::infinity();
  {
    CollisionOptions alone;
    alone.planar_shape = shape.get();
    alone.links = {&my_links};
    const ClearanceResult r = clearance(*scene, pose, {me}, alone);
    best = std::min(best, r.clearance);
  }
  for (const FingerState& other : states) {
    const Finger& of = scene->fingers[static_cast<std::size_t>(other.finger)];
    const std::vector<LinkCapsule> their_links = finger_links(of, other.q);
    CollisionOptions opt;
    opt.finger_finger = true;
    opt.planar_shape = shape.get();
    opt.links = {&their_links, &my_links};
    // Pair check: object distances of `other` are not ours; subtract nothing, take the pair.
    const ClearanceResult r = clearance(*scene, pose, {other, me}, opt);
    if (r.state_b >= 0 || r.state_a == 1) best = std::min(best, r.clearance);
  }
  return best;
}

std::vector<FingerVec> home_candidates(const Environment& env, double t0, double t1, std::size_t limit) {
  std::vector<FingerVec> out;
  const Finger& f = env.scene->fingers[env.finger];
  const Vec3 base = f.base_position;
  const double reach = f.planar_links[0].length + f.planar_links[1].length;
  const double r = 0.45 * reach;
  for (int k = 0; k < 16 && out.size() < limit; ++k) {
    const double ang = kPi / 2 + (k % 2 ? 1 : -1) * (k / 2) * kPi / 8;
    const Vec3 tip = base + r * Vec3(std::cos(ang), std::sin(ang), 0.0);
    FingerVec qq = FingerVec::Zero();
    if (inverse_kinematics(f, env.scene->dimension, tip, qq) != IkStatus::Ok) continue;
    bool clear = true;
    const int n = t1 > t0 ? std::max(2, static_cast<int>(std::ceil((t1 - t0) / 0.01))) : 0;
    for (int i = 0; i <= n && clear; ++i)
      clear = env.clearance_at(qq, n > 0 ? t0 + (t1 - t0) * i / n : t0) > env.min_clearance;
    if (clear) out.push_back(qq);
  }
  return out;
}

bool home_configuration(const Environment& env, double t0, double t1, FingerVec& q) {
  const std::vector<FingerVec> c = home_candidates(env, t0, t1, 1);
  if (c.empty()) return false;
  q = c.front();
  return true;
}

}  // namespace regrasp::planner::transit_internal
