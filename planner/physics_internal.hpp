// The physics replay's internal declarations (planner/physics*.cpp only; not installed): what its
// sources share. planner/physics.hpp describes the model, the run and the criteria they implement:
//   physics.cpp          the embedded task, the plan's check against a task, the Plan-only entry
//                        points and the perturbation's none()
//   physics_mjcf.cpp     the MJCF model (build_mjcf), MuJoCo's compiler and model_terms
//   physics_run.cpp      the run (simulate_plan): the initial state, the controllers, the steps
//   physics_measure.cpp  what the run measures against the plan, and the verdict
//   physics_report.cpp   the report as JSON and as text
// Frames and units are core/MODEL.md's: SI, poses [x, y, phi] in U, contact points, slips and
// the boundary's counter-clockwise tangents in the object frame O.
#pragma once

#include "planner/task.hpp"
#include "planner/physics.hpp"

#include "core/model.hpp"
#include "core/plan.hpp"

#include <mujoco/mujoco.h>

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace regrasp::planner {
class HandoverTimeline;
}

namespace regrasp::planner::detail {

constexpr double kTimeEps = 1e-9;  // s: io::kSampleRateTolerance, times k * dt round off far below
// A contact starts with zero penetration and builds its force within a few time constants; the
// force comparison skips the samples before that.
constexpr double kForceSettleTimeconsts = 2.5;

// ---- MuJoCo plumbing (physics_mjcf.cpp) -----------------------------------------------------------

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Where MuJoCo's warning handler keeps the first warning text of this thread's replay (null: it
// keeps none).
extern thread_local std::string* warning_sink;

// MuJoCo's model of the MJCF text; PhysicsError when MuJoCo refuses it.
ModelPtr load_mjcf(const std::string& xml);

// ---- the task (physics.cpp) ---------------------------------------------------------------------

// The plan's embedded task (io::parse_task), planar plans only: PhysicsError for a spatial plan,
// io::InputError with the path prefixed "task" for an invalid task.
Task parse_plan_task(const Plan& plan);

// What the replay checks of a plan against the task it is given (physics.hpp, "A plan and its
// task"): both planar, the plan's joints the hand's, a value per joint in every sample, and only
// the hand's fingers in the phases, contact forces and events; PhysicsError otherwise.
void check_plan_fits_task(const Task& task, const Plan& plan);

// ---- the model (physics_mjcf.cpp) ---------------------------------------------------------------

// The derived sizes of a model: L, rho and the task.
struct ModelSpec {
  const Task& task;
  double length = 1.0;  // L
  double rho = 0.0;     // fingertip radius
};

// The spec of the task's model for the plan, after check_plan_fits_task and the options' checks
// (fingertip radius, perturbation scales); PhysicsError when one fails.
ModelSpec model_spec(const Task& task, const Plan& plan, const PhysicsOptions& o);

// The MJCF document (build_mjcf) of the spec's hand and object, with the plan's first sample as
// its keyframe.
std::string mjcf_text(const Plan& plan, const ModelSpec& s, const PhysicsOptions& o);

// ---- the plan's holding periods and forces (physics_measure.cpp) --------------------------------

// One holding period (PhysicsContact) and its measurements' state during the run.
struct HoldingPeriod {
  int finger = -1;
  double t_start = 0.0, t_end = 0.0;
  Vec2 contact = Vec2::Zero();
  Vec2 tangent = Vec2::Zero();  // CCW tangent of the boundary at `contact`, O frame
  // Run state.
  bool started = false;
  Vec2 onset = Vec2::Zero();  // fingertip in O at the first step
  double theta0 = 0.0;        // last link's angle relative to the object at the first step
  // Contact losses are counted in [loss_from, loss_until): the whole period, less the half of a
  // handover window in which the finger carries the smaller share of the force (planner/
  // physics_handover.hpp).
  double loss_from = 0.0, loss_until = 0.0;
  double absence = 0.0;
  bool absence_counted = false;
  bool touched = false;  // MuJoCo's contact has appeared (touch_offset is set)
  double force_sq = 0.0, plan_force_sq = 0.0;
};

// t lies in [t_start, t_end), or in [t_start, t_end] for the period that ends the plan.
inline bool covers(const HoldingPeriod& hp, double t, double t_final) {
  const bool last = hp.t_end >= t_final - kTimeEps;
  return !(t + kTimeEps < hp.t_start || (last ? t > hp.t_end + kTimeEps : t + kTimeEps >= hp.t_end));
}

// The holding periods of the plan's phases (consecutive phases that keep a finger at the same
// body point are one period, L = length), in the order of their start, then of their finger.
std::vector<HoldingPeriod> holding_periods(const Plan& plan, const Scene& scene, const HandoverTimeline& timeline,
                                          double length);

// The plan's contact forces: per sample and finger (hand order), whether the finger holds and the
// force of its fingertip on the object in U (zero when it does not hold).
struct PlanSampleForces {
  std::vector<std::vector<int>> holds;
  std::vector<std::vector<Vec2>> force;
};
PlanSampleForces plan_sample_forces(const Plan& plan, const Scene& scene);

// ---- measuring the run (physics_measure.cpp) ----------------------------------------------------

// What the measurements of one run share: its options, the fingertip radius, the plan's first and
// last sample times, and MuJoCo's ids of the fingertips, the last links and the object.
struct RunContext {
  const PhysicsOptions& options;
  double rho = 0.0;
  double t_begin = 0.0, t_final = 0.0;
  std::vector<int> tip_geom, last_body;  // per finger (hand order)
  int object_geom = -1;

  // Whether MuJoCo's contact is between finger j's fingertip and the object.
  bool tip_contact(const mjContact& con, int j) const {
    return (con.geom1 == tip_geom[j] && con.geom2 == object_geom) ||
           (con.geom2 == tip_geom[j] && con.geom1 == object_geom);
  }
};

// MuJoCo's contact force of each fingertip on the object (hand order), after mj_step2.
std::vector<Vec2> tip_forces(const RunContext& c, const mjModel* m, const mjData* d);

// The report's settings (options and sizes), one PhysicsContact per holding period
// (r.contacts[i] reports periods[i]) and the plan's cone margins and forces of each.
void start_report(PhysicsReport& r, const Plan& plan, const ModelSpec& spec, const std::vector<HoldingPeriod>& periods,
                  const PhysicsOptions& o);

// At the step of time t: the object pose error against the plan's pose (max and final), and per
// holding period that covers t the fingertip's slip, offset, rolling bound, penetration, first
// touch and absences (contact losses).
void measure_pose(PhysicsReport& r, double t, const Eigen::Vector3d& sim_pose, const Eigen::Vector3d& plan_pose);
void measure_contacts(PhysicsReport& r, std::vector<HoldingPeriod>& periods, const RunContext& ctx, const mjData* d,
                      const Eigen::Vector3d& sim_pose, double t);

// At the step nearest to sample k (ts: its time, poses and MuJoCo's forces): the plan's forces
// into ts, MuJoCo's against them per holding period, and ts appended to the trace.
void measure_sample(PhysicsReport& r, std::vector<HoldingPeriod>& periods, const PlanSampleForces& plan_forces, int k,
                    PhysicsTraceSample ts, const PhysicsOptions& o);

// After the run: MuJoCo's warnings, the RMS of the applied minus feedforward torque (torque_sq:
// its sum of squares per joint over the steps) and of the force errors per period.
void finish_report(PhysicsReport& r, const mjData* d, const std::vector<HoldingPeriod>& periods,
                   const Eigen::VectorXd& torque_sq, long steps);

// The verdict (physics.hpp): r.failures, one line per failed criterion, and each contact's
// slip_ok and contact_ok.
void judge(PhysicsReport& r);

// MuJoCo's name of warning i (mjtWarning) and whether it makes the run untrustworthy.
const char* warning_name(int i);
bool warning_fatal(int i);

// ---- the free fingers' reference under the object controller (physics_run.cpp) -----------------

// A finger that touches nothing follows the plan's samples by computed torque: q, qd, qdd from the
// quintic Hermite of the samples' q, qd, qdd over [t_a, t_b] (u in [0, 1], h = t_b - t_a; what a
// JointTrajectory consumer interpolates when the points carry accelerations), and the feedforward
// from the finger's inverse dynamics there, M_H(q) qdd + h_H(q, qd) + g_H(q) (core/kinematics.hpp;
// a free finger has no contact force). At the samples this is the plan's tau; between them it
// follows the transit, where the linear interpolation of tau misses a short retreat's or
// approach's acceleration peak (planner/transit.hpp kTransitPieceSamples).
void free_finger_reference(const Finger& finger, const Vec3& gravity, const PlanSample& sa, const PlanSample& sb,
                           double h, double u, const std::array<int, 2>& joints, Eigen::VectorXd& qref,
                           Eigen::VectorXd& qdref, Eigen::VectorXd& ff);

// ---- report text (physics_report.cpp) -----------------------------------------------------------

// printf's format f of v.
std::string fmt(const char* f, double v);
// A length in mm below 1 m, else in m; an angle (rad) in degrees; 3 significant digits.
std::string mm(double v);
std::string deg(double v);

}  // namespace regrasp::planner::detail
