// The task-oriented accuracy measure (paper eq. 10-19, MODEL.md).
//
//   A = [[0, I], [-Lambda_O G, 0]],  B = [0; Lambda_O],  C = [S, 0]
//   (13) N = C [B, AB, ..., A^(2n-1) B] = [S Lambda_O, S P Lambda_O, ..., S P^(n-1) Lambda_O],
//        P = -Lambda_O G (the even powers of A vanish under C)
//   (16) N_T = T N,  T = diag(w)
//   (19) mu_T = sigma_min(N_T) / sigma_max(N_T)
//
// The singular values are taken from the n x n Gram matrix
//   N_T N_T^T = T S ( sum_k P^k Lambda_O Lambda_O^T P^kT ) S^T T
// (a symmetric eigenproblem of size n instead of an SVD of an n x (n nj) matrix). Its eigenvalue
// error is about eps * sigma_max^2, so the relative error of sigma_min is about
// eps / (2 mu_T^2): below 1e-9 for mu_T > 1e-3. For mu_T below kGramSvdSwitch the full N_T is
// formed and decomposed by JacobiSVD instead (slower, exact to eps / mu_T).
#pragma once

#include "core/dynamics.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

namespace regrasp {

inline constexpr double kGramSvdSwitch = 1e-3;

struct MeasureWorkspace {
  Workspace sys;
  MatNN S;       // output map (MODEL.md)
  MatNN P;       // -Lambda_O G
  MatNN L;       // running P^k Lambda_O Lambda_O^T P^kT
  MatNN gram;    // N_T N_T^T
  MatNN tmp;
  MatNJ block;   // S P^k Lambda_O (only for the SVD path)
  Eigen::SelfAdjointEigenSolver<MatNN> eig;

  double mu_T = 0.0;
  VecN sigma;    // singular values of N_T, descending
  MatNN U;       // left singular vectors, columns in the order of sigma

  MeasureWorkspace();
};

// Output map S for body point r_p at the pose (MODEL.md).
void output_map(const Scene& scene, const Pose& pose, MatNN& S);

// Full evaluation: dynamics, G, N_T and its singular values. Allocation-free after the first call
// on a workspace (the SVD fallback for mu_T < kGramSvdSwitch allocates).
[[nodiscard]] EvalStatus evaluate_measure(const Scene& scene, const Grasp& grasp,
                                          const Eigen::Ref<const Eigen::VectorXd>& weights,
                                          MeasureWorkspace& ws, bool warm = false);

// N (eq. 13) and N_T (eq. 16) as explicit matrices, n x (n nj), after evaluate_dynamics.
Eigen::MatrixXd output_controllability(const Scene& scene, const Pose& pose, const Workspace& sys);

// Convenience result for tools: copies out of a workspace.
struct MeasureResult {
  double mu_T = 0.0;
  Eigen::VectorXd singular_values;  // descending
  Eigen::VectorXd most_accurate;    // u_min
  Eigen::VectorXd least_accurate;   // u_max
  Eigen::MatrixXd joint_angles;     // contacts x dofs
};
MeasureResult result_of(const MeasureWorkspace& ws);

}  // namespace regrasp
