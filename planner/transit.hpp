// The free finger's transit between a release and its next contact (or the start / the end of
// the motion), collision-free against the moving object and the other fingers.
//
// Pieces, with t_a the release (or 0) and t_b the regrasp (or the motion's end D). With handover
// windows (planner/handover.hpp) t_a is the window's t_release, when the releasing finger leaves,
// and t_b the regrasp window's t_contact, when the regrasping finger touches; in the windows the
// finger follows its contact (planner/schedule.hpp). The fingers a transit must clear are those
// holding at t, both grasps' inside a window:
//   retreat  [t_a, t_a + delta], delta = min(0.1 s, (t_b - t_a) / 6) (transit_piece_time; a sixth, so that the
//            middle keeps two thirds of a span that the handover windows have shortened), and
//            at least kTransitPieceSamples sample intervals of the plan (below)
//            the tip leaves its contact along a fixed direction v of the object frame:
//            r(t) = p_OC + d(t) v, d = d_off s(u) (quintic), so the relative velocity is zero at
//            the release. v and d_off are the first of: the outward normal, then the normal
//            tilted towards the finger's base (n + b and n + 3 b, normalised, kept at least 0.2
//            outward), each with d_off = kTransitOffset and then half of it, whose whole piece is
//            reachable and clear (a finger stretched at its contact cannot back off along the
//            normal);
//   middle   [t_a + delta, t_b - delta]  a joint path planned by OMPL RRTConnect in (q, t) space:
//            a motion is valid when time increases, every joint speed stays below
//            kTransitJointSpeed, the joints stay within their limits and the finger clears the
//            object and the other fingers at their poses at that time (checked every
//            kTransitCheckStep of time); then shortcut and vertex reduction (PathSimplifier).
//            When RRTConnect finds no path within its iterations, a two-joint finger searches
//            a time-expanded grid of its joint box (complete at its resolution, exact segment
//            checks; grid_path in transit_search.cpp) before the transit fails.
//            The search checks each segment as the quintic rest-to-rest blend, plus quintic
//            Hermite terms on the first and last segments that match the retreat's and the
//            approach's velocity and acceleration, so q, qd, qdd are continuous. The path is then
//            smoothed (TransitRequest::smooth, smooth_middle in transit_internal.hpp): the
//            joints pass the interior waypoints without stopping, with the velocities and
//            accelerations of the C2 cubic spline through them, at waypoint times moved to
//            lower its peak acceleration (as far towards them as stays clear). It is kept only
//            when it stays clear, within the joint box and the rest-to-rest blend's peak speed,
//            and accelerates less than the blend; otherwise the blend stays;
//   approach [t_b - delta, t_b]  the mirror of the retreat: d = d_off (1 - s(u)), so the tip
//            arrives with zero velocity relative to the contact point (v and d_off chosen in
//            the same way). When no candidate works for either piece, the transit fails at
//            once with its end blocked, before any search.
// A finger free at t = 0 starts at its approach offset (following the object, at rest at t = 0);
// a finger released for good retreats and then follows the object at the offset until D. When
// that collides, the free end of the middle piece may be any configuration clear at its time
// (the search takes whichever it reaches, RRTConnect from several starts to several goals, the
// grid likewise): following the object at the offset, standing still where the other end's
// piece meets the middle, or folded near the base (16 tip positions). A finger that is never
// used waits folded near its base, or, when no such configuration stays clear throughout, makes
// a transit from a free start to a free end that the other transits then clear; when that fails
// too, the switch into the phase holding at the first instant without a clear folded pose is
// blamed (TransitPlan::blame_phase), so that the search tries a sequence that frees the finger.
// The whole trajectory is re-checked at kTransitCheckStep (recheck_times, transit_internal.hpp);
// any failure is reported.
#pragma once

#include "planner/task.hpp"
#include "core/collision.hpp"
#include "core/model.hpp"
#include "planner/schedule.hpp"

#include <functional>
#include <string>
#include <vector>

