// Independent verification of a plan file (FORMATS.md "Plan file"; fields in core/plan.hpp).
//
// Everything is recomputed from the task (the embedded one, io::parse_manipulation_task_at, or
// one the caller holds in memory) and the listed samples, never from planner code, and compared
// with what the plan claims. Per sample (phase = the one whose [t_start, t_end) holds the
// sample's t; a sample at an event's t belongs to the phase that starts there):
//
//   time            t strictly increases and starts at 0
//   contact_set     contact_forces name exactly the phase's fingers, once each; no finger in
//                   `transit` is in contact
//   fingertip       |FK(q_k) - (p_O + R p_OC_k)| for every contacting finger k (m)
//   ik_branch       |q_k - IK(p_O + R p_OC_k)|: q_k is the solution the measure uses (the finger's
//                   elbow branch; spatial: Newton from q_seed) (rad)
//   boundary        the fingertip, mapped into O (R^T (tip - p_O)), lies on the boundary; every
//                   phase contact and event contact too (m)
//   normal          a listed `normal` equals the inward surface normal at p_OC, rotated into U
//   friction_cone   cone margin (core/contact.hpp, f_min = 0) of each force about the recomputed
//                   normal; a margin, reported as the smallest value (N)
//   closure         x_O', x_O'' from the contacting fingers' listed qd, qdd through (1) and its
//                   derivative (5): W_O^T x_O' = J qd, W_O^T [p''; alpha] = J qdd + Jdot qd -
//                   omega x (omega x a_k), solved by least squares; the residual shows fingers that
//                   do not move as one rigid body with the object (m/s^2)
//   motion          the poses lie on the task's motion (rotation about the mass centre: position
//                   fixed, angle within [0, rotate], last sample at the full rotation), and the
//                   closure's x_O', x_O'' agree with central differences of the sample poses
//   object_dynamics eq. (3): |M_O x_O'' + h_O + g_O - W f_C| with x_O'' from `closure`,
//                   h_O = [0; omega x (I_U omega)] (0 planar), g_O = -m [gravity; 0] (N, N m)
//   finger_dynamics eq. (2): |tau - (M_H qdd + h_H + g_H + J^T f_k)| for contacting fingers,
//                   |tau - (M_H qdd + h_H + g_H)| for free ones, h_H by Newton-Euler (N m)
//   joint_limits, torque_limits  margins of q and the listed tau (core/collision.hpp)
//   collision       clearance of every link against the object and the other fingers
//                   (core/collision.hpp; contacting fingers, and a finger released at this very
//                   sample, touch the object at their tip and get the tip exclusion) (m)
//   mu_T            |mu_T - evaluate_measure(pose, phase contacts, phase weights)|
// Handover windows (events[].t_contact, t_release): inside one the regrasping finger (in
// [t_contact, t)) or the releasing finger (in [t, t_release]) holds besides the phase's fingers,
// and every per-sample check above treats it as a contacting finger: contact_set requires its
// force, fingertip / ik_branch / boundary / friction_cone / closure / object_dynamics /
// finger_dynamics use all k + 1 contacts. The releasing finger touches at its tip at t_release.
// Per plan: `schedule` (phases tile the samples' time span, contacts persist across a switch,
// one event per switch at the phase boundary, release / regrasp / contact consistent with the
// two phases, the window inside the two phases, bracketed by the sample angles). Plan phases map
// to task phases by angle: an event starts the next task phase and lies within that phase's
// from_deg (its [lo, hi] range when movable), unless it is `inserted`, when it lies strictly
// inside the current task phase (between the events around it) and its new plan phase keeps that
// task phase; each plan phase has its task phase's weights, and together they cover every task
// phase. `event_mu_T` (mu_T_before / after recomputed at the event pose, the task's start rotated
// by phi_deg, under the mapped task phases' weights), `summary` (min_mu_T, mean_mu_T of the
// samples) and `continuity` (at every windowed event, the contact-force steps and the torque
// steps of the fingers in contact around it, between
// the two samples around the switch within kSwitchStepFactor times the larger neighbouring step,
// core/plan_continuity.hpp; an instantaneous event is not checked).
//
// `joint_motion` (per pair of consecutive samples and joint): |q_{k+1} - q_k - dt/2 (qd_k +
// qd_{k+1}) - dt^2/12 (qdd_k - qdd_{k+1})|, the Hermite rule (exact when q is a cubic in t over
// the interval); the listed q must be the integral of the listed qd, without a jump (joint
// angles are defined up to whole turns, core/kinematics.hpp, and a plan keeps them continuous).
//
// Central differences need both neighbours, so the `motion` derivative check skips the first
// and last sample; their x_O'' still enters (3) through the closure.
#pragma once

#include "core/model.hpp"
#include "core/plan.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace regrasp {

