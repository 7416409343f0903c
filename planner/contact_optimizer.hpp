// The contact optimiser (paper section IV-B):
//   maximise mu_T  subject to  force closure and friction constraint (holding with margin),
//   reachability, joint limits, collision clearance, torque limits
//   given the object's pose (optionally with free components) and T;  find the contact points.
// Implemented as an Ipopt TNLP over the boundary parameters of the fingers being placed (and the
// free pose components), with several starts from a coarse sampling because mu_T is only
// piecewise smooth. Ipopt solves are serialised (one global mutex: Debian's Ipopt 3.11 uses
// MUMPS, which is not thread-safe).
//
// Variables z: per free planar contact its arc length s on one face, s in [s_lo, s_hi] of that
// face (core/shape.hpp, corners excluded by the shape's margin); per free spatial contact (u, v)
// on one face (disk faces: the square [-r, r]^2 plus the constraint u^2 + v^2 <= r^2); then the
// free pose components within their bounds. The face of each free contact is fixed during one
// Ipopt solve; the multistart chooses among faces.
//
// Why mu_T is hard: mu_T = sigma_n / sigma_1 of N_T, and the sorted singular values are only
// piecewise smooth: where two of them cross (the ridges of the peg-in-hole map) sigma_n and
// sigma_1 have kinks, and the maximum typically lies on such a ridge, where plain gradient ascent
// zig-zags and stalls. The choice made here is both remedies of the issue:
// (1) Smooth epigraph form. With an extra variable t in [0, 1]:
//       maximise t  subject to  (sigma_i(z) - t sigma_j(z)) / sigma_ref >= 0  for all i != j
//     plus the feasibility constraints below. The feasible set is {t <= mu_T(z)}. Each sorted
//     sigma_i is kinked at a crossing, but the *set* of pair constraints is symmetric in the
//     singular values, so the set of their linearisations, and the sum of their log-barriers
//     (a symmetric function of the eigenvalues of N_T N_T^T, hence a smooth spectral function),
//     do not jump when two singular values swap places. The ridge of mu_T becomes two smooth
//     active constraints meeting at the optimum, which Ipopt handles like any corner of a smooth
//     NLP. sigma_ref is sigma_1 at the start (a constant, so the scaling adds no kink).
// (2) Multistart from a coarse sampling. Every face combination is sampled on a grid (cell
//     centres, about kSampleBudget points over all combinations, 3..9 per variable); the best
//     feasible samples that are not grid neighbours of one another start Ipopt (`starts`,
//     default 1 for a single variable, whose sampling already resolves the basins, else
//     kDefaultStarts). Each start is solved in a local box of kTrustCells sampling cells around
//     it (recentred up to kRecentres times when the result lies on that box), which keeps the
//     quasi-Newton iterates in the start's basin. The result is the best feasible point over all starts and all
//     samples, re-verified with check_grasp.
// Feasibility constraints (all written as c(z) >= 0, at `pose` and at every also_feasible_at
// pose): holding margin (best cone margin of solve_holding minus the required margin, over the
// object's weight), Ferrari-Canny epsilon minus min_epsilon (if check_force_closure), clearance
// minus min_clearance (if check_collisions), joint limits (q - lo, hi - q), torque limits
// ((limit -+ tau) / limit, tau at the forces a plan uses: the smallest squeeze of the LP's best
// internal force that reaches the squeeze margin, core/holding.hpp), and for planar
// fingers reachability (|tip - base| between |l1 - l2| and l1 + l2, with kReachMargin).
// Derivatives: the objective's are exact; the constraint Jacobian is by central differences
// with step kFdStep, singular values differentiated along their branches (optimizer_problem.hpp).
// Error measured against 5-point differences in tests/planner/test_contact_optimizer.cpp:
// 1.7e-9 relative for sigma and 3e-11 for the constraints on the peg-in-hole, away from kinks
// (truncation O(h^2) ~ 1e-10, round-off ~ 1e-14 / h ~ 1e-9); Ipopt's derivative checker flags
// nothing. Ipopt uses L-BFGS (exact_hessian: a finite-difference Hessian, off by default). An evaluation that is not possible (IK fails, J / W / M_sys singular) makes
// eval_g / eval_jac_g return false, so Ipopt backs off; no NaN is ever handed to Ipopt.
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
  // Planar only: the part of each face's usable arc-length interval to search, as fractions
  // [lo, hi] of it (default the whole face). Lets a caller ask for distinct local optima.
  double window_lo = 0.0;
  double window_hi = 1.0;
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
  int starts = 0;                          // 0: default multistart count (header comment)
  int max_iterations = 200;                // per Ipopt start
  bool derivative_test = false;            // run Ipopt's derivative checker (tests only)
  int samples_per_variable = 0;            // 0: automatic (see the header comment)
  bool polish = true;                      // false: sampling only, no Ipopt (for comparisons)
  int print_level = 0;                     // Ipopt's print_level (0: silent)
  // Newton with a finite-difference Hessian of the Lagrangian instead of L-BFGS. Off: on the
  // peg-in-hole it took more iterations (and ~10x the evaluations) than L-BFGS.
  bool exact_hessian = false;
};

inline constexpr int kDefaultStarts = 2;
inline constexpr int kSampleBudget = 128;
inline constexpr double kFdStep = 1e-5;        // central differences (m or rad)
inline constexpr double kReachMargin = 1e-4;   // m, planar reach constraint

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
  int samples = 0;                   // of the evaluations, those spent on the coarse sampling
  std::vector<std::string> faces;    // face of each placed contact
  // derivative_test: Ipopt's derivative checker output and the number of entries it flagged.
  std::string derivative_test_output;
  int derivative_test_errors = -1;
  bool ok() const { return status == OptimizeStatus::Solved; }
};

[[nodiscard]] OptimizeResult optimize_contacts(const OptimizeRequest& request);

const char* status_name(OptimizeStatus status);

}  // namespace regrasp::planner
