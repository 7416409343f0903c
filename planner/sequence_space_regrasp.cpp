// The regrasps of the sequence model (planner/sequence_space.hpp): the initial grasp and the
// successor of a grasp (one finger released, one free finger placed, the kept contacts fixed on
// the object, core/MODEL.md "Fingers"), the motion validator's test, the structure of a
// transition, the clearance of both grasps' fingers through the handover window
// (planner/handover.hpp), the rise of mu_T that require_improvement asks for, and the arrival in
// time of a finger that regrasps at the switch after its release (transit_in_time,
// planner/transit.hpp), which decides whether the released contact is part of the state.
#include "planner/sequence_space.hpp"
#include "planner/sequence_space_internal.hpp"

#include "core/collision.hpp"
#include "core/dynamics.hpp"
#include "planner/schedule.hpp"
#include "planner/transit.hpp"

#include <algorithm>
#include <array>

namespace regrasp::planner {

using sequence_internal::KeyBytes;
using sequence_internal::append_bits;
using sequence_internal::append_int;

bool SequenceModel::initial_placement(const std::vector<int>& fingers, int candidate, std::vector<int>& f,
                                      std::vector<int>& cells, int& choice) const {
  f = fingers;
  std::sort(f.begin(), f.end());
  cells.assign(f.size(), -1);
  choice = 0;
  if (candidate >= 0) {
    int digits = candidate;
    for (std::size_t i = 0; i < f.size(); ++i) {
      cells[i] = digits % cell_count();
      digits /= cell_count();
    }
    choice = digits;
    if (choice >= exit_choices(0)) return false;
  }
  return true;
}

bool SequenceModel::initial(const std::vector<int>& fingers, GraspNode& out, int candidate) {
  std::vector<int> f, cells;
  int choice = 0;
  if (!initial_placement(fingers, candidate, f, cells, choice)) return false;
  const bool ok = place(0, 0, choice, {}, {}, f, cells, out, {});
  if (ok) deepest_ = std::max(deepest_, 0);
  return ok;
}

bool SequenceModel::successor_placement(const GraspNode& from, int release, int regrasp, int candidate,
                                        SuccessorPlacement& a) const {
  if (from.phase < 0 || from.phase + 1 >= phase_count()) return false;
  if (!from.holds(release) || from.holds(regrasp)) return false;
  a.phase = from.phase + 1;
  a.sw_in = from.sw_out;
  a.cell = candidate >= 0 ? candidate % cell_count() : -1;
  a.choice = candidate >= 0 ? candidate / cell_count() : 0;
  if (a.choice >= exit_choices(a.phase)) return false;
  a.fixed.clear();
  a.releasing.clear();
  a.fixed_cells.clear();
  for (int i = 0; i < from.count; ++i) {
    Contact c;
    c.finger = from.finger[i];
    c.p_OC = from.point[i];
    if (c.finger == release) {
      a.releasing.push_back(c);
    } else {
      a.fixed.push_back(c);
      a.fixed_cells.push_back(from.cell[i]);
    }
  }
  a.free.assign(1, regrasp);
  a.free_cells.assign(1, a.cell);
  return true;
}

bool SequenceModel::successor(const GraspNode& from, int release, int regrasp, GraspNode& out, int candidate) {
  SuccessorPlacement& a = successor_scratch_;
  if (!successor_placement(from, release, regrasp, candidate, a)) return false;
  const std::vector<Contact>& releasing = a.releasing;
  if (!place(a.phase, a.sw_in, a.choice, a.fixed, a.fixed_cells, a.free, a.free_cells, out, releasing)) return false;
  if (!regrasp_in_time(from, out)) {
    reject(out.phase, kRejectTransitTooShort,
           "finger \"" + task_.scene.fingers[static_cast<std::size_t>(regrasp)].name +
               "\" cannot travel from the contact it left at the last switch to the new one in time");
    return false;
  }
  if (forbidden(from, out)) {
    reject(out.phase, "no collision-free transit", "no collision-free transit for this regrasp");
    return false;
  }
  if (class_forbidden(from, out)) {
    reject(out.phase, "transit class failed twice", "the transits of this regrasp's class failed twice (generalised repair)");
    return false;
  }
  if (!switch_clear(from, out)) {
    reject(out.phase, "regrasping finger too close to the releasing one",
           "at the switch the regrasping finger \"" + task_.scene.fingers[static_cast<std::size_t>(regrasp)].name +
               "\" collides with the releasing finger \"" +
               task_.scene.fingers[static_cast<std::size_t>(release)].name + "\"");
    return false;
  }
  if (!improves(from, out)) {
    reject(out.phase, "mu_T does not rise",
           "the regrasp does not raise mu_T (" + std::to_string(info(from).mu_end) + " before, " +
               std::to_string(info(out).mu_start) + " after)");
    return false;
  }
  remember_release(out, release, releasing.front().p_OC);
  // The deepest phase a chain of regrasps from the start has reached so far.
  deepest_ = std::max(deepest_, a.phase);
  return true;
}

bool SequenceModel::reaches(const GraspNode& a, const GraspNode& b) {
  if (!is_transition(a, b)) return false;
  GraspNode out;
  if (a.phase == -1) {
    const int cand = initial_candidate_of(b);
    if (cand < 0) return false;
    std::vector<int> fingers(b.finger.begin(), b.finger.begin() + b.count);
    if (!task_.initial_fingers.empty()) {
      std::vector<int> want = task_.initial_fingers;
      std::sort(want.begin(), want.end());
      if (want != fingers) return false;
    }
    return initial(fingers, out, cand) && out.same_as(b);
  }
  int release = -1, regrasp = -1;
  for (int i = 0; i < a.count; ++i)
    if (!b.holds(a.finger[i])) release = a.finger[i];
  for (int j = 0; j < b.count; ++j)
    if (!a.holds(b.finger[j])) regrasp = b.finger[j];
  const int cand = regrasp >= 0 ? successor_candidate_of(b, regrasp) : -1;
  return release >= 0 && cand >= 0 && successor(a, release, regrasp, out, cand) && out.same_as(b);
}

bool SequenceModel::is_transition(const GraspNode& a, const GraspNode& b) const {
  if (b.phase != a.phase + 1 || b.count != grasp_size()) return false;
  if (a.phase == -1) return b.phase == 0;
  if (b.sw_in != a.sw_out) return false;
  int kept = 0;
  for (int i = 0; i < a.count; ++i)
    for (int j = 0; j < b.count; ++j)
      if (a.finger[i] == b.finger[j]) {
        if (a.point[i] != b.point[j]) return false;
        ++kept;
      }
  return kept == grasp_size() - 1;
}

const SequenceModel::ContactAtPose& SequenceModel::contact_at_pose(const Pose& pose, const Contact& c) {
  KeyBytes key;
  for (int d = 0; d < 3; ++d) append_bits(key, pose.position[d]);
  append_bits(key, pose.phi);
  append_int(key, c.finger);
  for (int d = 0; d < 3; ++d) append_bits(key, c.p_OC[d]);
  if (const ContactAtPose* known = contact_pose_cache_.find(key.view())) return *known;
  ContactAtPose out;
  out.state.finger = c.finger;
  out.state.in_contact = true;
  const Vec3 tip = pose.position + contact_offset(task_.scene, pose, c.p_OC);
  out.reachable = inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(c.finger)], task_.scene.dimension,
                                     tip, out.state.q) == IkStatus::Ok;
  if (out.reachable) {
    CollisionOptions alone;
    alone.finger_finger = false;
    alone.planar_shape = shape_.get();
    out.object_clearance = clearance(task_.scene, pose, {out.state}, alone).clearance;
  }
  return *contact_pose_cache_.try_emplace(key.view(), out).first;
}

