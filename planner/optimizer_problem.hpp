// The function the contact optimiser works on (planner/contact_optimizer.hpp): decoding of the
// variables z into contacts and pose, the singular values of N_T and the feasibility constraint
// values c(z) >= 0, and their central-difference Jacobian. Exposed so that tests can compare the
// derivatives with an independent finite-difference scheme.
#pragma once

#include "planner/contact_optimizer.hpp"
#include "core/shape.hpp"

#include <memory>
#include <optional>

namespace regrasp::planner {

// Permutation that reorders values with singular vectors V to follow the branches of U0:
// entry i of the result is the index j (into V's columns) overlapping most with U0's column i
// (greedy on the largest |u_i . v_j|, each j used once).
std::vector<int> branch_permutation(const Eigen::MatrixXd& U0, const Eigen::MatrixXd& V);

class ContactProblem {
 public:
  // faces[i]: index into the shape's faces for free contact i. Throws std::invalid_argument for
  // a malformed request (the optimiser turns it into InvalidRequest).
  ContactProblem(const OptimizeRequest& request, const std::vector<int>& faces);

  int num_vars() const { return nz_; }
  int num_sigma() const { return ns_; }         // dim x_O
  int num_constraints() const { return nc_; }   // feasibility constraints
  const Eigen::VectorXd& lower() const { return lo_; }
  const Eigen::VectorXd& upper() const { return hi_; }
  const std::vector<std::string>& constraint_names() const { return names_; }

  // Contacts (fixed first, then free, request order) and pose at z.
  void decode(const Eigen::Ref<const Eigen::VectorXd>& z, std::vector<Contact>& contacts,
              Pose& pose) const;
  // sigma (descending) and c(z); false when z cannot be evaluated. Counts one evaluation.
  // U (optional): the left singular vectors of N_T, columns in the order of sigma.
  bool evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::VectorXd> sigma,
                Eigen::Ref<Eigen::VectorXd> cons, Eigen::MatrixXd* U = nullptr);
  // Central differences with step `step` (one-sided where one side cannot be evaluated).
  // Singular values are differentiated along their branches, not in sorted order: the values
  // at z +- step are matched to those at z by their singular vectors (largest |u_i . u_j|), so
  // that within `step` of a crossing each row is the derivative of one smooth branch instead of
  // the average of two (which would hide the ridge from the optimiser).
  // U0 (optional) receives the singular vectors at z that define the branch order.
  bool jacobian(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::MatrixXd> d_sigma,
                Eigen::Ref<Eigen::MatrixXd> d_cons, double step = kFdStep, Eigen::MatrixXd* U0 = nullptr);

  int evaluations() const { return evaluations_; }
  // Best feasible point seen by evaluate() (all c >= 0), if any.
  const std::optional<Eigen::VectorXd>& best_z() const { return best_z_; }
  double best_mu() const { return best_mu_; }
  // Full check at z (at `pose` only).
  GraspCheck check(const Eigen::Ref<const Eigen::VectorXd>& z);
  std::string face_name(int free_contact) const;

 private:
  void add_pose_constraints(const std::string& where);

  const OptimizeRequest& req_;
  FeasibilityOptions later_;  // req_.feasibility without the obstacles, for also_feasible_at
  const Scene& scene_;
  std::vector<int> faces_;
  std::optional<PlanarShape> planar_;
  std::optional<SpatialShape> spatial_;
  std::unique_ptr<GraspChecker> checker_;
  int nz_ = 0, ns_ = 0, nc_ = 0;
  std::vector<int> offset_;  // first variable of each free contact
  std::vector<bool> disk_;
  Eigen::VectorXd lo_, hi_;
  std::vector<std::string> names_;
  double force_scale_ = 1.0;
  int evaluations_ = 0;
  std::optional<Eigen::VectorXd> best_z_;
  double best_mu_ = -1.0;
  std::vector<Contact> contacts_;  // scratch
};

}  // namespace regrasp::planner
