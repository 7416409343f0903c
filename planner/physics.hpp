// Physics replay of a plan in MuJoCo (`regrasp replay PLAN.json --physics`): an independent
// check that the plan's joint torques, applied to a simulated hand whose fingertips touch the
// object through soft frictional contacts, carry the object along the planned motion.
//
// Nothing of the plan's own model is reused beyond the embedded task (io::parse_task; or a Task
// in memory given with the plan, "A plan and its task" below): the hand and the object are rebuilt
// as an MJCF model and MuJoCo integrates them.
//
// The model (build_mjcf; planar plans only, the plane is x-y, MuJoCo's gravity is the task's
// [gx, gy, 0]):
//   object  one body at its mass centre on slide-x, slide-y and hinge-z joints (qpos = the plan's
//           [x, y, phi]), explicit <inertial> with the task's mass and inertia (diaginertia
//           I I I: only the z entry acts in the plane). Collision shape: box and polygon ->
//           extruded convex mesh, circle -> sphere (identical to a cylinder in the plane), each
//           inset by the fingertip radius (below), so that a fingertip sphere centred on the
//           plan's contact point touches it with zero penetration.
//   fingers one body per link on a hinge-z joint, base at `base` rotated by `base_angle`, link
//           frame along x (MODEL.md: q1 from the base x axis, q2 relative to link 1), explicit
//           <inertial> at com * length with the link's mass and inertia (diaginertia I I I),
//           capsule links (visual only: they collide with nothing), a sphere fingertip of radius
//           rho centred on the fingertip point, one motor per joint (gear 1; ctrlrange = the
//           task's torque limits when it has them).
//   contacts only fingertip-object pairs ever touch: every geom has contype = conaffinity = 0
//           except the object (conaffinity 1) and the fingertip of a finger that holds the object
//           in the current phase (contype 1, switched at the plan's events); fingertips never
//           touch each other, links never touch anything. Elliptic friction cones, condim 3,
//           the task's friction coefficient on both geoms, solref / solimp / impratio below.
//
// The run (simulate_plan): the state starts at the first sample (object velocity from the
// first three sample poses), then every step applies the controller's torques (clamped to torque
// limits; the object controller below is the default), with joint-pd
//   tau = tau_ff(t) + Kp (q_plan(t) - q) + Kd (qd_plan(t) - qd)
// with q_plan, qd_plan a cubic Hermite interpolation of the samples' q, qd and tau_ff the samples'
// tau, linear in time between two samples of the same phase; between two samples on either side
// of an instantaneous event each side keeps the torque of its own sample, because every holding
// finger's force jumps when the grasp changes (so a regrasping finger does not push before it
// holds, nor a releasing one let go early). An event with a handover window (t_contact,
// t_release) is executed as an interval: the regrasping fingertip's contact becomes active at
// t_contact, the releasing one's inactive at t_release, and the plan's torques, continuous
// there, are interpolated across it like inside a phase (planner/physics_handover.hpp); its
// holding periods start at t_contact and end at t_release. Kp = w^2 M_ii, Kd = 2 zeta w M_ii per joint, M_ii the joint's
// diagonal of the hand's inertia with every joint at zero (the stretched finger, configuration-
// independent, core/stiffness.hpp): every joint tracks like a critically damped oscillator of
// natural frequency w. w is the task's planner.servo_frequency when it names one (the servos the
// planner checked every grasp's stability against), else 20 rad/s (~3 Hz), and
// tracking_frequency overrides both. Why 20 by default: the feedforward is the plan's exact
// inverse dynamics, so the PD only corrects deviations (on the example plan the joints stay
// within ~3e-4 rad of the plan); a stiffer PD fights the contacts instead: a finite fingertip
// rolls by rho d_theta where the plan's point does not move, and the PD turns that mismatch into
// torques that grow with w. A grasp that squeezes hard is only stable under stiff servos
// (compression between contacts on either side of the mass centre is a negative rotational
// stiffness of about the squeeze times their distance from it, which MODEL.md's G leaves out):
// the baton twirl is planned for, and passes at, w = 40 rad/s (its earlier geometry, test fixture
// tests/data/tasks/baton_stiff_servos.json, needed 100: w dt = 0.05, inside the explicit
// integrator's stability limit; halving dt changes its final angle error by 0.06 deg).
//
// The object controller (PhysicsOptions::controller, planner/physics_controller.hpp has the
// derivation, the gains and the measurements behind them): for the fingers that hold the object
// and touch it, at the measured object pose x, velocity xd (MuJoCo's object qpos / qvel) and
// joint state q, qd, and for every other finger joint-pd as above (default 100 rad/s; a finger
// that holds nothing at t on the quintic Hermite of the samples' q, qd, qdd with its own inverse
// dynamics as tau_ff, planner/physics_internal.hpp free_finger_reference, unless
// ObjectControlOptions::free_computed_torque is false),
//   w_c   = Lambda w_o^2 (x_ref - x) + M_O 2 zeta w_o (xd_ref - xd)
//   f_d   = W# (w_plan + w_c) + s P R_d f_ref
//   tau_i = tau_ff,i - J_i(q_ref,i)^T f_ref,i + J_i(q_i)^T (f_d,i + k_f [s P R_d f_ref - P f_meas]_i)
//           + 2 zeta w_o M_i(q_i) (qd_ref,i - qd_i)
// with, from the export (`regrasp export`, core/io/FORMATS.md "Exports") and the task:
//   x_ref, xd_ref  object stream's pose and velocity, cubic Hermite between samples
//   q_ref, qd_ref, tau_ff  joint trajectory's positions, velocities (Hermite) and effort (linear)
//   f_ref,i   object stream's contact_forces (linear between samples, as tau_ff), force on the
//             object in U; w_plan = sum_i W_i(x_ref) f_ref,i with the holds' body-fixed points
//   holding   the contact schedule's holds between t_contact and t_release (k + 1 fingers in a
//             handover window); a finger is in the grasp while its fingertip touches (MuJoCo
//             contact; absent longer than 10 ms: back to joint-pd)
//   W, W#, P  MODEL.md's grasp matrix at the measured fingertips a_i = p_tip,i(q_i) - p_O, its
//             pseudo-inverse W^T (W W^T)^-1 and P = I - W# W (internal forces)
//   J_i, M_i  fingertip Jacobian and joint-space inertia of finger i (core/kinematics.hpp)
//   Lambda    M_O + sum_i W_i J_i^-T M_i J_i^-1 W_i^T = (Lambda_O J^T W#)^-1 with MODEL.md's
//             Lambda_O: the object-space inertia through the grasp, so the loop is a critically
//             damped oscillator of natural frequency w_o (default 50 rad/s) in every direction
//   R_d       rotation by phi - phi_ref; f_meas the fingertips' measured contact forces
//             (mj_contactForce of the previous step), k_f = 0.25
//   s         the squeeze guard, in [1, 3]: raises the internal force where W# w_c would take a
//             contact closer to its friction cone than the plan's force is (the object stream's
//             normals, the task's mu).
// Why it holds what joint-pd cannot: joint-pd's fixed torques keep the squeeze's forces fixed in
// U while the contacts turn, a negative rotational stiffness (core/stiffness.hpp) that only stiff
// servos overcome. On the baton's earlier geometry (tests/data/tasks/baton_stiff_servos.json,
// planned for 100 rad/s) the last grasp (t > 2.2 s: both contacts on one end, 330-400 N) has
// core/stiffness's H (smallest eigenvalue, sampled every 0.2 s) from -7 to -58 N/m at 40 rad/s
// (+670 to +990 at 100): the grasp diverges statically under 40 rad/s joint servos (the replay
// ends 119 mm, 13.2 deg off, the error doubling every ~0.15 s from t = 2.2 s), and no way of
// applying joint PD repairs that: forces re-applied at the measured joint angles (J(q)^T f
// instead of fixed torques) still leave +23 to -48 N/m, gains w^2 M_H(q) with the full current
// inertia +10 to +40 N/m (the replay then ends 40 mm, 5.2 deg off). It needs another plan, and
// that geometry has none for 40 rad/s servos. The shipped baton's geometry (tasks/baton_twirl.json)
// was chosen for them: planned with planner.servo_frequency 40, it passes under 40 rad/s joint PD
// (and 30, not 20). The object controller turns the plan's internal force with the object and
// maps it through the measured J, so the squeeze exerts no wrench whatever the pose error, and
// passes the shipped baton with its free fingers at 20 rad/s (tests/planner/test_physics.cpp), and
// the earlier geometry at 40 rad/s, as at 100.
//
// Reported (PhysicsReport): object pose error against the plan (max over the run, final at the
// last sample), per holding period the fingertip's slip (tangential displacement of the fingertip
// sphere's centre in the object frame since the period started), contact losses (holding fingertip without
// a MuJoCo contact for longer than contact_loss_time), the contact force against the plan's,
// applied minus feedforward torque (peak, RMS), MuJoCo's warnings. The check fails (ok() false)
// when the final pose is farther from the plan's than the tolerance, a slip exceeds its threshold,
// a contact is lost, MuJoCo warns about the integration (inertia, bad qpos / qvel / qacc / ctrl,
// full contact or constraint buffers), or the run stops early.
//
// Perturbed worlds (PhysicsOptions::perturbation, below): friction, object mass and inertia
// scaled, contacts placed off the planned points, the start pose off, noise on the joint
// torques; planner/physics_trials.hpp draws them for Monte Carlo trials. The default is the
// nominal world.
#pragma once

