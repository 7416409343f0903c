// The time-indexed plan: what `regrasp plan` produces and `regrasp replay` / `regrasp export`
// consume. It mirrors the plan file of core/io/FORMATS.md ("Plan file", format
// "regrasp-plan/1") field for field; core/io/plan_io.hpp reads and writes it.
//
// File layout (required fields unless marked optional; SI units, radians, `_deg` in degrees):
//
//   format       "regrasp-plan/1"
//   task         the task file it was planned from, embedded as a JSON object (FORMATS.md,
//                "Task file"); kept verbatim. Its `dimension` (default 2) fixes the pose layout.
//   joint_names  ["<finger>/q1", "<finger>/q2", ...] for every finger of the hand, in hand order
//                (planar fingers have 2 joints, spatial 3). Every per-joint array below is in this
//                order and has this length.
//   events       [{t, phi_deg, release, regrasp, contact, mu_T_before, mu_T_after}]: at time t
//                (object angle phi_deg from the start orientation) finger `release` lets go and
//                finger `regrasp` takes hold at body-fixed point `contact` ([x, y] planar,
//                [x, y, z] spatial). mu_T_before is the measure of the grasp that ends there
//                (under the weights of the phase that ends), mu_T_after that of the grasp that
//                starts (under the weights of the phase that starts): the left and right limits
//                of samples[].mu_T at t. Increasing t.
//                Optional (an extension of FORMATS.md's core; a file without them reads as before,
//                an instantaneous regrasp):
//                  t_contact, t_release  the handover window, t_contact <= t <= t_release: the
//                                  regrasping finger touches the object at t_contact, the releasing
//                                  one leaves it at t_release, and in between both hold with the
//                                  kept fingers (k + 1 contacts). Both or neither; windows of
//                                  successive events do not overlap (t_release <= the next
//                                  event's t_contact; an event without a window counts as
//                                  [t, t]). The contact forces load the regrasping finger from
//                                  zero and unload the releasing one to zero (planner/handover.hpp),
//                                  so forces and torques have no step at t.
//                  inserted        true: a regrasp the planner added strictly inside a task phase
//                                  (its new plan phase keeps that task phase's weights) rather
//                                  than at one of the task's switch angles. Default false.
//   phases       [{t_start, t_end, fingers, contacts, weights}]: during [t_start, t_end) the
//                fingers `fingers` (names) hold the object at the body-fixed `contacts` (one per
//                finger), with task weights `weights` (diagonal of T, one per component of x_O).
//                t_start < t_end; phases do not overlap and come in time order. The last phase
//                is closed: [t_start, t_end]. Every sample's t lies in a phase (to 1e-9 s).
//                Optional `mu_T_band` {lo, hi, worst_ratio, t_worst, samples, combinations,
//                refined?, min_holding_margin, issues?}: the phase's samples' bands summed up
//                (PlanPhaseBand).
//   samples      [{t, pose, q, qd, qdd, tau, contact_forces, mu_T, mu_T_normalised?, transit?}] at a
//                fixed rate,
//                strictly increasing t >= 0:
//                  pose            planar [x, y, phi]; spatial {position [x, y, z],
//                                  quaternion [w, x, y, z]} (as in the grasp file)
//                  q, qd, qdd      joint positions, velocities, accelerations (joint_names order)
//                  tau             joint torques (joint_names order): inverse dynamics of eq. (2),
//                                  tau = M_H q'' + h_H + g_H + J^T f_C
//                  contact_forces  [{finger, force, normal?}] one per finger in contact: force of
//                                  the finger on the object in U ([fx, fy] or [fx, fy, fz]);
//                                  optional `normal`, the inward unit surface normal in U (the
//                                  viewer draws the friction cone about it). Inside an
//                                  event's window the list has k + 1 entries: the regrasping
//                                  finger's in [t_contact, t) and the releasing finger's in
//                                  [t, t_release] besides the phase's own fingers.
//                  mu_T            the task-oriented measure of the current grasp, eq. (19),
//                                  in [0, 1]. A sample at an event's t belongs to the grasp
//                                  that starts there. Inside a window too: the outgoing k-contact
//                                  grasp's before t, the incoming one's from t on.
//                  mu_T_normalised optional: the time-normalised measure of the same grasp
//                                  under the same weights (core/measure.hpp), in [0, 1]; the
//                                  planner writes it wherever the grasp has a time scale. Which of
//                                  the two the planner optimised is the embedded task's
//                                  planner.measure.
//                  transit         optional: names of the fingers out of contact that are moving
//                                  (approaching a regrasp or retreating after a release). A finger
//                                  neither in contact_forces nor in transit is idle; a finger in
//                                  contact_forces is never in transit.
//                  mu_T_band       optional [lo, hi]: the range of mu_T of the sample's phase grasp
//                                  with each contact moved along the surface over a grid of
//                                  [-delta, delta] (planner/mu_band.hpp; summary.mu_T_band gives
//                                  delta); lo <= hi, and lo <= mu_T <= hi as the planner
//                                  writes it (the reader checks lo <= hi only).
//                  band_issues     optional, with mu_T_band: counts of the evaluated grasps that
//                                  {off_face, unreachable, singular} (no mu_T: left out of the
//                                  band), {joint_limit, not_holding} (in the band, flagged); only
//                                  non-zero counts are written.
//   summary      {min_mu_T, mean_mu_T, planning_seconds, and optionally regrasps (count),
//                duration (s), sample_rate (Hz), status (string), planner (object: free-form
//                statistics of the planner, kept verbatim), mu_T_band (object: the band's
//                settings, PlanBandSettings; present when samples carry mu_T_band)}
//
// No NaN or infinity anywhere: the reader rejects one and the writer refuses to write one.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace regrasp {