namespace regrasp::planner {

inline constexpr double kTransitJointSpeed = 8.0;   // rad/s, joint speed bound of the middle piece
inline constexpr double kTransitCheckStep = 0.002;  // s, time step of the clearance checks
inline constexpr double kTransitOffset = 0.05;      // m, d_off of retreat and approach

// The retreat (approach) candidates of plan_transit at body point p, in the order tried: the
// outward normal, then n + b and n + 3 b (b towards the finger's base in the object frame at
// t_at, normalised, kept at least 0.2 outward), each at kTransitOffset and then at half of it.
struct OffsetCandidate {
  Vec3 direction = Vec3::Zero();  // unit, object frame
  double length = 0.0;            // d_off, m
};
[[nodiscard]] std::vector<OffsetCandidate> offset_candidates(const Scene& scene, const RotationProfile& profile,
                                                             int finger, const Vec3& p, double t_at);

// Each piece of a transit (retreat, middle, approach) lasts at least this many sample intervals
// of the plan (planner.sample_rate). The samples are what a controller follows: the replay
// interpolates q and qd by cubic Hermite and the feedforward torque linearly between them, and
// so does a JointTrajectory consumer. A 5 cm retreat squeezed into two samples (a 0.13 s transit
// at 100 Hz: delta = 22 ms) is not represented by them: its reference misses the planned path by
// millimetres and its torque peaks fall between samples, and the regrasping finger strikes the
// object. Found on random task 3 of tools/random_tasks (now tasks/suite/
// circle_cw_signed_240_stagger3_quick_regrasps), whose plan verified but failed physics in 50 of
// 50 trials, while the same plan sampled at 500 Hz passed; with pieces of 3 samples it plans
// other contacts and passes 100 of 100 (tests BatonPlanFixture.TransitPieces*).
inline constexpr int kTransitPieceSamples = 3;

// The shortest piece of a plan sampled at sample_rate Hz (0 for a rate that is not positive).
[[nodiscard]] inline double transit_min_piece(double sample_rate) {
  return sample_rate > 0.0 ? kTransitPieceSamples / sample_rate : 0.0;
}

// delta: the duration of the retreat and of the approach of a transit over [t_start, t_end],
// min(0.1 s, span / 6) and at least min_piece.
[[nodiscard]] double transit_piece_time(double t_start, double t_end, double min_piece = 0.0);

// Whether [t_start, t_end] holds a transit's pieces of at least min_piece each: the retreat and
// the approach (delta each) and a middle of at least min_piece, i.e. a span of 3 min_piece.
[[nodiscard]] bool transit_fits(double t_start, double t_end, double min_piece);

// A necessary condition for a transit from release_point (left at t_start) to regrasp_point
// (touched at t_end), with pieces of at least min_piece: the span holds them (transit_fits), and
// the middle piece moves each joint at most kTransitJointSpeed, so some pair of a retreat end and
// an approach start (over offset_candidates, reachability only) must be within
// kTransitJointSpeed * (t_end - t_start - 2 delta) of each other in every joint. False means no
// transit can be planned; true says nothing about collisions. The sequence search applies it to
// a finger that regrasps at the switch after its release (SequenceModel), with the task's
// transit_min_piece.
[[nodiscard]] bool transit_in_time(const Scene& scene, const RotationProfile& profile, int finger,
                                   const Vec3& release_point, double t_start, const Vec3& regrasp_point,
                                   double t_end, double min_piece = 0.0);

struct TransitRequest {
  const Scene* scene = nullptr;
  const RotationProfile* profile = nullptr;
  const std::vector<GraspPhase>* phases = nullptr;  // the grasps (times from the profile)
  int finger = -1;
  // Release: the contact left at t_start (none when the finger is free at t = 0).
  bool from_contact = false;
  Vec3 release_point = Vec3::Zero();
  double t_start = 0.0;
  // Regrasp: the contact taken at t_end (none when the finger stays free to the end).
  bool to_contact = false;
  Vec3 regrasp_point = Vec3::Zero();
  double t_end = 0.0;
  double handover_time = 0.0;        // the task's planner.handover_time (who holds at t)
  double min_piece_time = 0.0;       // s, each piece at least this (transit_min_piece of the rate)
  double min_clearance = 0.0;
  // Other free fingers to clear: transits already planned (while they last) and parked fingers.
  const std::vector<FreeMotion>* others = nullptr;
  const std::vector<FingerState>* parked = nullptr;
  // s per RRTConnect query: a safeguard only; a query it stops fails with time_capped.
  double time_limit = 60.0;
  unsigned max_iterations = 5000;    // RRTConnect iterations (repeatable termination)
  // Pass the middle piece's waypoints without stopping (TransitResult::smooth, before the
  // re-check); false: a rest-to-rest quintic per segment, as the search's validator checks them
  // (plan_transits smooths every transit afterwards, against all the others).
  bool smooth = true;
};

struct TransitResult {
  bool ok = false;
  std::string error;
  bool start_blocked = false;  // the retreat's end (or the rest configuration) is in collision
  bool goal_blocked = false;   // the approach's start (or the rest configuration) is in collision
  bool time_capped = false;    // the wall-clock limit stopped the query before its iterations
  FreeMotion motion;
  int waypoints = 0;
  bool grid = false;           // the middle piece came from the grid fallback (two-joint fingers)
  bool smoothed = false;       // the middle piece passes its waypoints without stopping (smooth_middle)
  // When ok and the transit has a middle piece: smooths it in place (motion follows), clear of
  // the object, the holding fingers, the parked fingers and the free fingers in `others` (its own
  // finger's motions skipped) at every time of the middle piece; returns whether it smoothed.
  // The request's scene, profile, phases and parked fingers must outlive the call.
  std::function<bool(const std::vector<FreeMotion>* others)> smooth;
  double min_clearance = 0.0;  // over the re-check
};

// Plans one transit. Its RRTConnect takes its seed from OMPL's generator (seed_ompl()).
[[nodiscard]] TransitResult plan_transit(const TransitRequest& request);

// Plans every free interval of a sequence of grasps (one GraspPhase per phase).
struct TransitPlan {
  bool ok = false;
  std::string error;
  // On failure: the phase whose switch is to blame (its grasp cannot be entered with this
  // transit): the regrasp switch when only the approach is blocked or the finger was free from
  // the start, else the release switch (the grasp it enters can be entered from elsewhere, with
  // another release point, while forbidding the regrasp would remove it for every history).
  int blame_phase = -1;
  bool time_capped = false;  // a query hit its wall-clock limit: an error, nothing to blame
  // On failure: the failed transit's finger and free interval, phases [from, to) (from = 0: free
  // from the start; to = the phase count: free to the end), and which of its ends was blocked.
  int failed_finger = -1;
  int failed_from = -1;
  int failed_to = -1;
  bool start_blocked = false;
  bool goal_blocked = false;
  std::vector<FreeMotion> motions;
  std::vector<FingerVec> rest;
  int smoothed = 0;  // motions whose middle piece smooth_middle smoothed
};
[[nodiscard]] TransitPlan plan_transits(const Task& task, const std::vector<GraspPhase>& phases,
                                        double min_clearance);

}  // namespace regrasp::planner