double SequenceModel::link_clearance(const Pose& pose, const Contact& a, const ContactAtPose& sa, const Contact& b,
                                     const ContactAtPose& sb) {
  // Keyed in the order given, and computed in it: the distance of two links less their radii
  // is not symmetric to the last bit when the radii differ.
  KeyBytes key;
  for (int d = 0; d < 3; ++d) append_bits(key, pose.position[d]);
  append_bits(key, pose.phi);
  for (const Contact* c : {&a, &b}) {
    append_int(key, c->finger);
    for (int d = 0; d < 3; ++d) append_bits(key, c->p_OC[d]);
  }
  if (const double* known = link_pair_cache_.find(key.view())) return *known;
  CollisionOptions pair_only;
  pair_only.with_object = false;
  pair_only.planar_shape = shape_.get();
  const double value = clearance(task_.scene, pose, {sa.state, sb.state}, pair_only).clearance;
  return *link_pair_cache_.try_emplace(key.view(), value).first;
}

bool SequenceModel::switch_clear(const GraspNode& a, const GraspNode& b) {
  if (a.phase < 0 || !options_.feasibility.check_collisions) return true;  // no switch / not asked
  KeyBytes key;
  pair_key(a, b, key);
  if (const bool* known = switch_cache_.find(key.view())) return *known;
  const PhaseSamples& in = samples(b);
  const PhaseSamples& prev = samples(a);
  // The window's start (b's first sample), the switch, and its end (a's last sample).
  const std::vector<Pose> window{in.poses.front(), in.poses[static_cast<std::size_t>(in.i_start)], prev.poses.back()};
  std::vector<Contact> all = a.contacts();
  for (const Contact& c : b.contacts()) {
    bool seen = false;
    for (const Contact& d : all) seen = seen || d.finger == c.finger;
    if (!seen) all.push_back(c);
  }
  // Shared (share()) by what it reads: the three poses, both grasps' contacts and their fingers'
  // elbows.
  KeyBytes shared_key;
  if (shared_) {
    for (const Pose& pose : window) {
      for (int d = 0; d < 3; ++d) append_bits(shared_key, pose.position[d]);
      append_bits(shared_key, pose.phi);
    }
    for (const GraspNode* n : {&a, &b}) {
      append_int(shared_key, -1);
      for (int i = 0; i < n->count; ++i) {
        append_int(shared_key, n->finger[i]);
        append_int(shared_key, elbow_of(n->finger[i]));
        for (int d = 0; d < 3; ++d) append_bits(shared_key, n->point[i][d]);
      }
    }
    if (const bool* known = shared_->switches.find(shared_key.view()))
      return *switch_cache_.try_emplace(key.view(), *known).first;
  }
  // Every finger of a and of b in contact must clear the object and each other: the smallest
  // of each finger's clearance from the object and each pair's from each other (what clearance()
  // of all of them computes, one part at a time: each part is computed once per pose for every
  // regrasp that shares it).
  bool ok = true;
  std::array<const ContactAtPose*, kMaxContacts + 1> at{};  // all: a's contacts and b's new one
  for (std::size_t w = 0; w < window.size() && ok; ++w) {
    const Pose& pose = window[w];
    for (std::size_t i = 0; i < all.size() && ok; ++i) {
      at[i] = &contact_at_pose(pose, all[i]);
      ok = at[i]->reachable && at[i]->object_clearance >= options_.feasibility.min_clearance;
    }
    for (std::size_t i = 0; i < all.size() && ok; ++i)
      for (std::size_t j = i + 1; j < all.size() && ok; ++j)
        ok = link_clearance(pose, all[i], *at[i], all[j], *at[j]) >= options_.feasibility.min_clearance;
    if (!ok || w != 1) continue;
    // At the switch the released finger starts to retreat from there: every finger of b clears
    // it by obstacle_clearance (the rule the placement applies, FeasibilityOptions::obstacles).
    const std::size_t na = static_cast<std::size_t>(a.count);
    for (std::size_t i = 0; ok && i < na; ++i) {
      if (b.holds(all[i].finger)) continue;
      for (std::size_t j = 0; ok && j < all.size(); ++j)
        if (j != i)
          ok = link_clearance(pose, all[j], *at[j], all[i], *at[i]) >= options_.feasibility.obstacle_clearance;
    }
  }
  if (shared_) shared_->switches.try_emplace(shared_key.view(), ok);
  return *switch_cache_.try_emplace(key.view(), ok).first;
}