inline constexpr const char* kPlanFormat = "regrasp-plan/1";

// Object pose of one sample. Planar: position (x, y, 0) and phi. Spatial: position and the unit
// quaternion [w, x, y, z] exactly as read (not renormalised, so that a file round-trips).
struct PlanPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  double phi = 0.0;
  Eigen::Vector4d quaternion = Eigen::Vector4d(1.0, 0.0, 0.0, 0.0);  // [w, x, y, z]

  bool operator==(const PlanPose& o) const {
    return position == o.position && phi == o.phi && quaternion == o.quaternion;
  }
};

struct PlanContactForce {
  std::string finger;
  Eigen::VectorXd force;                  // size dimension, in U
  std::optional<Eigen::VectorXd> normal;  // inward unit normal in U

  bool operator==(const PlanContactForce& o) const {
    return finger == o.finger && force == o.force && normal == o.normal;
  }
};

// Counts of perturbed grasps by what went wrong (planner/mu_band.hpp). The first three have no
// mu_T and are left out of a band; the last two are in it, flagged.
struct PlanBandIssues {
  int off_face = 0;     // a contact moved off the face it is on (past a corner)
  int unreachable = 0;  // a finger cannot reach its moved contact (IK)
  int singular = 0;     // J, W or M_sys singular at the moved contacts
  int joint_limit = 0;  // reached outside a joint limit
  int not_holding = 0;  // no internal force holds the load in the cones of the lowest friction
  bool any() const { return off_face || unreachable || singular || joint_limit || not_holding; }
  int lost() const { return off_face + unreachable + singular; }
  PlanBandIssues& operator+=(const PlanBandIssues& o) {
    off_face += o.off_face;
    unreachable += o.unreachable;
    singular += o.singular;
    joint_limit += o.joint_limit;
    not_holding += o.not_holding;
    return *this;
  }
  bool operator==(const PlanBandIssues& o) const {
    return off_face == o.off_face && unreachable == o.unreachable && singular == o.singular &&
           joint_limit == o.joint_limit && not_holding == o.not_holding;
  }
};

struct PlanSample {
  double t = 0.0;
  PlanPose pose;
  Eigen::VectorXd q, qd, qdd, tau;  // size joint_names
  std::vector<PlanContactForce> contact_forces;
  double mu_T = 0.0;
  std::optional<double> mu_T_normalised;  // the time-normalised mu_T of the same grasp
  std::optional<std::vector<std::string>> transit;
  std::optional<Eigen::Vector2d> mu_T_band;  // [lo, hi]
  std::optional<PlanBandIssues> band_issues;  // only with mu_T_band, only when any()

  bool operator==(const PlanSample& o) const {
    return t == o.t && pose == o.pose && q == o.q && qd == o.qd && qdd == o.qdd && tau == o.tau &&
           contact_forces == o.contact_forces && mu_T == o.mu_T && mu_T_normalised == o.mu_T_normalised &&
           transit == o.transit &&
           mu_T_band == o.mu_T_band && band_issues == o.band_issues;
  }
};

struct PlanEvent {
  double t = 0.0;
  double phi_deg = 0.0;
  std::string release;
  std::string regrasp;
  Eigen::VectorXd contact;  // body-fixed, size dimension
  double mu_T_before = 0.0;
  double mu_T_after = 0.0;
  std::optional<double> t_contact;  // handover window (both or neither)
  std::optional<double> t_release;
  std::optional<bool> inserted;

  // The window, [t, t] when the event declares none.
  double window_start() const { return t_contact.value_or(t); }
  double window_end() const { return t_release.value_or(t); }

  bool operator==(const PlanEvent& o) const {
    return t == o.t && phi_deg == o.phi_deg && release == o.release && regrasp == o.regrasp &&
           contact == o.contact && mu_T_before == o.mu_T_before && mu_T_after == o.mu_T_after &&
           t_contact == o.t_contact && t_release == o.t_release && inserted == o.inserted;
  }
};

