// The free finger's transit (see transit.hpp): plan_transit, which assembles one transit from
// its retreat, middle and approach pieces and re-checks the whole trajectory, and
// plan_transits, which plans every free interval of a sequence of grasps (the handover windows
// of planner/handover.hpp bound them) and parks the fingers that are never used. The pieces'
// time parameterisation is in transit_trajectory.cpp, the collision context in
// transit_environment.cpp and the middle piece's search in transit_search.cpp.
#include "planner/transit.hpp"
#include "planner/transit_internal.hpp"

#include "core/constants.hpp"
#include "core/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>

namespace regrasp::planner {

namespace transit_internal {

void blocked_ends(TransitResult& res, const std::string& finger, bool start_clear, const char* start_why,
                  bool goal_clear, const char* goal_why) {
  res.start_blocked = !start_clear;
  res.goal_blocked = !goal_clear;
  res.error = "finger \"" + finger + "\": no collision-free transit found" +
              (start_clear ? std::string() : std::string(start_why)) + (goal_clear ? std::string() : std::string(goal_why));
}

}  // namespace transit_internal

using transit_internal::blocked_ends;
using transit_internal::Environment;
using transit_internal::Trajectory;
using transit_internal::home_candidates;
using transit_internal::home_configuration;
using transit_internal::outward_normal;
using transit_internal::recheck_times;
using transit_internal::search_middle;

TransitResult plan_transit(const TransitRequest& req) {
  TransitResult res;
  const Scene& scene = *req.scene;
  const Finger& f = scene.fingers[req.finger];
  auto traj = std::make_shared<Trajectory>();
  traj->scene = req.scene;
  traj->profile_copy.emplace(*req.profile);
  traj->profile = &*traj->profile_copy;
  traj->finger = req.finger;
  traj->t_a = req.t_start;
  traj->t_b = req.t_end;
  traj->from_contact = req.from_contact;
  traj->to_contact = req.to_contact;
  traj->p_release = req.release_point;
  traj->p_regrasp = req.regrasp_point;
  if (req.from_contact) traj->n_release = outward_normal(scene, req.release_point);
  if (req.to_contact) traj->n_regrasp = outward_normal(scene, req.regrasp_point);
  const double span = req.t_end - req.t_start;
  if (!(span > 0.0)) {
    res.error = "empty transit interval";
    return res;
  }
  // Whichever ends are contacts, the span must hold three pieces of min_piece_time (transit_fits).
  if (!transit_fits(req.t_start, req.t_end, req.min_piece_time)) {
    char text[200];
    std::snprintf(text, sizeof text,
                  "finger \"%s\": its transit of %.3g s is shorter than three pieces of %d sample intervals "
                  "(%.3g s at planner.sample_rate %.4g Hz)",
                  f.name.c_str(), span, kTransitPieceSamples, 3.0 * req.min_piece_time,
                  kTransitPieceSamples / req.min_piece_time);
    res.error = text;
    return res;
  }
  const double delta = transit_piece_time(req.t_start, req.t_end, req.min_piece_time);
  traj->retreat_end = req.from_contact ? req.t_start + delta : req.t_start;
  traj->approach_start = req.to_contact ? req.t_end - delta : req.t_end;
  const Environment env(req);

  {
    // The middle piece: RRTConnect in (q, t), from the retreat's end (or the home configuration
    // at rest) to the approach's start (or home). A finger released for good (free from t = 0)
    // first tries to stay at its retreat's (approach's) offset, following the object: no middle.
    JointState s0, s1;
    traj->has_middle = false;
    // The retreat and the approach: the first of a few directions and lengths (transit.hpp)
    // along which the tip leaves (reaches) its contact within reach, clear of the object away
    // from the tip and of the other fingers. A finger stretched at its contact may not reach
    // 5 cm out along the normal, but can back off towards its base.
    const auto piece_clear = [&](double t0, double t1) {
      const int n = std::max(1, static_cast<int>(std::ceil((t1 - t0) / kTransitCheckStep)));
      for (int i = 0; i <= n; ++i) {
        const double t = t0 + (t1 - t0) * static_cast<double>(i) / n;
        JointState js;
        if (!traj->eval(t, js) || env.clearance_at(js.q, t) <= env.min_clearance) return false;
      }
      return true;
    };
    const auto choose = [&](const Vec3& p, double t_at, Vec3& dir, double& d, double t0, double t1) {
      for (const OffsetCandidate& c : offset_candidates(scene, *req.profile, req.finger, p, t_at)) {
        dir = c.direction;
        d = c.length;
        if (piece_clear(t0, t1)) return true;
      }
      dir = outward_normal(scene, p);
      d = kTransitOffset;
      return false;
    };
    const bool retreat_clear =
        !req.from_contact || choose(req.release_point, req.t_start, traj->n_release, traj->d_release, req.t_start,
                                    traj->retreat_end);
    const bool approach_clear =
        !req.to_contact || choose(req.regrasp_point, req.t_end, traj->n_regrasp, traj->d_regrasp,
                                  traj->approach_start, req.t_end);
    if (!retreat_clear || !approach_clear) {
      blocked_ends(res, f.name, retreat_clear, " (no retreat from the released contact is reachable and clear)",
                   approach_clear, " (no approach to the new contact is reachable and clear)");
      return res;
    }
    const bool follow = req.from_contact != req.to_contact &&
                        (req.from_contact ? piece_clear(traj->retreat_end, req.t_end)
                                          : piece_clear(req.t_start, traj->approach_start));
    if (!follow) {
      // The middle piece's ends. A contact end is the retreat's end (the approach's start). A
      // free end (free from t = 0, or released for good) may be any configuration clear at its
      // time, so it has several candidates and the search takes whichever it reaches: following
      // the object at the other end's offset, standing still where that end's piece ends or
      // begins, and the folded home configurations near the base.
      std::vector<FingerVec> starts, goals;
      if (req.from_contact) {
        if (!traj->eval(traj->retreat_end, s0)) {
          res.error = "retreat unreachable";
          return res;
        }
        starts.push_back(s0.q);
      }
      if (req.to_contact) {
        if (!traj->eval(traj->approach_start, s1)) {
          res.error = "approach unreachable";
          return res;
        }
        goals.push_back(s1.q);
      }
      const auto free_end = [&](double t, const FingerVec* still, std::vector<FingerVec>& out) {
        std::vector<FingerVec> c;
        JointState js;
        // No middle yet: the offset that follows the object.
        if ((req.from_contact || req.to_contact) && traj->eval(t, js)) c.push_back(js.q);
        if (still) c.push_back(*still);
        for (const FingerVec& q : home_candidates(env, t, t, 16)) c.push_back(q);
        for (const FingerVec& q : c)
          if (q.allFinite() && env.clearance_at(q, t) > env.min_clearance) out.push_back(q);
      };
      if (!req.from_contact) free_end(req.t_start, req.to_contact ? &s1.q : nullptr, starts);
      if (!req.to_contact) free_end(req.t_end, req.from_contact ? &s0.q : nullptr, goals);
      if (starts.empty() || goals.empty()) {
        res.start_blocked = starts.empty();
        res.goal_blocked = goals.empty();
        res.error = "finger \"" + f.name + "\": no collision-free " +
                    (starts.empty() ? std::string("start") : std::string("end")) + " configuration";
        return res;
      }
      // Each end comes from its own IK, which may name a joint's angle a whole turn away from the
      // other end's (nearest_turn, core/kinematics.hpp; the planar IK's cut lies where the tip
      // crosses the base frame's -x axis): the middle would then go the long way round, a whole
      // turn through the object and the other fingers, or find its end outside the joint box.
      // So a contact end is taken at its turn nearest zero, and the other ends at their turns
      // nearest it, each inside the box where a turn is (the schedule then keeps the plan's
      // joints continuous across the pieces).
      {
        FingerVec lo, hi;
        transit_internal::joint_box(f, lo, hi);
        const auto turned = [&](FingerVec q, const FingerVec& ref) {
          for (int j = 0; j < f.dofs(); ++j) {
            const double near = nearest_turn(q[j], ref[j]);
            double best = near;
            bool inside = near >= lo[j] && near <= hi[j];
            for (const double c : {near - 2.0 * kPi, near + 2.0 * kPi})
              if (c >= lo[j] && c <= hi[j] && (!inside || std::abs(c - ref[j]) < std::abs(best - ref[j]))) {
                best = c;
                inside = true;
              }
            q[j] = best;
          }
          return q;
        };
        const FingerVec zero = FingerVec::Zero();
        std::vector<FingerVec>& anchored = req.from_contact || !req.to_contact ? starts : goals;
        std::vector<FingerVec>& others = &anchored == &starts ? goals : starts;
        if (!anchored.empty()) {
          anchored.front() = turned(anchored.front(), zero);
          for (std::size_t i = 1; i < anchored.size(); ++i) anchored[i] = turned(anchored[i], anchored.front());
          for (FingerVec& q : others) q = turned(q, anchored.front());
        }
      }
      if (!search_middle(env, req, starts, goals, s0, s1, *traj, res)) return res;
      traj->v0 = s0.qd;
      traj->a0 = s0.qdd;
      traj->v1 = s1.qd;
      traj->a1 = s1.qdd;
      traj->has_middle = true;
      res.smooth = [traj, req](const std::vector<FreeMotion>* others) {
        TransitRequest with = req;
        with.others = others;
        FingerVec lo, hi;
        const Finger& finger = with.scene->fingers[static_cast<std::size_t>(with.finger)];
        transit_internal::joint_box(finger, lo, hi);
        return transit_internal::smooth_middle(Environment(with), lo, hi, finger.dofs(),
                                               recheck_times(with.t_start, with.t_end - with.t_start), *traj);
      };
      if (req.smooth) res.smoothed = res.smooth(req.others);
      res.waypoints = static_cast<int>(traj->wq.size());
    }
  }

  // Re-check the whole time-parametrised trajectory.
  res.min_clearance = std::numeric_limits<double>::infinity();
  for (const double t : recheck_times(req.t_start, span)) {
    JointState js;
    if (!traj->eval(t, js) || !js.q.allFinite() || !js.qd.allFinite() || !js.qdd.allFinite()) {
      res.error = "finger \"" + f.name + "\": transit unreachable at t = " + std::to_string(t) + " s";
      return res;
    }
    // The retreat and approach ends touch the object by design (tip exclusion applies there).
    const double c = env.clearance_at(js.q, t);
    res.min_clearance = std::min(res.min_clearance, c);
    if (c <= req.min_clearance) {
      res.error = "finger \"" + f.name + "\": transit collides at t = " + std::to_string(t) + " s";
      return res;
    }
  }
  res.motion.finger = req.finger;
  res.motion.t_start = req.t_start;
  res.motion.t_end = req.t_end;
  res.motion.state = [traj](double t) {
    JointState js;
    if (!traj->eval(t, js)) {  // not expected after the re-check; never a silent zero
      const double nan = std::numeric_limits<double>::quiet_NaN();
      js.q.setConstant(nan);
      js.qd.setConstant(nan);
      js.qdd.setConstant(nan);
    }
    return js;
  };
  res.motion.moving = [traj](double t) {
    return (traj->from_contact && t <= traj->retreat_end + 1e-12) || (traj->to_contact && t >= traj->approach_start - 1e-12) ||
           traj->has_middle;
  };
  res.ok = true;
  return res;
}

TransitPlan plan_transits(const Task& task, const std::vector<GraspPhase>& phases, double min_clearance) {
  TransitPlan out;
  const Scene& scene = task.scene;
  const RotationProfile profile(task.motion);
  const int nf = static_cast<int>(scene.fingers.size());
  out.rest.assign(static_cast<std::size_t>(nf), FingerVec::Zero());
  // Handover windows: a release at the switch into phase p ends its window (the finger leaves
  // at t_release), a regrasp at the switch into phase q starts it (the finger touches at
  // t_contact).
  const std::vector<HandoverWindow> windows = phase_windows(task, phases);
  const double D = profile.duration();
  auto holds = [&](std::size_t p, int fi, Vec3* point) {
    for (const Contact& c : phases[p].contacts)
      if (c.finger == fi) {
        if (point) *point = c.p_OC;
        return true;
      }
    return false;
  };
  // Fingers that are never used wait out of the way first, at configurations clear of the
  // object, the holding fingers and each other throughout the motion; then the transits, each
  // clear of the transits planned before it and of the parked fingers.
  std::vector<FingerState> parked;
  // The transit request of finger fi (clear of the parked fingers); Environment(request(fi)) is
  // its collision context.
  const auto request = [&](int fi) {
    TransitRequest req;
    req.scene = &scene;
    req.profile = &profile;
    req.phases = &phases;
    req.finger = fi;
    req.min_clearance = min_clearance;
    req.handover_time = task.planner.handover_time;
    req.min_piece_time = transit_min_piece(task.planner.sample_rate);
    req.parked = &parked;
    return req;
  };
  std::vector<int> unused_moving;
  std::vector<bool> used(static_cast<std::size_t>(nf), false);
  for (std::size_t p = 0; p < phases.size(); ++p)
    for (const Contact& c : phases[p].contacts) used[static_cast<std::size_t>(c.finger)] = true;
  for (int fi = 0; fi < nf; ++fi) {
    if (used[static_cast<std::size_t>(fi)]) continue;
    if (!home_configuration(Environment(request(fi)), 0.0, D, out.rest[static_cast<std::size_t>(fi)])) {
      // No place to wait still: the finger moves out of the way, a transit from a free start to
      // a free end (kept with the transits; later transits clear it).
      unused_moving.push_back(fi);
      continue;
    }
    FingerState st;
    st.finger = fi;
    st.q = out.rest[static_cast<std::size_t>(fi)];
    st.in_contact = false;
    parked.push_back(st);
  }
  std::vector<FreeMotion> moving;  // the unused fingers that cannot wait still
  // Each motion's smoothing (TransitResult::smooth), in the order of out.motions: the transits
  // are planned rest-to-rest at their waypoints (as the search checks them) and smoothed once
  // all are planned, each against all the others as they are by then, so that every pair is
  // checked in its final form when the later of the two is smoothed.
  std::vector<std::function<bool(const std::vector<FreeMotion>*)>> moving_smooth, smooth;
  for (const int fi : unused_moving) {
    TransitRequest req = request(fi);
    req.t_start = 0.0;
    req.t_end = D;
    req.others = &moving;
    req.smooth = false;
    const TransitResult r = plan_transit(req);
    if (!r.ok) {
      out.error = "transit: finger \"" + scene.fingers[static_cast<std::size_t>(fi)].name +
                  "\" is never used and can neither wait clear of the object and the other fingers nor move "
                  "clear of them" + (r.time_capped ? " (" + r.error + ")" : std::string());
      out.time_capped = r.time_capped;
      // The holders that box it in are to blame: the switch into the phase that holds when no
      // folded pose near its base is clear any more (the first such instant, 10 ms steps; the
      // first switch when that is phase 0). None without a switch, or when every instant has one.
      out.blame_phase = -1;
      if (!r.time_capped && phases.size() > 1) {
        const Environment env(request(fi));
        const int steps = std::max(1, static_cast<int>(std::ceil(D / 0.01)));
        for (int i = 0; i <= steps && out.blame_phase < 0; ++i) {
          const double t = D * i / steps;
          if (!home_candidates(env, t, t, 1).empty()) continue;
          int p = 0;
          for (std::size_t k = 1; k < phases.size(); ++k)
            if (t >= profile.time_at(phases[k].from)) p = static_cast<int>(k);
          out.blame_phase = std::max(1, p);
        }
      }
      return out;
    }
    moving.push_back(r.motion);
    moving_smooth.push_back(r.smooth);
  }
  // The transits in a finger order: each clears those planned before it. When one fails where
  // an earlier-planned transit overlaps it in time, its finger goes first and all are planned
  // again (once per finger; deterministic).
  std::vector<int> order;
  for (int fi = 0; fi < nf; ++fi)
    if (used[static_cast<std::size_t>(fi)]) order.push_back(fi);
  std::vector<bool> promoted(static_cast<std::size_t>(nf), false);
  for (;;) {
    out.motions = moving;
    smooth = moving_smooth;
    int failed = -1;
    bool overlapped = false;
    for (const int fi : order) {
      std::size_t p = 0;
      while (p < phases.size()) {
        if (holds(p, fi, nullptr)) {
          ++p;
          continue;
        }
        // A free interval [p, q): released at the start of p (if p > 0), regrasped at q (if any).
        std::size_t q = p;
        while (q < phases.size() && !holds(q, fi, nullptr)) ++q;
        TransitRequest req = request(fi);
        req.from_contact = p > 0;
        if (req.from_contact) holds(p - 1, fi, &req.release_point);
        req.t_start = p > 0 ? windows[p - 1].t_release : 0.0;
        req.to_contact = q < phases.size();
        if (req.to_contact) holds(q, fi, &req.regrasp_point);
        req.t_end = req.to_contact ? windows[q - 1].t_contact : D;
        req.others = &out.motions;
        req.smooth = false;
        const TransitResult r = plan_transit(req);
        if (!r.ok && r.time_capped) {
          out.error = "transit: " + r.error;
          out.time_capped = true;
          return out;
        }
        if (!r.ok) {
          out.error = "transit: " + r.error;
          // Blame the release unless only the regrasp end is blocked: the grasp entered at the
          // release can be entered from other grasps (another release point), whereas forbidding
          // the regrasp removes it whatever the finger did before.
          const bool blame_release = p > 0 && (r.start_blocked || !r.goal_blocked || q >= phases.size());
          out.blame_phase = blame_release || q >= phases.size() ? static_cast<int>(p) : static_cast<int>(q);
          failed = fi;
          out.failed_finger = fi;
          out.failed_from = static_cast<int>(p);
          out.failed_to = static_cast<int>(q);
          out.start_blocked = r.start_blocked;
          out.goal_blocked = r.goal_blocked;
          for (const FreeMotion& m : out.motions)
            overlapped = overlapped || (m.t_start < req.t_end && m.t_end > req.t_start);
          break;
        }
        out.motions.push_back(r.motion);
        smooth.push_back(r.smooth);
        p = q;
      }
      if (failed >= 0) break;
    }
    if (failed < 0) break;
    if (!overlapped || promoted[static_cast<std::size_t>(failed)]) return out;
    promoted[static_cast<std::size_t>(failed)] = true;
    order.erase(std::find(order.begin(), order.end(), failed));
    order.insert(order.begin(), failed);
  }
  for (std::size_t i = 0; i < out.motions.size(); ++i)
    if (smooth[i] && smooth[i](&out.motions)) ++out.smoothed;
  out.error.clear();
  out.blame_phase = -1;
  out.ok = true;
  return out;
}

}  // namespace regrasp::planner
