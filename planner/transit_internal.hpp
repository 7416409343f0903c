// What the transit planner's sources share (planner/transit.hpp describes the transit; not
// installed, and free of OMPL's headers): the trajectory of one transit and its segment blend
// (transit_trajectory.cpp), the collision context and the folded configurations near the base
// (transit_environment.cpp) and the search of the middle piece (transit_search.cpp).
#pragma once

#include "planner/transit.hpp"

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace regrasp::planner::transit_internal {

// One segment of the middle piece at time t: the rest-to-rest quintic from (qa, ta) to (qb, tb)
// along the straight joint-space line, plus, on the first segment (v0, a0 given), the quintic
// Hermite terms that start it with the retreat's velocity and acceleration and, on the last
// (v1, a1 given), those that end it with the approach's. The motion validator checks exactly this
// curve, so the planned path and the executed one are the same (a check of the straight (q, t)
// line would not be: the quintic reaches a point of the line at another time than the line does,
// and the object has moved on by then).
void segment_state(const FingerVec& qa, double ta, const FingerVec& qb, double tb, const FingerVec* v0,
                   const FingerVec* a0, const FingerVec* v1, const FingerVec* a1, double t, JointState& js);

// The object's outward surface normal at body point p (planar).
Vec3 outward_normal(const Scene& scene, const Vec3& p);

// The trajectory of one transit.
// It outlives plan_transit (FreeMotion::state keeps it), so it owns a copy of the profile; the
// scene must outlive the motion (FreeMotion's contract).
struct Trajectory {
  const Scene* scene = nullptr;
  std::optional<RotationProfile> profile_copy;
  const RotationProfile* profile = nullptr;
  int finger = -1;
  double t_a = 0.0, t_b = 0.0;
  double retreat_end = 0.0, approach_start = 0.0;
  bool from_contact = false, to_contact = false;
  Vec3 p_release = Vec3::Zero(), n_release = Vec3::Zero();
  Vec3 p_regrasp = Vec3::Zero(), n_regrasp = Vec3::Zero();
  // d_off of the retreat and of the approach (the first candidate that works, plan_transit).
  double d_release = kTransitOffset, d_regrasp = kTransitOffset;
  // Middle: waypoints and times, boundary velocity / acceleration.
  std::vector<FingerVec> wq;
  std::vector<double> wt;
  // Velocity and acceleration at each waypoint (smooth_middle); empty: every segment is the
  // rest-to-rest quintic, with v0 / a0 and v1 / a1 on the first and the last.
  std::vector<FingerVec> wv, wa;
  FingerVec v0 = FingerVec::Zero(), a0 = FingerVec::Zero(), v1 = FingerVec::Zero(), a1 = FingerVec::Zero();
  bool has_middle = false;

  // Offset piece: tip at p + d n_out in O, d = d_off * profile.
  bool offset_state(const Vec3& p, const Vec3& n, double d, double dd, double ddd, double t, JointState& js) const {
    return offset_joint_state(*scene, *profile, finger, p, n, d, dd, ddd, t, js);
  }

  bool eval(double t, JointState& js) const;
};

// Collision context: contacting fingers at time t plus the free finger at q.
struct Environment {
  // The context of a transit request: its scene, profile, grasps, finger, clearance, handover
  // time and the other free fingers it must clear.
  explicit Environment(const TransitRequest& req);

  const Scene* scene = nullptr;
  const RotationProfile* profile = nullptr;
  const std::vector<GraspPhase>* phases = nullptr;
  int finger = -1;
  double min_clearance = 0.0;
  double handover_time = 0.0;
  mutable std::vector<double> starts;  // cache of the phases' start times
  mutable std::vector<HandoverWindow> windows;  // windows[p - 1]: the switch into phase p
  // The other free fingers: transits planned before this one, and parked fingers (never used).
  const std::vector<FreeMotion>* others = nullptr;
  const std::vector<FingerState>* parked = nullptr;
  // The object's planar shape, built once (null for a spatial scene).
  std::shared_ptr<const PlanarShape> shape;

  double clearance_at(const FingerVec& q, double t) const;
};

// Configurations clear of the object and the contacting fingers over [t0, t1]: the tip at
// candidate points near the base (folded finger), in the order tried, those clear at every check
// time (at most `limit` of them).
std::vector<FingerVec> home_candidates(const Environment& env, double t0, double t1, std::size_t limit);
bool home_configuration(const Environment& env, double t0, double t1, FingerVec& q);

// A transit that fails at a blocked end (its retreat or approach, or an end of its middle
// piece), before any search: res.start_blocked and res.goal_blocked, and res.error
// "finger "<finger>": no collision-free transit found" followed by start_why and goal_why for
// the ends that are not clear.
void blocked_ends(TransitResult& res, const std::string& finger, bool start_clear, const char* start_why,
                  bool goal_clear, const char* goal_why);

// The middle piece of the transit `req` (its finger, iterations and time limit) over
// [traj.retreat_end, traj.approach_start]: a path in (q, t) from any of `starts` to any of
// `goals` (both lists are reduced to the ends within bounds and clear), by RRTConnect and, for a
// two-joint finger, the grid fallback; simplified and re-timed. Its first segment starts with
// s0's velocity and acceleration when the transit leaves a contact, its last ends with s1's when
// it reaches one. The waypoints and their times are appended to traj.wq and traj.wt. False, with
// res.error (and start_blocked, goal_blocked, time_capped) set, when no path is found; res.grid
// says whether the grid found it.
bool search_middle(const Environment& env, const TransitRequest& req, std::vector<FingerVec>& starts,
                   std::vector<FingerVec>& goals, const JointState& s0, const JointState& s1, Trajectory& traj,
                   TransitResult& res);

// The waypoint velocities traj.wv and accelerations traj.wa of the clamped cubic spline through
// traj's waypoints at their times traj.wt: slopes v0 and v1 at the ends, end accelerations a0
// and a1 (the first and the last segment's quintics match them), interior values scaled by
// `scale` (1: the spline, whose accelerations agree from both sides of every waypoint). False
// when there are fewer than three waypoints (nothing to pass) or a segment has no duration.
bool spline_nodes(Trajectory& traj, double scale);

// The times of a transit's final re-check (plan_transit): span / n apart from t_start, n the
// fewest steps of at most kTransitCheckStep (at least 2). smooth_middle checks them too.
std::vector<double> recheck_times(double t_start, double span);

// The joint box of the middle piece's search: the finger's joint limits, or +-1.5 pi.
void joint_box(const Finger& f, FingerVec& lo, FingerVec& hi);

// Smooths the middle piece of `traj` (its waypoints and times from search_middle): the joints
// pass through the interior waypoints without stopping, with the velocities and accelerations of
// the C2 cubic spline through the waypoints, clamped to v0 and v1 (the first and the last
// segment are quintics that also match a0 and a1), so q, qd and qdd stay continuous. The
// waypoints keep their positions; their times are first moved to lower the spline's peak joint
// acceleration (coordinate descent by golden-section search, without collision checks). The
// candidates, in the order tried: the spline at those times, at times 3/4, 1/2 and 1/4 of the way
// there from the search's, at the search's times, and the last at half its interior velocities
// and accelerations. The first kept is the first that, on every kTransitCheckStep of its
// segments and on the `checks` times given (the re-check's), clears the object and the other
// fingers, stays within `lo`-`hi`, keeps every joint speed within the rest-to-rest quintic's peak
// at kTransitJointSpeed (1.875 times it) and peaks in joint acceleration below the rest-to-rest
// path. Returns whether it smoothed (else traj keeps the rest-to-rest blend).
bool smooth_middle(const Environment& env, const FingerVec& lo, const FingerVec& hi, int dofs,
                   const std::vector<double>& checks, Trajectory& traj);

}  // namespace regrasp::planner::transit_internal