// Tolerances. Plans are written with 17 significant digits, so a value recomputed from the same
// formulas agrees to round-off (~1e-15 relative); the tolerances below are far above that and far
// below anything physically meaningful.
struct VerifyTolerances {
  double time = 0.0;                // s: t[k+1] - t[k] must exceed this
  double phase_time = 1e-9;         // s: phase bounds vs sample span / event times
                                    // (io::kSampleRateTolerance: times are k * dt to ~1e-15 s)
  double position = 1e-9;           // m: fingertip = contact point. IK + FK on metre links round
                                    // off at ~1e-15 m; 1e-9 m is a millionth of a millimetre
  double joint = 1e-6;              // rad: q vs IK. acos near a stretched finger loses half the
                                    // digits (sqrt(eps) ~ 1e-8), so 1e-6 rad
  double boundary = 1e-6;           // m: io::kContactOnBoundaryTolerance, as for grasp files
  double normal = 1e-9;             // unit normal components
  double cone = 1e-6;               // N: margin must be >= -cone. The planner's holding LP is
                                    // exact to ~1e-10 of the force scale (kHoldingRelTolerance)
  double closure = 1e-6;            // m/s, m/s^2 (rad/s, rad/s^2) per unit of (1 + |value|):
                                    // J qd, J qdd + Jdot qd round off at ~1e-14
  double dynamics = 1e-6;           // N, N m per unit of (1 + force scale): products of values
                                    // written to 17 digits round off at ~1e-13
  double fd_floor = 1e-6;           // motion: central differences of poses, absolute floor
  double fd_safety = 4.0;           // motion: times the truncation estimate h^2/6 |x'''|,
                                    // h^2/12 |x''''| (x''', x'''' from differences of the
                                    // closure's exact x_O'')
  double limit = 1e-9;              // rad, N m: joint and torque limit margins >= -limit
  double clearance = 1e-9;          // m: clearance >= -clearance (a finger touching at an event)
  double mu_T = 1e-6;               // relative to max(mu_T, 1e-6): the measure's SVD is accurate
                                    // to ~eps / mu_T relative (core/measure.hpp)
  double angle = 1e-9;              // rad: poses on the motion path, event angles (deg: * 180/pi)
  double joint_step = 0.05;         // rad: joint_motion residual. The rule is exact for cubics;
                                    // a planned transit's jerk steps leave ~1e-5 rad at 100 Hz,
                                    // and a whole turn is 6.28 rad
};

struct VerifyOptions {
  VerifyTolerances tol;
  int max_listed = 20;  // violations kept per check (the rest are counted)
};

struct Violation {
  std::string check;
  int sample = -1;  // -1: a plan-level check (phase / event index is in the message)
  double t = 0.0;
  double value = 0.0;  // residual (> tolerance) or margin (< -tolerance)
  std::string message;
};

struct CheckResult {
  std::string name;
  std::string description;
  std::string unit;
  bool margin = false;       // value is a margin (worst = smallest) rather than a residual
  double tolerance = 0.0;    // absolute part of the tolerance
  long evaluated = 0;        // values checked
  long violations = 0;
  std::optional<double> worst;  // largest residual / smallest margin
  int worst_sample = -1;
  double worst_t = 0.0;
  std::vector<Violation> listed;  // first max_listed violations
};

struct VerifyReport {
  int samples = 0;
  int phases = 0;
  int events = 0;
  std::vector<CheckResult> checks;
  long violations() const;
  bool ok() const { return violations() == 0; }
};

// Verifies `plan` against `task`, which stands for the plan's embedded task: plan.task is not
// read (a caller that already holds the parsed task, e.g. the planner that wrote the plan, skips
// the parse; one that verifies against another task gets the violations that task implies).
// The caller guarantees:
//   - the plan passed io::validate_plan (strict structure: sizes per joint_names, finite numbers,
//     phases and events in time order, windows that do not overlap);
//   - the task is a valid task (io::read_manipulation_task's checks: shapes, hands, limits,
//     phases, motion).
// Checked here, besides every check listed at the top of this header: plan.dimension must be the
// task's (else std::invalid_argument, nothing checked), and the plan's joint_names must be the
// task's hand's ("<finger>/q<i>", `schedule`); when their count differs (another hand), that
// violation is the only entry and nothing else is checked. Phase fingers, event fingers and
// contact forces that name no finger of the hand, weights and phase counts that differ from the
// task's are violations, never errors. Throws std::invalid_argument, as the Plan-only version,
// when the model rejects the geometry (e.g. coordinates beyond what the collision checker handles,
// core/collision.hpp). The report is the one the Plan-only version gives when `task` is the
// parse of plan.task.
VerifyReport verify_plan(const ManipulationTask& task, const Plan& plan, const VerifyOptions& options = {});

// Verifies a plan that passed io::validate_plan (strict structure) against its embedded task:
// parses plan.task's manipulation task (io::parse_manipulation_task_at; of its planner block only
// that it is an object, since the planner's settings do not change what a valid plan is) and
// calls the version above. Throws io::InputError (path prefixed "task") when the embedded task is
// not a valid task.
VerifyReport verify_plan(const Plan& plan, const VerifyOptions& options = {});

// Machine-readable report: {ok, samples, phases, events, violations, checks: [...]} (finite
// numbers only).
nlohmann::json report_to_json(const VerifyReport& report);

// Human-readable summary: one line per check, then each listed violation, then a verdict.
std::string format_report(const VerifyReport& report);

}  // namespace regrasp
