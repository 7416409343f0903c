// The time-indexed plan (FORMATS.md "Plan file"): the object's motion phi(t), and at every sample
// the joint positions, velocities, accelerations and torques of every finger, the contact forces
// and mu_T.
//
// Object motion (planar): rotation about the mass centre, position fixed,
//   phi(t) = phi_0 + Delta s(t / D),   s(u) = 10 u^3 - 15 u^4 + 6 u^5   (quintic rest-to-rest)
// so phi', phi'' vanish at t = 0 and t = D (Delta = motion.rotate_deg, D = motion.duration).
//
// Contacting finger k (body-fixed contact r_k, a_k = R(phi) r_k), from the kinematic closure
// (1) W_O^T x_O' = J theta' and its time derivative (5):
//   tip      p_k = p_O + a_k                                   -> q_k by IK on the finger's branch
//   velocity v_k = p_O' + phi' z x a_k                         -> qd_k  = J_k^-1 v_k
//   accel.   A_k = p_O'' + phi'' z x a_k - phi'^2 a_k          -> qdd_k = J_k^-1 (A_k - Jdot_k qd_k)
// Forces (3)-(4): f_C = W# (M_O x_O'' + g_O) + E lambda, with lambda the smallest squeeze along
// the internal force of largest friction-cone margin that keeps the task's force margins (core/
// holding.hpp ForceMargins: the cones of mu (1 - friction_margin), every load of the mass margin,
// squeeze_margin newtons; core/contact.hpp solve_holding_robust). Torques from the full inverse dynamics of
// eq. (2) with Coriolis terms: tau_k = M_H qdd_k + h_H(q_k, qd_k) + g_H(q_k) + J_k^T f_k.
// A free finger follows its transit trajectory (planner/transit.hpp) with tau = M_H qdd + h_H + g_H.
//
// Handover windows (planner/handover.hpp): the switch p between phases p-1 and p happens at
// t_p = time_at(phases[p].from) over [t_contact, t_release] = handover_windows(...)[p-1], with
// the task's planner.handover_time. Inside a window of positive length a sample holds with k+1
// contacts: the regrasping finger follows its new contact by the closure from t_contact on, the
// releasing finger its old contact until t_release, and every contact force is the blend
//   f = (1 - a(t)) f_out + a(t) f_in   (a = handover_blend; f_out zero on the regrasping finger,
//                                       f_in zero on the releasing one)
// of the two k-contact grasps' holding forces at t, each with its own smallest_squeeze; the
// torques are the inverse dynamics with the blended forces, so both are continuous across the
// switch. mu_T (and its weights) is the outgoing grasp's for t < t_switch and the incoming
// grasp's from t_switch on; the per-sample re-check (ScheduleInput::recheck) checks both
// k-contact grasps in a window, since both carry load there. handover_time 0 (or a window that
// shrinks to its switch) is the instantaneous regrasp: forces and torques step at t_switch.
//
// Samples are at t_i = i / rate, i = 0 .. floor(D rate) (plus t = D when D rate is not an
// integer), so the grid is exact. A sample at a switch time belongs to the grasp that starts there
// (mu_T, phase membership); a finger in contact at a sample is never listed in transit.
#pragma once