bool SequenceModel::improves(const GraspNode& a, const GraspNode& b) {
  if (!options_.require_improvement || a.phase < 0) return true;
  return info(b).valid && info(a).valid && info(b).mu_start > info(a).mu_end;
}

bool SequenceModel::in_time(int finger, const Vec3& left, int phase, int sw_in, int sw_out, const Vec3& next) {
  KeyBytes key;
  for (const int v : {phase, sw_in, sw_out, finger}) append_int(key, v);
  for (int d = 0; d < 3; ++d) append_bits(key, left[d]);
  for (int d = 0; d < 3; ++d) append_bits(key, next[d]);
  if (const bool* known = in_time_cache_.find(key.view())) return *known;
  // Released at the end of the window into the phase, regrasped at the start of the window out
  // of it (planner/handover.hpp).
  const RotationProfile profile(task_.motion);
  const double t_release = profile.time_at(switch_angles(phase)[static_cast<std::size_t>(sw_in)]) +
                           half_[static_cast<std::size_t>(phase)];
  const double t_contact = profile.time_at(switch_angles(phase + 1)[static_cast<std::size_t>(sw_out)]) -
                           half_[static_cast<std::size_t>(phase) + 1];
  const bool ok = transit_in_time(task_.scene, profile, finger, left, t_release, next, t_contact,
                                  transit_min_piece(task_.planner.sample_rate));
  return *in_time_cache_.try_emplace(key.view(), ok).first;
}

