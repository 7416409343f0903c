// Controllers of the physics replay (planner/physics.hpp, `regrasp replay PLAN --physics
// --controller joint-pd|object`), and the object-level controller's math.
//
// joint-pd (the baseline): every joint tracks the plan,
//   tau = tau_ff + Kp (q_ref - q) + Kd (qd_ref - qd),   Kp = w^2 M_ii, Kd = 2 zeta w M_ii
// (physics.hpp: M_ii the joint's diagonal of the hand's inertia with every joint at zero).
//
// object (the default): the loop is closed on the object's measured pose x = [x, y, phi] and
// velocity xd (MuJoCo's object qpos / qvel), through the fingers that hold it. Everything it
// uses is in the exported plan (`regrasp export`, core/io/FORMATS.md "Exports") and the task:
//   x_ref, xd_ref   the plan's object pose (samples[].pose) and velocity, a cubic Hermite between
//                   samples with the sample velocities v_k of plan_object_velocities (central
//                   differences, one-sided second order at the ends); exported as `velocity`
//   q_ref, qd_ref   the plan's joint path (cubic Hermite of samples[].q, qd, as for joint-pd)
//   tau_ff          the plan's joint torques (samples[].tau), linear between samples
//   f_ref,i         the plan's contact force of finger i on the object (samples[].contact_forces,
//                   in U), linear between samples like tau_ff; inside a handover window both the
//                   regrasping and the releasing finger have one (k + 1 contacts)
//   holding set     the fingers that hold at t (the phase's, plus the window's regrasping finger
//                   from t_contact and releasing finger until t_release: the holds' t_contact /
//                   t_release of the contact schedule); a finger of the set is "in the grasp"
//                   below while its fingertip touches the object (a MuJoCo contact: a
//                   regrasping fingertip arrives with zero penetration and joins when it
//                   touches), and leaves it when the contact has been absent for longer than
//                   ObjectControlOptions::absence (a contact that bounces for a step or two
//                   stays in; a lost one returns to joint-pd about its planned path, which
//                   leads it back to the surface, instead of pushing into the void).
// With, for the k fingers in the grasp (i = 1..k) at the measured state:
//   a_i       = p_tip,i(q_i) - p_O: the measured fingertip (forward kinematics) from the object's
//               mass centre
//   W         = [W_1 ... W_k], W_i = [[1, 0], [0, 1], [-a_i,y, a_i,x]] (MODEL.md's grasp matrix:
//               the wrench about the mass centre of a force at a_i)
//   D         = diag(d_i I2), d_i = max(n_i . f_ref,i, 0) + share_floor * mean_j max(n_j . f_ref,j, 0)
//               (n_i the plan's inward normal; D = I when a normal is unknown or share_floor = 0)
//   W#        = D W^T (W D W^T)^-1, P = I - W# W: the load-weighted pseudo-inverse (the forces of
//               least sum_i |f_i|^2 / d_i that exert a wrench) and the projector onto the internal
//               forces along it (W P = 0; with D = I, MODEL.md's E E^T)
//   J_i, M_i  = fingertip Jacobian and joint-space inertia of finger i at q_i (core/kinematics.hpp)
//   Lambda    = M_O + sum_i W_i J_i^-T M_i J_i^-1 W_i^T: the object-space inertia seen through
//               the grasp (object plus the fingers moving with it; equal to (Lambda_O J^T W#)^-1
//               with MODEL.md's Lambda_O, tests/planner/test_physics_controller.cpp), M_O =
//               diag(m, m, I)
//   e = x_ref - x, e_dot = xd_ref - xd
//   w_plan    = sum_i W_i(x_ref) f_ref,i: the plan's wrench on the object (M_O xdd + g_O, eq. 3),
//               every holding finger's force at its planned point R(phi_ref) r_i
//   R_d       = rotation by phi - phi_ref: the plan's forces carried with the object
// the controller commands
//   w_c   = Lambda w_o^2 e + M_O 2 zeta w_o e_dot                  corrective wrench
//   f_d   = W# (w_plan + w_c) + s P R_d f_ref                      desired contact forces
//   tau_i = [tau_ff,i - J_i(q_ref,i)^T f_ref,i]                    the plan's finger dynamics
//         + J_i^T f_d,i                                            the forces, at the measured q
//         + k_f J_i^T [s P R_d f_ref - P f_meas]_i                 internal-force regulation
//         + 2 zeta w_o M_i (qd_ref,i - qd_i)                       joint-space damping
// and every other finger (in transit, parked, or holding but not yet touching) keeps joint-pd.
// Load shares: W# w is what each contact adds for a wrench w. With equal shares (D = I) a finger
// that the plan is unloading in a handover window (f_ref,i -> 0) takes as large a part of the
// corrective wrench as the fingers that carry the object, which can ask it to pull (a negative
// normal force): its fingertip then chatters on the surface and knocks the others' contacts. With
// D the shares follow the plan's normal forces, so the controller unloads a contact when the plan
// does, and at the plan's state f_d = f_ref whatever D is (W# W f_ref + P f_ref = f_ref).
// share_floor (default 0.1) keeps every contact of the grasp in W D W^T.
// Guarded approach: a finger of the holding set that does not touch the object (a regrasping
// fingertip before its first contact, or one whose contact was lost) tracks its planned path moved
// by s_j n along the plan's inward normal n (turned by R_d), s_j growing at seek_speed (default
// 0.05 m/s) up to seek_limit (0.01 m) while it does not touch and held while it does (reset when
// the finger leaves the holding set); the joint-PD reference becomes q_ref + J(q_ref)^-1 s_j n,
// qd_ref + J(q_ref)^-1 s_j' n. The plan brings a regrasping fingertip to the surface with zero
// penetration and relies on its force ramp to press it on, so any error that opens a gap (a
// fingertip calibration error turned by the finger's rotation relative to the object, a pose
// error) would otherwise leave it short of the surface until the ramp has grown past the servo's
// stiffness times the gap.
// Measured with the Monte Carlo trials (planner/physics_trials.hpp, default SPEC: friction 0.2,
// mass 0.15, inertia 0.2, contact 0.005, start 0.002, torque noise 0.02) on the baton's earlier
// geometry (tests/data/tasks/baton_stiff_servos.json, 200 trials; the shipped baton passes 200 with
// either turned off) and the nine suite plans that plan (100 each): with both, the baton passes 200
// and every suite plan at least 96; without the guarded approach 186, and six suite plans fall
// below 90 % (the lowest 22 %: fingertips that touch late); without the load shares (share_floor 0)
// 200, and pentagon_handover_ccw_150_arc4 falls to 67 % (its releasing fingertips chatter under
// their equal share of the correction). seek_speed 0.02 / 0.05 / 0.1 m/s: the lowest suite rate
// 88 % (box_movable_switch_ccw_180) / 96 % / 94 % (pentagon_handover), the baton 200 at each.
// s >= 1 is the squeeze guard: the corrective wrench W# w_c can take a contact's force towards
// the edge of its friction cone (the plans keep margins of a few newtons on hundreds); then the
// internal force is raised by the smallest s in [1, max_squeeze] that gives every contact back
// the cone margin (core/contact.hpp's m_k, the task's mu, the plan's normal samples[].
// contact_forces[].normal turned by R_d) of its planned force, t_i = max(m_k(R_d f_ref,i), 0):
// g(s) = min_i (m_k(f_d,i(s)) - t_i) is concave in s, so bisection finds it, and where no s
// reaches it the maximiser of g (ternary search). s = 1 when no contact loses margin, in
// particular at the plan's own state.
// The damping is split where the masses are: M_O 2 zeta w_o on the object, each finger's own
// inertia on its joints; while the fingertips stick the joint velocity error is J_i^-1 W_i^T
// e_dot, so the two add up to Lambda 2 zeta w_o on the object, and the linearised object loop is
// Lambda e'' + 2 zeta w_o Lambda e' + w_o^2 Lambda e = 0: a critically damped oscillator of
// natural frequency w_o in every direction of x, whatever the grasp's inertia.
//
// Why the forces are applied this way: joint-pd holds the plan's joint torques fixed, so the
// contact forces keep their directions in U while the contact points turn with the object; a
// squeeze (forces towards the mass centre) then makes the negative rotational stiffness
// sum_i a_i . f_i of core/stiffness.hpp. Here the internal part of the plan's forces turns with
// the object (P R_d f_ref) and lies in null W at the measured grasp, so it exerts no wrench
// whatever the pose error, and the forces are mapped through J at the measured q (no finger
// geometric stiffness K(f) either): what is left is the loop's own stiffness Lambda w_o^2.
//
// Internal-force measurement: f_meas,i is MuJoCo's contact force of fingertip i on the object
// (mj_contactForce, summed over the fingertip's contacts) of the previous step, i.e. a fingertip
// force sensor with one step of delay. Measured rather than estimated because a model-based
// estimate (J^-T (tau - M qdd - h - g)) needs the joint accelerations, and because a measured
// force also sees what the model leaves out (the fingertip's rolling, the contacts' softness).
// Only the internal part is fed back: the manipulating part is set by the pose loop.
//
// Gains (defaults, ObjectControlOptions): w_o = 50 rad/s, zeta = 1, k_f = 0.25, max_squeeze 3;
// fingers out of the grasp on joint-pd at 100 rad/s. w_o must keep w_o^2 Lambda well above the
// squeeze's stiffness that the grasp still sees (on the baton's earlier geometry the largest
// |sum a_i . f_i| is ~130 N m / rad against Lambda_phi ~ 1.5-3.5 kg m^2, i.e. w_o above ~9 rad/s)
// and well below the contacts' own bandwidth (1 / timeconst = 250 rad/s). Measured on the seven
// plans that planned then (the baton's earlier geometry and tasks/suite/: box_cw_signed_180,
// box_heavy_ccw_120, box_movable_switch_ccw_180, irregular_polygon_ccw_120_asym4,
// pentagon_handover_ccw_150_arc4, square_grasp3_cw_signed_120_ring4), each replayed as planned and
// in three worlds that differ from the plan's (the embedded task's object mass x 0.7 and x 1.1,
// friction x 0.85; the plan's torques and forces are the nominal ones), the number of plans passing
// the check out of 7:
//                           nominal  mass x0.7  mass x1.1  mu x0.85
//   w_o = 10 rad/s             7         1          5          4
//         20                   7         5          6          4
//         30                   7         6          6          4
//         50 (default)         7         7          6          4
//         80                   7         7          7          5
//         200                  7         7          7          6
//   k_f = 0 / 0.5 / 1 / 2    7/7/4/0   7/7/7/0    7/6/5/0    4/4/4/0   (w_o = 50)
//   max_squeeze = 1 (off)      7         7          4          2
//                 2 / 5        7 / 7     7 / 7      7 / 6      4 / 4
//   joint-pd                   2         1          1          0
// (the baton's nominal final error: 0.44 mm / 0.048 deg at 10, 0.049 mm / 0.0059 deg at 30,
// 0.019 mm / 0.0026 deg at 50: ~1 / w_o^2; the 6-or-7 differences in the mass x1.1 column are one
// plan, pentagon_handover, whose regrasping fingertip is absent 10.5 ms against the 10 ms loss
// criterion). 50 rad/s is the lowest tested frequency at which every plan passes nominally and
// with the lighter object, and a fifth of the contacts' bandwidth; the simulation shows no upper
// limit up to 200, but it has no sensor noise and only one step of delay. The plans that fail
// with less friction keep the object on its path (final errors under 0.2 mm) but slip more than
// the threshold at a contact the plan loads close to its cone. k_f: the measured feedback
// changes no pass count by more than that one marginal case and the contact-force errors by
// under 10 % at k_f <= 0.5 (the model-based internal force, s P R_d f_ref through the measured
// J, already carries the plan's); at k_f = 1 three nominal plans fail, at 2 all seven (one step of
// sensor delay against the 4 ms contact). 0.25 keeps it a factor 4 inside that limit. The squeeze
// guard is what the heavier and less frictional worlds need (4 and 2 plans pass without it).
// The fingers out of the grasp carry nothing but themselves, so their PD may be stiff: at 20
// rad/s (the joint-pd default) square_grasp3's regrasping fingertip lags its fast approach (0.8
// m/s) by 5.5 mm normal and 7 mm tangential at t_contact and counts as a 7.2 mm slip; at 40 or
// 100 rad/s the slip is under 0.8 mm. 100 rad/s (w dt = 0.05) is what the baton's earlier
// geometry's servos were planned for. Their reference is the quintic Hermite of the samples' q,
// qd, qdd with the finger's inverse dynamics as feedforward (computed torque; ObjectControlOptions::
// free_computed_torque): on random task 16 of tools/random_tasks (a disc, tests/data/tasks/
// disc_quick_approach.json), whose regrasping finger has a 30 ms approach, joint-pd's cubic
// reference with linear torques misses the approach's acceleration between the 100 Hz samples,
// the fingertip strikes the object and another finger loses its contact (4 of 20 trials pass),
// and the quintic one passes 20 of 20 (tests/planner/test_physics_free_reference.cpp). Fewer
// than two fingers in the grasp, or a singular J_i or W W^T, is no grasp: every finger then
// keeps joint-pd for that step.
#pragma once