#include "planner/task.hpp"
#include "core/model.hpp"
#include "core/plan.hpp"
#include "planner/grasp_check.hpp"
#include "planner/handover.hpp"

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace regrasp::planner {

// phi(t): the quintic rest-to-rest rotation of the task's motion.
class RotationProfile {
 public:
  explicit RotationProfile(const Motion& motion);
  double duration() const { return duration_; }
  double rotation() const { return rotate_; }  // signed total (rad)
  // Angle rotated since the start (signed, rad) and its derivatives.
  double angle(double t) const;
  double rate(double t) const;
  double acceleration(double t) const;
  // Time at which |angle| reaches `magnitude` (0 <= magnitude <= |rotation|); bisection on the
  // monotone profile to 1e-15 s.
  double time_at(double magnitude) const;
  // Object pose, velocity and acceleration [x, y, phi] at t.
  Pose pose(double t) const;
  Eigen::Vector3d velocity(double t) const;
  Eigen::Vector3d acceleration_vector(double t) const;
  // Pose after rotating by `magnitude` (unsigned, in the motion's direction) from the start.
  Pose pose_at_angle(double magnitude) const;

 private:
  Pose start_;
  double rotate_ = 0.0;
  double duration_ = 1.0;
};

// One grasp of the sequence: the fingers in contact while the object turns through
// [from, to] (unsigned angles from the start, rad), with the phase's weights.
struct GraspPhase {
  double from = 0.0;
  double to = 0.0;
  Eigen::VectorXd weights;
  std::vector<Contact> contacts;
  // The regrasp that starts this phase was inserted by the planner inside a task phase (same
  // weights as the phase before); written as the event's `inserted`.
  bool inserted = false;
  // Half-width (s) of the handover window of the switch into this phase as the search checked it
  // (SequenceModel::handover_half_width); < 0: from the task's handover_time by the rule of
  // planner/handover.hpp for fixed switches.
  double handover_half = -1.0;
};

// Joint state of one finger at one instant.
struct JointState {
  FingerVec q = FingerVec::Zero();
  FingerVec qd = FingerVec::Zero();
  FingerVec qdd = FingerVec::Zero();
};

// Kinematic closure of one contacting finger at time t (the formulas above). Returns false when
// the contact is unreachable or J is singular.
[[nodiscard]] bool contact_joint_state(const Scene& scene, const RotationProfile& profile,
                                       const Contact& contact, double t, JointState& out);

// The joint angles alone of contact_joint_state, for a caller that needs no velocities (the
// transit planner's clearance of the holding fingers): the same q, false where it is false
// (unreachable, or J singular) but for the velocities' own check (contact_joint_state also fails
// when qd or qdd is not finite, which finite inputs and a well-conditioned J rule out).
[[nodiscard]] bool contact_joint_angles(const Scene& scene, const RotationProfile& profile, const Contact& contact,
                                        double t, FingerVec& q);

// Same, for a fingertip that is at body-fixed point r(t) = p_OC + d(t) n_out with an offset
// d(t), d'(t), d''(t) along the outward normal n_out (O frame): used by transit approach and
// retreat, where the relative velocity d' n_out vanishes at the contact.
[[nodiscard]] bool offset_joint_state(const Scene& scene, const RotationProfile& profile,
                                      int finger, const Vec3& p_OC, const Vec3& n_out_O, double d,
                                      double dd, double ddd, double t, JointState& out);

// The free finger's motion between a release (or t = 0) and a regrasp (or t = D). `state` refers
// to the scene it was planned in, which must outlive it; outside its trajectory it returns NaN.
struct FreeMotion {
  int finger = -1;
  double t_start = 0.0;
  double t_end = 0.0;
  std::function<JointState(double t)> state;  // valid on [t_start, t_end]
  std::function<bool(double t)> moving;       // true when in transit (not idle)
};

// Result of one sample of the inverse dynamics.
struct SampleDynamics {
  Eigen::VectorXd q, qd, qdd, tau;        // every joint of the hand (joint_names order)
  std::vector<Eigen::Vector2d> forces;    // per contact in force (U)
  std::vector<Eigen::Vector2d> normals;   // inward unit normals (U)
  std::vector<int> fingers;               // finger of each force
  Eigen::VectorXd lambda;                 // internal force chosen
  double holding_margin = 0.0;            // cone margin of f_C (N)
  double mu_T = 0.0;
  std::optional<double> mu_T_normalised;  // none where the grasp has no time scale (no gravity)
};

// Inverse dynamics of the grasp `phase` at time t; free fingers from `free` (by finger, may be
// empty for fingers that are not covered: they then hold their `rest` joint state).
[[nodiscard]] bool sample_dynamics(const Scene& scene, const RotationProfile& profile,
                                   const GraspPhase& phase, double t,
                                   const std::vector<const FreeMotion*>& free,
                                   const std::vector<FingerVec>& rest, SampleDynamics& out,
                                   std::string& error, const ForceMargins& margins = ForceMargins{});

// Inverse dynamics at time t inside the handover window between the grasps `before` and `after`
// (the header comment): k+1 contacts, forces (1 - a) f_out + a f_in, mu_T of `before` until
// window.t_switch and of `after` from it. The forces are listed for the current grasp's contacts
// first, then for the other grasp's extra finger.
[[nodiscard]] bool handover_dynamics(const Scene& scene, const RotationProfile& profile,
                                     const GraspPhase& before, const GraspPhase& after,
                                     const HandoverWindow& window, double t,
                                     const std::vector<const FreeMotion*>& free,
                                     const std::vector<FingerVec>& rest, SampleDynamics& out,
                                     std::string& error, const ForceMargins& margins = ForceMargins{});

// The switch times of a sequence of grasps (phases[1..].from through the profile) and their
// handover windows for the task's planner.handover_time.
// A phase's handover_half, when set, overrides the rule.
std::vector<HandoverWindow> phase_windows(const Task& task, const std::vector<GraspPhase>& phases);
std::vector<HandoverWindow> phase_windows(const RotationProfile& profile, double handover_time,
                                          const std::vector<GraspPhase>& phases);

struct ScheduleInput {
  const Task* task = nullptr;
  nlohmann::json task_json;             // embedded verbatim in the plan
  std::vector<GraspPhase> phases;       // in order, covering [0, |rotation|]
  std::vector<FreeMotion> free_motions; // transit trajectories
  std::vector<FingerVec> rest;          // joint state of each finger when idle and uncovered
  FeasibilityOptions feasibility;       // for the re-check at every sample
  bool recheck = true;                  // check_grasp at every sample (final plan validity)
};

struct ScheduleResult {
  bool ok = false;
  std::string error;  // one line when not ok
  Plan plan;
};

// Builds the plan: samples, phases, events (mu_T before / after at each switch; t_contact and
// t_release when the window has a positive length; inserted), summary (planning_seconds is left
// for the caller).
[[nodiscard]] ScheduleResult build_schedule(const ScheduleInput& input);

}  // namespace regrasp::planner
