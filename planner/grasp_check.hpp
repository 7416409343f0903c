// Whole-grasp feasibility at one object pose (paper section IV-B, MODEL.md "Feasibility"):
// reachability (IK), joint limits, non-singular J / W / M_sys, holding within the friction cones
// with margin, force closure (Ferrari-Canny epsilon), collision clearance and torque limits.
// Used by the contact optimiser (as constraints) and by the sequence planner (at samples across
// each phase).
#pragma once

#include "core/model.hpp"

#include <Eigen/Core>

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
};

struct GraspCheck {
  GraspFailure failure = GraspFailure::None;
  int contact = -1;              // index into the contacts, where the cause is one contact
  double mu_T = 0.0;             // only when weights were given and the grasp is evaluable
  double holding_margin = 0.0;   // best cone margin (N)
  Eigen::VectorXd lambda;        // internal force of largest margin
  Eigen::VectorXd contact_forces;  // f_C = W# (M_O xdd + g_O) + E lambda, stacked per contact
  double epsilon = 0.0;          // Ferrari-Canny epsilon (torque over the characteristic length)
  double clearance = 0.0;        // smallest clearance (m)
  Eigen::MatrixXd q;             // contacts x dofs joint angles
  bool ok() const { return failure == GraspFailure::None; }
  std::string message() const;   // one line naming the cause
};

// Checks every condition at `pose` for the given contacts. `weights` may be empty (no mu_T).
[[nodiscard]] GraspCheck check_grasp(const Scene& scene, const Pose& pose,
                                     const std::vector<Contact>& contacts,
                                     const Eigen::VectorXd& weights, const FeasibilityOptions& options);

}  // namespace regrasp::planner