#include "core/model.hpp"
#include "core/plan.hpp"

#include <Eigen/Core>

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace regrasp::planner {

enum class PhysicsController { JointPd, Object };

// "joint-pd", "object".
const char* controller_name(PhysicsController c);
// The controller of a name, nullopt for an unknown one.
std::optional<PhysicsController> parse_controller(const std::string& name);

inline constexpr double kDefaultObjectFrequency = 50.0;  // rad/s
inline constexpr double kDefaultForceGain = 0.25;
inline constexpr double kDefaultFreeFrequency = 100.0;  // rad/s

struct ObjectControlOptions {
  double frequency = kDefaultObjectFrequency;  // w_o, rad/s
  double damping = 1.0;                        // zeta
  double force_gain = kDefaultForceGain;       // k_f (dimensionless)
  // Joint PD of the fingers out of the grasp, unless PhysicsOptions::tracking_frequency is set
  // (see the file comment).
  double free_frequency = kDefaultFreeFrequency;  // rad/s
  // Their reference: true, the quintic Hermite of the samples' q, qd, qdd with the finger's
  // inverse dynamics as feedforward (computed torque, planner/physics_run.cpp
  // free_finger_reference); false, joint PD's (cubic Hermite of q, qd, tau linear between samples).
  bool free_computed_torque = true;
  // Squeeze guard: the largest factor by which the internal force may be raised to keep each
  // contact's cone margin at the plan's (1: never raised).
  double max_squeeze = 3.0;
  double absence = 0.01;  // s: a holding finger's contact absent this long leaves the grasp (the replay's contact_loss_time)
  // Guarded approach (see the file comment): a finger of the holding set that is not in the grasp
  // moves its joint-PD reference along the plan's inward normal at seek_speed, up to seek_limit
  // (0 speed: no seeking; the reference is then the plan's, as under joint-pd).
  // Load shares: the corrective wrench is shared among the contacts in proportion to the plan's
  // normal force plus this fraction of their mean (0: the plain pseudo-inverse).
  double share_floor = 0.1;
  double seek_speed = 0.05;  // m/s
  double seek_limit = 0.01;  // m
};

// Planar grasp matrix of forces at a_i (columns of `a`, relative to the mass centre, in U):
// 3 x 2k, block i = [[1, 0], [0, 1], [-a_i,y, a_i,x]].
Eigen::MatrixXd planar_grasp_matrix(const Eigen::Ref<const Eigen::Matrix2Xd>& a);

// Lambda = M_O + sum_i W_i J_i^-T M_i J_i^-1 W_i^T (J, M: 2x2 per finger, in the order of a).
Eigen::Matrix3d object_space_inertia(const Eigen::Matrix3d& M_O, const Eigen::Ref<const Eigen::Matrix2Xd>& a,
                                     const std::vector<Eigen::Matrix2d>& J, const std::vector<Eigen::Matrix2d>& M);

// The object controller's static stiffness at a grasp: the object pushed from x_ref to x, the
// holding fingertips sticking (each finger at the inverse kinematics of its body-fixed contact
// point, at rest), the controller's torques exert w_plan + w_c through J^T (the internal part
// P R_d f_ref turns with the object and exerts no wrench, the finger's geometric stiffness K(f)
// is absent since the forces are mapped through J at the measured q), so the restoring wrench
// is -K (x - x_ref) with K = w_o^2 Lambda at the grasp: symmetric, positive definite wherever the
// grasp's Jacobians are invertible, whatever the squeeze. This is core/stiffness.hpp's check
// (there under joint PD servos, whose fixed torques keep the squeeze's forces in U while the
// contacts turn, a negative rotational stiffness) expressed against the default controller: a
// grasp the planner accepts (reachable, J invertible) always passes it, so the planner checks
// the servo stability only for joint PD (planner.servo_frequency).
// Tested against central differences of the controller's own wrench
// (PhysicsControllerBaton.StiffnessIsLambdaTimesWSquaredWhereJointPdIsUnstable).
struct ObjectControlStiffness {
  bool evaluable = false;  // planar, every contact reachable, J_i invertible
  Eigen::Matrix3d K = Eigen::Matrix3d::Zero();  // d(-w) / dx at x_ref (x, y, phi)
  // Smallest eigenvalue of D K D, D = diag(1, 1, 1 / L) (N / m, as GraspStiffness's).
  double min_eigenvalue = 0.0;
};
ObjectControlStiffness object_control_stiffness(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                                                const ObjectControlOptions& options);

// The plan's object velocity at every sample: central differences of the poses, one-sided
// second-order differences at the first and last sample (planar: [xd, yd, phid]).
std::vector<Eigen::Vector3d> plan_object_velocities(const Plan& plan);

// One finger in the grasp at the current step (planar, 2 joints).
struct ObjectControlFinger {
  int finger = -1;  // index into Scene::fingers
  Eigen::Vector2d q, qd, q_ref, qd_ref, tau_ff;
  Eigen::Vector2d f_ref = Eigen::Vector2d::Zero();   // plan's force on the object, U
  Eigen::Vector2d f_meas = Eigen::Vector2d::Zero();  // measured force on the object, U
  // The plan's inward unit surface normal at the contact, U (zero: unknown, no squeeze guard).
  Eigen::Vector2d n_ref = Eigen::Vector2d::Zero();
};

struct ObjectControlInput {
  Eigen::Vector3d x, xd, x_ref, xd_ref;  // measured and planned object pose / velocity
  Eigen::Vector3d w_plan = Eigen::Vector3d::Zero();  // the plan's wrench on the object
  std::vector<ObjectControlFinger> fingers;          // the grasp
};

struct ObjectControlOutput {
  bool ok = false;  // false: no grasp (see the file comment); tau is then empty
  std::vector<Eigen::Vector2d> tau;           // per finger of the input, its two joint torques
  Eigen::Matrix3d Lambda = Eigen::Matrix3d::Zero();
  Eigen::Vector3d w_c = Eigen::Vector3d::Zero();
  Eigen::VectorXd f_d;                        // desired contact forces, 2k
  double squeeze = 1.0;                       // the squeeze guard's factor on P R_d f_ref
};

// What the report says about the object controller's run.
struct ObjectControlReport {
  ObjectControlOptions gains;
  long steps = 0;          // steps at which it commanded a grasp
  long no_grasp_steps = 0; // steps with a holding finger but no grasp (every finger on joint-pd)
  long squeezed_steps = 0; // steps at which the squeeze guard raised the internal force by > 1 %
  double max_squeeze = 1.0;
  // Range of the diagonal of Lambda over those steps (kg, kg, kg m^2) and the largest |w_c|
  // components (N, N, N m).
  Eigen::Vector3d lambda_min = Eigen::Vector3d::Zero(), lambda_max = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_wrench = Eigen::Vector3d::Zero();
};

// The object controller's torques of the fingers in the grasp (the file comment's equations).
ObjectControlOutput object_control(const Scene& scene, const ObjectControlOptions& options,
                                   const ObjectControlInput& input);

// The replay's per-step hook (physics_run.cpp): the plan's references at t and the measured state
// in, the torques of the fingers in the grasp out.
class ObjectControlHook {
 public:
  // finger_joints[j]: the plan joint indices (joint_names order) of finger j's q1 and q2.
  ObjectControlHook(const Plan& plan, const Scene& scene, const ObjectControlOptions& options,
                    std::vector<std::array<int, 2>> finger_joints);

  struct Step {
    int k = 0;         // interpolation interval [t_k, t_k+1]
    double dt = 0.0;   // s: the step
    double u = 0.0;    // (t - t_k) / (t_k+1 - t_k)
    bool ff_steps = false, ff_left = false;  // as the feedforward: each side keeps its sample
    Eigen::VectorXd q, qd, q_ref, qd_ref, tau_ff;  // joint_names order
    Eigen::Vector3d x, xd;                         // measured object pose, velocity
    std::vector<int> holding;                      // per finger: holds at t (the schedule)
    std::vector<int> touching;                     // per finger: its fingertip touches now
    std::vector<Eigen::Vector2d> points;           // per holding finger: body-fixed contact point
    std::vector<Eigen::Vector2d> f_meas;           // per finger: measured force on the object
  };
  // Overwrites `tau` (joint_names order) for the fingers in the grasp; false when there is none
  // (tau untouched). Also sets seek_dq / seek_dqd (below) for this step.
  bool apply(const Step& step, Eigen::VectorXd& tau);

  // The guarded approach's shift of the joint-PD reference (joint_names order; zero for every
  // joint but those of the fingers that seek): q_ref + seek_dq, qd_ref + seek_dqd.
  Eigen::VectorXd seek_dq, seek_dqd;

  ObjectControlReport report;

 private:
  const Plan& plan_;
  const Scene& scene_;
  ObjectControlOptions options_;
  std::vector<std::array<int, 2>> joints_;
  std::vector<Eigen::Vector3d> velocity_;                  // plan_object_velocities
  std::vector<std::vector<Eigen::Vector2d>> force_;        // [sample][finger] plan force
  std::vector<std::vector<Eigen::Vector2d>> normal_;       // [sample][finger] plan normal (0: none)
  std::vector<int> joined_;                                // per finger: in the grasp
  std::vector<double> absent_;                             // per finger: s without a contact
  std::vector<double> seek_;                               // per finger: the guarded approach's distance, m
  // Advances finger j's guarded approach by one step (n_ref: the plan's inward normal, dphi: the
  // measured minus the planned object angle) and writes its reference shift.
  void seek(const Step& s, int j, const Eigen::Vector2d& n_ref, double dphi);
};

}  // namespace regrasp::planner
