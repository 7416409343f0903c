// Whole-grasp feasibility at one object pose (paper section IV-B, MODEL.md "Feasibility"):
// reachability (IK), joint limits, non-singular J / W / M_sys, holding within the friction cones
// with margin, force closure (Ferrari-Canny epsilon), collision clearance and torque limits.
// Used by the contact optimiser (as constraints) and by the sequence planner (at samples across
// each phase).
#pragma once

#include "core/collision.hpp"
#include "core/holding.hpp"
#include "core/measure.hpp"
#include "core/model.hpp"

#include <Eigen/Core>

#include <memory>
#include <string>
#include <vector>

namespace regrasp::planner {

struct FeasibilityOptions {
  double f_min = 0.0;               // N: minimum normal force (MODEL.md f_min >= 0)
  double holding_margin = 0.0;      // N: required cone margin of the best internal force
  double min_epsilon = 1e-6;        // Ferrari-Canny epsilon that counts as force closure
  double min_clearance = 0.0;       // m: link-object and link-link clearance
  bool check_collisions = true;
  bool check_force_closure = true;
  // Object acceleration the holding check must support (planar [xdd, ydd, phidd], spatial 6).
  Eigen::VectorXd object_acceleration;  // empty: zero (static holding)
  // Fingers that touch the object at this pose without being part of the grasp (the finger
  // releasing at a regrasp switch): the grasp's links must clear them too. In the optimiser they
  // apply at the request's `pose` only, not at `also_feasible_at`.
  std::vector<FingerState> obstacles;
  // m: clearance between the grasp's fingers and the obstacles. The releasing finger retreats
  // 0.05 m (planner/transit.hpp), so twice that leaves it room. A proxy: the transit planner makes
  // the real check, but without it the search spends its repairs on regrasps whose released
  // finger is boxed in (the four-finger baton exhausted 24 repairs, FreeFingers.*).
  double obstacle_clearance = 0.1;
  // Static stability under joint-space PD servos of this natural frequency (rad/s; 0: not
  // checked; planar only): the grasp stiffness (core/stiffness.hpp) with the contact forces a plan
  // uses (the smallest squeeze reaching squeeze_margin, core/holding.hpp) must keep at least
  // min_stiffness_ratio of the servos' own stiffness.
  double servo_frequency = 0.0;
  double min_stiffness_ratio = 0.25;
  double squeeze_margin = kDefaultSqueezeMargin;  // N: the plan's forces (core/holding.hpp)
  // Robust holding (core/holding.hpp ForceMargins; 0: the paper's nominal conditions, as in the
  // optimiser's studies): holding and force closure are checked with the friction coefficient
  // mu (1 - friction_margin) and for the loads of the mass margin with one internal force; force
  // closure, a property of the grasp rather than of its load, with the nominal mu.
  double friction_margin = 0.0;
  double mass_margin = 0.0;
  // Which mu_T the check reports (and the optimiser and the search maximise): the paper's or the
  // time-normalised one (core/measure.hpp; the task's planner.measure).
  MeasureScale measure = MeasureScale::Raw;
  // Return at the first failing condition, leaving the later values (margins, epsilon,
  // clearance, stiffness, torques) at their defaults. The failure reported is the same as
  // without it (the conditions are checked in the same order), so a caller that needs only the
  // verdict (the sequence search's validity checks) may set it; the optimiser, which uses every
  // value as a constraint, must not.
  bool stop_at_first_failure = false;
  ForceMargins force_margins() const { return ForceMargins{squeeze_margin, friction_margin, mass_margin}; }
};

enum class GraspFailure {
  None,
  BadGrasp,
  Unreachable,
  JointLimit,
  Singular,        // J, W or M_sys singular
  NotHolding,      // no internal force keeps every contact force inside its cone with the margin
  NotForceClosure,
  Collision,
  TorqueLimit,
  Unstable,        // the servoed grasp's stiffness is below options.min_stiffness_ratio
};

struct GraspCheck {
  GraspFailure failure = GraspFailure::None;
  int contact = -1;              // index into the contacts, where the cause is one contact
  double mu_T = 0.0;             // only when weights were given and the grasp is evaluable
  double holding_margin = 0.0;   // the best internal force's worst cone margin (N)
  // The forces a plan uses (core/holding.hpp): the smallest squeeze of the best internal force
  // that reaches options.squeeze_margin; torques, torque limits and the servo stability are
  // checked on them.
  Eigen::VectorXd lambda;          // s lambda*
  Eigen::VectorXd contact_forces;  // f_C = W# (M_O xdd + g_O) + E lambda, stacked per contact
  double epsilon = 0.0;          // Ferrari-Canny epsilon (torque over the characteristic length)
  double clearance = 0.0;        // smallest clearance (m)
  double stiffness_ratio = 0.0;  // with options.servo_frequency > 0 (GraspStiffness::ratio)
  Eigen::MatrixXd q;             // contacts x dofs joint angles
  Eigen::VectorXd tau;           // joint torques holding the grasp: M_sys [xdd; lambda] + g_sys
                                 // (eq. 6), stacked per contact; empty when not evaluable
  bool evaluable = false;        // IK, J, W and M_sys fine: mu_T and q are meaningful
  bool ok() const { return failure == GraspFailure::None; }
  std::string message() const;   // one line naming the cause
};

const char* failure_name(GraspFailure failure);

// Holding and force closure depend on the pose only through its rotation (W#, E and the normals
// are functions of a_k = R p_OC_k and R n_k; M_O and g_O do not depend on the position), so a
// sweep over positions at one orientation can compute them once and pass them back in.
struct ContactConditions {
  bool valid = false;
  GraspFailure failure = GraspFailure::None;  // None, NotHolding or NotForceClosure
  int contact = -1;
  double holding_margin = 0.0;
  Eigen::VectorXd lambda;          // as GraspCheck's: the forces a plan uses
  Eigen::VectorXd contact_forces;
  double epsilon = 0.0;
};

// check_grasp with a reusable workspace and the object's boundary maps built once: use one per
// thread in loops. check() fills every value it can (margins, epsilon, clearance, q, tau) even
// after a failure, so that an optimiser can use them as constraint values, unless
// options.stop_at_first_failure; `failure` is the first failing condition in the order of
// GraspFailure.
class GraspChecker {
 public:
  explicit GraspChecker(const Scene& scene);
  ~GraspChecker();
  GraspChecker(const GraspChecker&) = delete;
  GraspChecker& operator=(const GraspChecker&) = delete;