bool SequenceModel::regrasp_in_time(const GraspNode& a, const GraspNode& b) {
  if (a.phase < 1 || a.released < 0 || !b.holds(a.released)) return true;
  for (int j = 0; j < b.count; ++j)
    if (b.finger[j] == a.released) return in_time(a.released, a.released_point, a.phase, a.sw_in, a.sw_out, b.point[j]);
  return true;
}

void SequenceModel::remember_release(GraspNode& b, int release, const Vec3& point) {
  b.released = -1;
  b.released_point = Vec3::Zero();
  if (b.phase + 1 >= phase_count()) return;  // no regrasp after the last phase
  if (lattice_) {
    // On the lattice the regrasp lands on a cell centre: when every centre is in time (or out of
    // the finger's reach at the switch) the released contact constrains nothing, and grasps that
    // differ only in it are one state, as without the check.
    KeyBytes key;
    for (const int v : {b.phase, b.sw_in, b.sw_out, release}) append_int(key, v);
    for (int d = 0; d < 3; ++d) append_bits(key, point[d]);
    bool binds = false;
    if (const bool* known = release_binds_cache_.find(key.view())) {
      binds = *known;
    } else {
      const RotationProfile profile(task_.motion);
      const Pose at_switch = profile.pose_at_angle(switch_angles(b.phase + 1)[static_cast<std::size_t>(b.sw_out)]);
      const Finger& f = task_.scene.fingers[static_cast<std::size_t>(release)];
      for (int c = 0; c < cell_count() && !binds; ++c) {
        const Vec3 next = cell_point(c);
        FingerVec q = FingerVec::Zero();
        const Vec3 tip = at_switch.position + contact_offset(task_.scene, at_switch, next);
        if (inverse_kinematics(f, task_.scene.dimension, tip, q) != IkStatus::Ok) continue;
        binds = !in_time(release, point, b.phase, b.sw_in, b.sw_out, next);
      }
      release_binds_cache_.try_emplace(key.view(), binds);
    }
    // A class of kind 'C' (transit_class) forbidden for this finger at this switch needs the
    // contact it left.
    if (!binds && release_kept_.count({b.phase + 1, release}) == 0) return;
  }
  b.released = release;
  b.released_point = point;
}

}  // namespace regrasp::planner