#include "planner/task.hpp"
#include "core/model.hpp"
#include "core/plan.hpp"
#include "planner/physics_controller.hpp"

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace regrasp::planner {

// The plan cannot be simulated (spatial plan, invalid geometry, MuJoCo refused the model).
struct PhysicsError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline constexpr double kDefaultTrackingFrequency = 20.0;  // rad/s

// One perturbed world for a replay (the Monte Carlo trials of planner/physics_trials.hpp draw one
// per trial). Every field is a signed fraction, the realised draw rather than a range; the default
// (all zero) is the nominal world, and a replay with it is the plain replay bit for bit (every
// scale below is 1 + 0 exactly, and the remaining terms are skipped). L is the object length.
//   friction, mass, inertia  the object's friction coefficient (on the object and fingertip
//                    geoms alike), mass and planar inertia are multiplied by (1 + value) in the
//                    MJCF (build_mjcf); the plan's own view (cone margins) keeps the task's.
//   contact_offset   per holding period (PhysicsReport::contacts order; missing entries are 0):
//                    the fingertip touches the object value * L along the surface from the planned
//                    point (counter-clockwise tangent positive). Modelled as a calibration error
//                    of the fingertip: while the period holds, the finger's tip sphere sits
//                    value * L from the fingertip point along the object's surface tangent at the
//                    planned contact, expressed in the last link's frame at the planned
//                    configuration of the period's first sample (so at the planned pose the sphere
//                    touches the flat face value * L away, with no normal offset). The joints
//                    follow the plan unchanged; the site "<finger>/tip" stays on the modelled
//                    fingertip point. Slips are measured at the sphere's centre, the point that
//                    touches: measured at the site, the link's rotation relative to the object
//                    (up to ~3 rad over a long holding period) turned the offset into a
//                    displacement of up to 2 value L sin(rotation / 2), counted as slip.
//   start            the object's start pose: x and y offsets in fractions of L, and an angle in
//                    radians; the start velocity is the plan's. The hand has grasped the object
//                    where it found it: each finger that holds from the start has its fingertip
//                    moved with its planned body point (closed-form IK on its own elbow branch;
//                    joint velocities the plan's), so the error is one of the object's pose that
//                    the controller must remove, not a gap. A target out of reach keeps the
//                    plan's joint angles; a fingertip that holds from the start and has not
//                    touched yet (that case, or a contact offset) has PhysicsOptions::start_grace
//                    to reach the object; after that, or once it has touched, an absence longer
//                    than contact_loss_time is a contact loss. (With the hand at the plan's
//                    angles instead, an object that starts lower than a grasp that pinches it
//                    from above, a wedge held by friction, starts out of both contacts and falls:
//                    17 of 100 trials of a triangle pinched on its two upper faces.)
//   torque_noise     zero-mean noise on every joint's applied torque, uniform within +-value times
//                    the joint's torque scale (the RMS over the samples of the plan's torque of
//                    that joint: its peak is a fast transit's and many times what it applies
//                    while holding), held over each sample interval of the plan (the plan's control
//                    rate) and redrawn for the next one from torque_noise_seed (a counter-based
//                    hash of the seed, the interval and the joint: no sequential state). It is
//                    added to whatever the controller commands, before the torque limit; the
//                    report's torque-minus-feedforward figures are the controller's alone.
struct PhysicsPerturbation {
  double friction = 0.0;
  double mass = 0.0;
  double inertia = 0.0;
  std::vector<double> contact_offset;
  Eigen::Vector3d start = Eigen::Vector3d::Zero();  // [dx / L, dy / L, dphi (rad)]
  double torque_noise = 0.0;
  std::uint64_t torque_noise_seed = 0;

  bool none() const;
};

struct PhysicsOptions {
  // Integration. 0.5 ms: the contact time constant (below) spans 8 steps, well above MuJoCo's
  // minimum of 2, and one sample interval of a 100 Hz plan spans 20 steps; halving it changes the
  // reported figures by a small fraction of the tolerances (tests/planner/test_physics.cpp).
  double timestep = 5e-4;  // s

  // Joint tracking (PD about the planned path, on top of the plan's feedforward torque).
  // w in rad/s; 0: with joint-pd the task's planner.servo_frequency (the servos the plan was
  // checked against), or kDefaultTrackingFrequency when the task names none; with the object
  // controller (which drives only the fingers out of the grasp with it)
  // object_control.free_frequency.
  double tracking_frequency = 0.0;
  double tracking_damping = 1.0;     // zeta

  // Which controller drives the hand (planner/physics_controller.hpp): the object-level one, or
  // joint PD for every joint (the fingers that do not hold always track with joint PD).
  PhysicsController controller = PhysicsController::Object;
  ObjectControlOptions object_control;

  // Contact softness (MuJoCo solref = (timeconst, dampratio), solimp = (dmin, dmax, width)).
  // timeconst 4 ms, critically damped: a contact settles within ~10 ms, and the penetration that
  // carries the plan's forces stays in the tens of micrometres. solimp (0.95, 0.99, width): the
  // constraint is 95 % hard at first touch and 99 % once penetrated by `width` (a fraction of the
  // object length below). impratio 10 makes the friction dimensions ten times harder than the
  // normal one, which keeps the creep of a sticking contact (friction in MuJoCo is a stiff
  // damper, not a spring) small: on the example plan the slips are 0.4-0.8 mm, about the rolling
  // bound, against 0.3-1.4 mm with impratio 1.
  double contact_timeconst = 0.004;  // s
  double contact_dampratio = 1.0;
  double solimp_dmin = 0.95;
  double solimp_dmax = 0.99;
  double solimp_width = 1e-3;  // fraction of the object length
  double impratio = 10.0;

  // Fingertip sphere radius, as a fraction of the object length: small, because a ball of radius
  // rho that turns by d_theta relative to the object rolls (or slips) by rho d_theta, an effect the
  // plan's point fingertips do not have (on the example plan the object's final error is
  // proportional to rho: 0.62 / 1.19 / 2.32 / 9.29 mm at rho = 0.05 / 0.1 / 0.2 / 0.8 % of L).
  // Reported per contact as rolling_bound. 0.1 %: the rolling costs about 5 % of the position
  // tolerance, and the holding penetration (tens of micrometres) stays a small fraction of the
  // ball, so contact normals come from the ball's surface rather than from a deep-penetration
  // estimate.
  double tip_radius = 1e-3;

  // Judging. The object length L is the largest dimension of the object's shape (box: max(w, h);
  // polygon: the larger side of its bounding box; circle: the diameter).
  double angle_tolerance_deg = 2.0;  // final angle error
  double position_tolerance = 0.02;  // final position error, fraction of L
  // Slip threshold, fraction of L. Soft contacts creep, so zero is no threshold; half the
  // position tolerance: a slip s at one contact displaces the object by up to s.
  double slip_tolerance = 0.01;
  // A holding fingertip without a MuJoCo contact for longer than this counts as a contact loss
  // (a few contact time constants: a regrasping fingertip arrives with zero penetration and
  // needs a few steps to build it up).
  double contact_loss_time = 0.01;  // s
  // A fingertip that holds from the plan's start may take this long to first touch the object (a
  // perturbed start pose opens a gap there; a real hand closes on the object before it moves it).
  double start_grace = 0.05;  // s

  // The world's deviations from the plan's model (default: none, the nominal world).
  PhysicsPerturbation perturbation;
};

// One period during which a finger holds the object at one body-fixed point (consecutive phases
// that keep the finger and its contact are one period).
struct PhysicsContact {
  std::string finger;
  double t_start = 0.0, t_end = 0.0;
  Eigen::Vector2d contact = Eigen::Vector2d::Zero();  // planned body-fixed point (O frame)
  double max_slip = 0.0;     // m: max |tangential displacement| of the fingertip in O since t_start
  double final_slip = 0.0;   // m: the same at t_end (signed, along the CCW tangent)
  double max_offset = 0.0;   // m: max |tangential distance| of the fingertip from `contact`
  // m: deepest MuJoCo contact, i.e. how far the fingertip's centre gets below the object's surface
  // (the plan puts it on the surface). Holding contacts penetrate by tens of micrometres; a
  // fingertip that regrasps where the object's pose error has moved the surface towards it
  // arrives deeper, and the contact then pushes the object out (as a real fingertip would have,
  // on touching it earlier).
  double max_penetration = 0.0;
  double max_penetration_t = 0.0;
  // m: where MuJoCo's contact first touched, along the CCW tangent from `contact` in O (0 when it
  // never touched): the rolling of a ball of radius rho and the placement error of a perturbed
  // fingertip (PhysicsPerturbation::contact_offset) show here.
  double touch_offset = 0.0;
  double rolling_bound = 0.0;     // m: rho * max |rotation of the last link relative to the object|
  int losses = 0;                 // absences longer than contact_loss_time
  double longest_absence = 0.0;   // s: longest run of steps without a MuJoCo contact
  double first_loss_t = -1.0;     // s: time the first loss began (-1: none)
  // N: RMS |f_MuJoCo - f_plan| at the sample times of the period, from 2.5 contact time
  // constants after its start (a contact starts with zero penetration and builds its force)
  double force_rms_error = 0.0;
  double force_max_error = 0.0;   // N
  double plan_force_rms = 0.0;    // N: RMS |f_plan| at those samples (scale for the two above)
  // The plan's own view of the period, next to the measured slip: the smallest cone margin of its
  // contact forces (N, MODEL.md's m_k against the plan's normals and the task's friction) and the
  // largest force (N), over the samples of the period. A small margin on a large force is what
  // slips: MuJoCo's forces differ from the plan's by the force error above.
  double plan_min_margin = 0.0;
  double plan_max_force = 0.0;
  int force_samples = 0;
  bool slip_ok = true;
  bool contact_ok = true;   // no loss
};

struct PhysicsWarning {
  std::string name;  // MuJoCo's mjtWarning, e.g. "BADQACC"
  int count = 0;
  bool fatal = false;
};

// The state at one plan sample time (the step nearest to it).
struct PhysicsTraceSample {
  double t = 0.0;
  Eigen::Vector3d pose = Eigen::Vector3d::Zero();       // simulated [x, y, phi]
  Eigen::Vector3d plan_pose = Eigen::Vector3d::Zero();  // planned
  // Per finger in hand order: MuJoCo's contact force on the object (zero when not touching) and
  // the plan's (zero when not holding).
  std::vector<Eigen::Vector2d> force, plan_force;
};

struct PhysicsReport {
  std::string mujoco_version;
  double timestep = 0.0;
  long steps = 0;
  double duration = 0.0;       // s of simulated time (the plan's span)
  double wall_seconds = 0.0;   // model construction and simulation
  double object_length = 0.0;  // m: L
  double tip_radius = 0.0;     // m: rho
  double position_tolerance = 0.0;  // m
  double angle_tolerance = 0.0;     // rad
  double slip_tolerance = 0.0;      // m
  double contact_loss_time = 0.0;   // s
  std::vector<std::string> joint_names;
  std::string controller;           // controller_name(): "joint-pd" or "object"
  ObjectControlReport object_control;  // the object controller's gains and figures (object only)
  double tracking_frequency = 0.0;  // rad/s
  Eigen::VectorXd kp, kd;  // N m / rad, N m s / rad, joint_names order
  double max_tracking_error = 0.0;  // rad: max |q - q_plan| over joints and steps
  int max_tracking_error_joint = -1;
  double max_tracking_error_t = 0.0;

  // Object pose error against the plan (position: |p - p_plan|, angle: |phi - phi_plan|).
  double final_position_error = 0.0, final_angle_error = 0.0;
  double max_position_error = 0.0, max_angle_error = 0.0;
  double max_position_error_t = 0.0, max_angle_error_t = 0.0;
  Eigen::Vector3d final_pose = Eigen::Vector3d::Zero();       // simulated [x, y, phi]
  Eigen::Vector3d final_plan_pose = Eigen::Vector3d::Zero();  // planned

  std::vector<PhysicsContact> contacts;

  // Applied torque minus the plan's feedforward (per joint and over all joints and steps).
  Eigen::VectorXd torque_peak, torque_rms;
  double torque_peak_all = 0.0, torque_rms_all = 0.0;
  int torque_peak_joint = -1;
  double torque_peak_t = 0.0;
  long saturated_steps = 0;  // steps with at least one joint at its torque limit

  std::vector<PhysicsTraceSample> trace;  // one per plan sample reached

  std::vector<PhysicsWarning> warnings;  // only those that occurred
  std::string stopped;                   // why the run ended early (empty: it did not)
  std::vector<std::string> failures;     // one line per failed criterion

  bool ok() const { return failures.empty(); }
};

// A plan and its task. Each call below comes twice: with the plan alone, it parses the plan's
// embedded task (plan.task, io::parse_task; io::InputError with the path prefixed "task" when it
// is not a valid task) and calls the second form, which takes the Task in memory and does not
// read plan.task at all (so a caller that replays one plan many times parses its task once, as
// planner/physics_trials.hpp does). The caller of the Task form guarantees that the plan was
// planned for that task: its samples, phases and events are a motion of the task's hand and
// object, and it is otherwise well-formed as a read plan file is (core/plan.hpp: e.g. a contact
// per finger in every phase). Checked, PhysicsError otherwise (the first failure):
//   planar      the plan and the task are ("physics replay supports planar plans only");
//   the hand    the plan's joint_names are the task's fingers' "<finger>/q1" and "<finger>/q2",
//               each once, in any order: a finger of the task without its joints in the plan is
//               "physics: the plan has no joint f3/q1", a plan joint of no finger of the task
//               "physics: plan joint f4/q1 is not in the task's hand" (a plan of another hand,
//               with more or fewer fingers or other names, fails one of the two);
//   samples     every sample has q, qd and tau for every joint;
//   fingers     the phases, the samples' contact forces and the events name only the task's
//               fingers ("physics: unknown finger f9 in phases").
// Not checked: that the motion is the task's; a plan of the same hand replays against the given
// task's object, friction and gravity (how the tests vary a plan's world).

// The MJCF document of the hand and object (planar plans; throws PhysicsError otherwise).
std::string build_mjcf(const Plan& plan, const PhysicsOptions& options = {});
std::string build_mjcf(const Task& task, const Plan& plan, const PhysicsOptions& options = {});

// Simulates the plan (see the file comment). Throws as build_mjcf.
PhysicsReport simulate_plan(const Plan& plan, const PhysicsOptions& options = {});
PhysicsReport simulate_plan(const Task& task, const Plan& plan, const PhysicsOptions& options = {});

// MuJoCo's view of the model at sample k's state (q, qd of the hand; the object at the sample's
// pose, at rest), for cross-checks against the task's model: the joint-space inertia of the hand
// and its bias forces (gravity + Coriolis, eq. 2's h_H + g_H), both in joint_names order, and the
// fingertip points (one row per finger in hand order).
struct PhysicsModelTerms {
  Eigen::MatrixXd M;         // joints x joints
  Eigen::VectorXd bias;      // joints
  Eigen::MatrixXd tips;      // fingers x 2
  double object_mass = 0.0;  // MuJoCo's body mass and z inertia of the object
  double object_inertia = 0.0;
};
PhysicsModelTerms model_terms(const Plan& plan, int sample, const PhysicsOptions& options = {});
PhysicsModelTerms model_terms(const Task& task, const Plan& plan, int sample, const PhysicsOptions& options = {});

// {ok, failures, mujoco, timestep, ..., pose_error, contacts, torque, warnings} (finite numbers).
nlohmann::json physics_report_to_json(const PhysicsReport& report);

// A few lines: model and run, pose error, one line per contact period, torques, warnings, verdict.
std::string format_physics_report(const PhysicsReport& report);

}  // namespace regrasp::planner