  // `cache`: if valid, holding and force closure are taken from it (same rotation and contacts
  // required: the caller's promise); otherwise they are computed and, when cache is given,
  // stored in it.
  [[nodiscard]] GraspCheck check(const Pose& pose, const std::vector<Contact>& contacts,
                                 const Eigen::VectorXd& weights, const FeasibilityOptions& options,
                                 ContactConditions* cache = nullptr);

  // The measure workspace of the last check (sigma, U of N_T when weights were given).
  const MeasureWorkspace& measure() const { return *ws_; }
  const Scene& scene() const { return scene_; }
  // Inward unit normal in O at a body point on the boundary (projected onto it).
  Vec3 normal_at(const Vec3& p_OC) const;
  // The object's planar shape, built once (null for a spatial scene), for clearance() calls
  // (CollisionOptions::planar_shape).
  const PlanarShape* planar_shape() const;

 private:
  struct Shapes;
  const Scene& scene_;
  std::unique_ptr<MeasureWorkspace> ws_;
  std::unique_ptr<Shapes> shapes_;
};

// Checks every condition at `pose` for the given contacts. `weights` may be empty (no mu_T).
[[nodiscard]] GraspCheck check_grasp(const Scene& scene, const Pose& pose,
                                     const std::vector<Contact>& contacts,
                                     const Eigen::VectorXd& weights, const FeasibilityOptions& options);

}  // namespace regrasp::planner
