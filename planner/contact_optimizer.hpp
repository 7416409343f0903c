// The contact optimiser (paper section IV-B):
//   maximise mu_T  subject to  force closure and friction constraint (holding with margin),
//   reachability, joint limits, collision clearance, torque limits
//   given the object's pose (optionally with free components) and T;  find the contact points.
// Implemented as an Ipopt TNLP over the boundary parameters of the fingers being placed (and the
// free pose components), with several starts from a coarse sampling because mu_T is only
// piecewise smooth (see contact_optimizer.cpp for the choice). Ipopt solves are serialised.
#pragma once

#include "planner/grasp_check.hpp"

#include <optional>
#include <string>
#include <vector>

namespace regrasp::planner {

// A finger to place, optionally restricted to named faces of the object's shape.
struct FreeContact {
  int finger = -1;
  std::vector<std::string> faces;  // empty: every face
};

// A free component of the object pose (index into x_O) with bounds.
struct FreePoseComponent {
  int index = 0;
  double lo = 0.0;
  double hi = 0.0;
};

struct OptimizeRequest {
  const Scene* scene = nullptr;
  Pose pose;
  Eigen::VectorXd weights;                 // T
  std::vector<Contact> fixed;              // contacts that stay where they are
  std::vector<FreeContact> free;           // fingers to place
  std::vector<FreePoseComponent> free_pose;
  FeasibilityOptions feasibility;
  // Further poses at which the same contacts must also be feasible (e.g. samples across the
  // phase the new contact holds through). mu_T is maximised at `pose` only.
  std::vector<Pose> also_feasible_at;
  int starts = 0;                          // 0: default multistart count
  int max_iterations = 200;                // per Ipopt start
  bool derivative_test = false;            // run Ipopt's derivative checker (tests only)
};

enum class OptimizeStatus {
  Solved,            // a feasible optimum
  Infeasible,        // no start reached a feasible point
  IpoptFailure,      // Ipopt failed on every start (see ipopt_status)
  InvalidRequest,
};

struct OptimizeResult {
  OptimizeStatus status = OptimizeStatus::InvalidRequest;
  std::string message;               // one line naming the cause when not Solved
  std::string ipopt_status;          // Ipopt's return status of the best start
  std::vector<Contact> contacts;     // fixed ones first, then the placed ones, in request order
  Pose pose;                         // with the optimised free components
  double mu_T = 0.0;
  GraspCheck check;                  // feasibility of the result at `pose` (lambda, epsilon, ...)
  int evaluations = 0;               // mu_T evaluations used, over all starts
  int starts_used = 0;
  bool ok() const { return status == OptimizeStatus::Solved; }
};

[[nodiscard]] OptimizeResult optimize_contacts(const OptimizeRequest& request);

}  // namespace regrasp::planner
