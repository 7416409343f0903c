// Internals of the plan verifier (core/verify.hpp), shared by its sources and not installed: the
// recorder the checks write to, the context they read (the task, the plan, the tolerances and the
// quantities derived from them once: resolved phases, sample angles, per-sample contacts, joint
// states, kinematics, the closure's x_O', x_O'', the fingertips' distances to the boundary and the
// clearance), and the checks themselves, one function each over that context. verify.cpp runs them as one table in the order of the report; the
// equations are those of core/MODEL.md as listed in core/verify.hpp.
//
//   verify.cpp           the recorder, the table, verify_plan, the report's JSON and text
//   verify_context.cpp   geometry helpers and the context: phases, angles, samples, closure
//   verify_schedule.cpp  time, schedule (with the hand's joints), event_mu_T, summary, continuity
//   verify_contacts.cpp  contact_set, fingertip, ik_branch, boundary, normal, friction_cone
//   verify_dynamics.cpp  closure, motion, object_dynamics, finger_dynamics, limits, collision, mu_T
#pragma once

#include "core/collision.hpp"
#include "core/kinematics.hpp"
#include "core/measure.hpp"
#include "core/model.hpp"
#include "core/shape.hpp"
#include "core/verify.hpp"

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace regrasp::verifier {

std::string num(double v);

// Rotation vector of R (log map), for spatial finite differences.
Vec3 log_rotation(const Mat3& R);

// Indices into VerifyReport::checks.
enum Check {
  kTime, kSchedule, kContactSet, kFingertip, kIkBranch, kBoundary, kNormal, kCone, kClosure,
  kMotion, kObjectDynamics, kFingerDynamics, kJointLimits, kTorqueLimits, kCollision, kMuT,
  kEventMuT, kSummary, kContinuity, kJointMotion, kCheckCount
};

class Recorder {
 public:
  Recorder(VerifyReport& report, int max_listed) : report_(report), max_listed_(max_listed) {}

  void add(Check c, const char* name, const char* description, const char* unit, bool margin,
           double tolerance);

  // A residual (violated when value > limit) or a margin (violated when value < -limit).
  void value(Check c, int sample, double t, double v, double limit, const std::string& what);

  // A discrete check that holds or not.
  void condition(Check c, int sample, double t, bool ok, const std::string& what);

 private:
  void violation(Check c, int sample, double t, double v, const std::string& message);

  VerifyReport& report_;
  int max_listed_;
};

Pose pose_of(const PlanPose& p, int dimension);

// Largest |v_i| over the first d entries (a loop: GCC warns on head(d) of fixed 3-vectors).
double max_abs(const FingerVec& v, int d);

Vec3 point3(const Eigen::VectorXd& v);

// Boundary geometry of the object, for either dimension.
struct ShapeView {
  int dimension = 2;
  std::unique_ptr<PlanarShape> planar;
  std::unique_ptr<SpatialShape> spatial;

  ShapeView(const ShapeSpec& spec, int dim);
  double distance(const Vec3& p_O) const;
  Vec3 normal_O(const Vec3& p_O) const;
};

// The pose at signed rotation `angle` from the task's start (rotation about the mass centre).
Pose motion_pose(const ManipulationTask& task, double angle);

// Wrench of contact forces on the object: sum_k [f_k; a_k x f_k] (planar torque a_x f_y - a_y f_x).
Eigen::VectorXd contact_wrench(int dimension, const std::vector<Vec3>& a, const std::vector<Vec3>& f);

// Angular velocity vector (3D) from the pose-rate vector x' (planar [vx, vy, w]).
Vec3 omega_of(int dimension, const Eigen::VectorXd& xd);

// A plan phase resolved against the hand: body-fixed contacts of the fingers it names.
struct ResolvedPhase {
  bool ok = true;                 // every listed finger known, with a contact point
  std::vector<int> finger;        // per listed finger: its index in the hand, -1 when unusable
  std::vector<Contact> contacts;  // the usable ones, in the phase's order
};

// The closure (1), (5) at one sample: x_O', x_O'' from the contacting fingers' qd, qdd.
struct Closure {
  bool evaluated = false;  // some finger holds
  int rank = 0;            // of W_O^T stacked over the contacts
  bool valid = false;      // rank = dim x_O: xd, xdd, residual are set
  Eigen::VectorXd xd, xdd;
  double residual = 0.0;   // of the least-squares solutions, over max(1, |J qd|, |tip acceleration|)
};

// One sample as the checks see it.
struct SampleState {
  Pose pose;
  int phase = -1;       // phase_at(t); -1: in no phase
  bool usable = false;  // in a phase whose fingers all resolve: the per-contact checks apply
  // The fingers holding at t: the phase's, and inside an event's handover window the one that
  // the other side of the switch adds, with where that holding is declared (for messages).
  std::vector<Contact> contacts;
  std::vector<std::string> holding;
  std::vector<std::string> held_in;
  std::vector<const PlanContactForce*> force_of;  // per finger of the hand (the last listed)
  bool forces_complete = true;                    // every holding finger has a force
  std::vector<FingerVec> q, qd, qdd, tau;         // per finger of the hand
  std::vector<FingerKinematics> fk;
  std::vector<bool> in_contact;                   // per finger of the hand
  std::vector<Vec3> a, force;                     // per holding contact: R p_OC and f_k in U
  std::vector<Vec3> normal;                       // per holding contact: inward surface normal in U
  std::vector<double> tip_distance;               // per holding contact: fingertip (in O) to the boundary
  Closure closure;
  std::vector<FingerState> states;                // per finger of the hand, for the clearance
  ClearanceResult clearance;
};

// Everything the checks read. Holds references: task, plan, tol and rec outlive it.
struct Context {
  Context(const ManipulationTask& task, const Plan& plan, const VerifyTolerances& tol, Recorder& rec);

  const ManipulationTask& task;
  const Plan& plan;
  const VerifyTolerances& tol;
  Recorder& rec;

  const Scene& scene;
  int dim = 2;         // scene.dimension
  int n = 3;           // dim x_O
  int nf = 0;          // fingers of the hand
  double rot_sign = 1.0;
  ShapeView shape;
  std::map<std::string, int> finger_of;
  std::vector<int> offset;  // first joint of each finger in joint_names (nf + 1 entries)

  // Set by resolve(), once the plan's joints are the hand's.
  std::vector<ResolvedPhase> phases;
  // Plan phases to task phases, by angle: an event at one of the task's switches starts the next
  // task phase, an inserted one (events[].inserted) stays in the task phase it lies in.
  std::vector<std::size_t> task_of;
  // Sample angles about the motion axis, for the event brackets and the motion check.
  std::vector<double> sample_angle, off_axis;
  std::vector<SampleState> samples;
  MeasureWorkspace mws;

  // The task phase of plan phase i, or null when there is none.
  const Phase* task_phase(std::size_t i) const;
  // mu_T (19) of the grasp (pose, contacts) under `weights`; false with `why` when it cannot be
  // evaluated.
  bool recompute_mu(const Pose& pose, const std::vector<Contact>& contacts, const Eigen::VectorXd& weights,
                    double& mu, std::string& why);
};

std::string phase_label(std::size_t i);
double mu_residual(double listed, double recomputed);

// Fills the context's phases, task_of, sample angles and samples (needs the joints to match).
void resolve(Context& ctx);

// Calls f(sample index, t, state) for every sample in a phase whose fingers all resolve (the
// samples the per-contact and dynamics checks apply to), in order.
template <class F>
void for_each_resolved(const Context& ctx, F&& f) {
  for (std::size_t si = 0; si < ctx.samples.size(); ++si)
    if (ctx.samples[si].usable) f(static_cast<int>(si), ctx.plan.samples[si].t, ctx.samples[si]);
}

// The checks, each recording into its own entry of the report (verify.cpp: kChecks).
// check_hand records into `schedule` too, before the table runs; false: the plan's joints are not
// the task's hand's and nothing else is checked.
bool check_hand(Context& ctx);
void check_time(Context& ctx);
void check_schedule(Context& ctx);
void check_contact_set(Context& ctx);
void check_fingertip(Context& ctx);
void check_ik_branch(Context& ctx);
void check_boundary(Context& ctx);
void check_normal(Context& ctx);
void check_friction_cone(Context& ctx);
void check_closure(Context& ctx);
void check_motion(Context& ctx);
void check_object_dynamics(Context& ctx);
void check_finger_dynamics(Context& ctx);
void check_joint_limits(Context& ctx);
void check_torque_limits(Context& ctx);
void check_collision(Context& ctx);
void check_mu_T(Context& ctx);
void check_event_mu_T(Context& ctx);
void check_summary(Context& ctx);
void check_continuity(Context& ctx);
void check_joint_motion(Context& ctx);

}  // namespace regrasp::verifier