// The mu_T band of one phase, over its samples that carry one.
struct PlanPhaseBand {
  double lo = 0.0;            // min of the samples' lo
  double hi = 0.0;            // max of the samples' hi
  double worst_ratio = 1.0;   // min over the samples of lo / mu_T (1 where mu_T is 0), in [0, 1]
  double t_worst = 0.0;       // the sample where worst_ratio is reached
  int samples = 0;            // samples evaluated
  int combinations = 0;       // grasps per sample (grid^k, the nominal included)
  int refined = 0;            // further grasps evaluated by the band's refinement (optional)
  double min_holding_margin = 0.0;  // N: the lowest holding margin over the evaluated grasps in
                                    // the cones of the lowest friction (< 0: some grasp slips)
  PlanBandIssues issues;      // summed over the samples

  bool operator==(const PlanPhaseBand& o) const {
    return lo == o.lo && hi == o.hi && worst_ratio == o.worst_ratio && t_worst == o.t_worst &&
           samples == o.samples && combinations == o.combinations && refined == o.refined &&
           min_holding_margin == o.min_holding_margin && issues == o.issues;
  }
};

struct PlanPhase {
  double t_start = 0.0;
  double t_end = 0.0;
  std::vector<std::string> fingers;
  std::vector<Eigen::VectorXd> contacts;  // body-fixed, one per finger
  Eigen::VectorXd weights;                // size pose_dim
  std::optional<PlanPhaseBand> mu_T_band;

  bool operator==(const PlanPhase& o) const {
    return t_start == o.t_start && t_end == o.t_end && fingers == o.fingers &&
           contacts == o.contacts && weights == o.weights && mu_T_band == o.mu_T_band;
  }
};

// How the band was computed (planner/mu_band.hpp BandOptions).
struct PlanBandSettings {
  double delta = 0.0;              // m: each contact moves by up to +-delta along the surface
  double friction_fraction = 0.0;  // holding is checked with mu (1 - friction_fraction)
  int grid = 3;                    // offsets per contact, evenly over [-delta, delta] (odd)
  int every = 1;                   // every how many samples of a phase carry a band
  double seconds = 0.0;            // time spent computing it
  bool refine = false;             // also mu_T at the extremes of the grid's quadratic (optional)

  bool operator==(const PlanBandSettings& o) const {
    return delta == o.delta && friction_fraction == o.friction_fraction && grid == o.grid &&
           every == o.every && seconds == o.seconds && refine == o.refine;
  }
};

struct PlanSummary {
  double min_mu_T = 0.0;
  double mean_mu_T = 0.0;
  double planning_seconds = 0.0;
  std::optional<int> regrasps;
  std::optional<double> duration;
  std::optional<double> sample_rate;
  std::optional<std::string> status;
  std::optional<nlohmann::json> planner;  // free-form object
  std::optional<PlanBandSettings> mu_T_band;

  bool operator==(const PlanSummary& o) const {
    return min_mu_T == o.min_mu_T && mean_mu_T == o.mean_mu_T &&
           planning_seconds == o.planning_seconds && regrasps == o.regrasps &&
           duration == o.duration && sample_rate == o.sample_rate && status == o.status &&
           planner == o.planner && mu_T_band == o.mu_T_band;
  }
};

struct Plan {
  std::string format = kPlanFormat;
  nlohmann::json task = nlohmann::json::object();  // embedded task file, verbatim
  int dimension = 2;                               // from task.dimension (default 2)
  std::vector<std::string> joint_names;
  std::vector<PlanEvent> events;
  std::vector<PlanPhase> phases;
  std::vector<PlanSample> samples;
  PlanSummary summary;

  int pose_dim() const { return dimension == 2 ? 3 : 6; }
  // Finger names in hand order, from joint_names ("<finger>/q<i>" prefixes, first appearance).
  std::vector<std::string> finger_names() const;
  // The finger of a joint name: "f1/q2" -> "f1" (a name without '/' is its own finger).
  static std::string finger_of_joint(const std::string& joint);

  bool operator==(const Plan& o) const {
    return format == o.format && task == o.task && dimension == o.dimension &&
           joint_names == o.joint_names && events == o.events && phases == o.phases &&
           samples == o.samples && summary == o.summary;
  }
};

// The joint names FORMATS.md's plan file uses for a hand: "<finger>/q1", "<finger>/q2", ...
// for every finger in hand order. `dofs[i]` is finger i's joint count.
std::vector<std::string> plan_joint_names(const std::vector<std::string>& fingers,
                                          const std::vector<int>& dofs);

// The phase that covers time t: the last phase p with t >= phases[p].t_start - tol, so that a
// time within tol of a switch belongs to the phase after it. Outside [t_start of the first - tol,
// t_end of the last + tol], in a gap between two phases, or with no phases: -1; with `clamp` the
// nearest phase instead (0 when there are none).
int phase_at(const std::vector<PlanPhase>& phases, double t, double tol = 0.0, bool clamp = false);

}  // namespace regrasp
