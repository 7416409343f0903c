// The task-oriented accuracy measure (paper eq. 10-19, MODEL.md).
//
//   A = [[0, I], [-Lambda_O G, 0]],  B = [0; Lambda_O],  C = [S, 0]
//   (13) N = C [B, AB, ..., A^(2n-1) B] = [S Lambda_O, S P Lambda_O, ..., S P^(n-1) Lambda_O],
//        P = -Lambda_O G (the even powers of A vanish under C)
//   (16) N_T = T N,  T = diag(w)
//   (19) mu_T = sigma_min(N_T) / sigma_max(N_T)
//
// The singular values come from a Householder QR of N_T^T (n nj x n) followed by a Jacobi SVD of
// the n x n triangular factor: N_T^T = Q R  =>  N_T = R^T Q^T, so sigma(N_T) = sigma(R) and the
// left singular vectors of N_T are those of R^T. Both steps are backward stable, so sigma_min is
// accurate to about eps * sigma_max in absolute terms (relative eps / mu_T), which matters for
// spatial hands where the powers P^k spread the singular values over many decades. Forming the
// Gram matrix N_T N_T^T instead would square that error.
//
// The time-normalised measure (beyond the paper; MODEL.md "The time-normalised measure"): block k
// of N carries P^k, whose entries scale with (time unit)^(-2k), so the raw mu_T changes with the
// unit of time and, on spatial grasps, spreads over decades. MeasureScale::TimeNormalised scales
// block k by tau^(2k) with the grasp's characteristic time tau = 1 / sqrt(rho(P)) (rho the
// spectral radius), i.e. it uses P / rho(P) in place of P. That value does not depend on the unit
// of time, nor on the unit of length when T is converted with it; the raw value is the paper's.
#pragma once

#include "core/dynamics.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <optional>

namespace regrasp {

struct MeasureWorkspace {
  Workspace sys;
  MatNN S;       // output map (MODEL.md)
  MatNN P;       // -Lambda_O G
  MatNN TS;      // T S
  MatNJ block;   // P^k Lambda_O
  MatNJ next;
  BoundedMat<kMaxPoseDim * kMaxJoints, kMaxPoseDim> NT_t;  // N_T^T
  Eigen::HouseholderQR<BoundedMat<kMaxPoseDim * kMaxJoints, kMaxPoseDim>> qr;  // general path only
  MatNN R_t;     // R^T of the QR of N_T^T
  Eigen::JacobiSVD<MatNN> svd;  // general path only (fast paths use fixed-size ones)
  Eigen::EigenSolver<MatNN> eig;  // rho(P) for the time scale (every path)

  double mu_T = 0.0;
  VecN sigma;    // singular values of N_T, descending
  MatNN U;       // left singular vectors, columns in the order of sigma
  MeasureScale scale = MeasureScale::Raw;  // which mu_T the three above are
  double tau = 0.0;  // the characteristic time 1 / sqrt(rho(P)) in seconds (TimeNormalised only)

  MeasureWorkspace();
};

// Output map S for body point r_p at the pose (MODEL.md).
void output_map(const Scene& scene, const Pose& pose, MatNN& S);

// Full evaluation: dynamics, G, N_T and its singular values, of the raw or the time-normalised
// N_T. Allocation-free. The time-normalised one fails with EvalCode::NoTimeScale where P is zero
// (no gravity: G = 0) or its spectral radius is not finite.
[[nodiscard]] EvalStatus evaluate_measure(const Scene& scene, const Grasp& grasp,
                                          const Eigen::Ref<const Eigen::VectorXd>& weights,
                                          MeasureWorkspace& ws, bool warm = false,
                                          MeasureScale scale = MeasureScale::Raw);

// N_T's singular values again from the dynamics already in ws.sys (an evaluate_measure of the
// same grasp before), for the other scale: both values of one grasp for one IK and one G.
[[nodiscard]] EvalStatus rescale_measure(const Eigen::Ref<const Eigen::VectorXd>& weights,
                                         MeasureWorkspace& ws, MeasureScale scale);

// evaluate_measure on the general bounded-size path whatever the sizes (reference for the
// fixed-size fast paths in tests).
[[nodiscard]] EvalStatus evaluate_measure_general(const Scene& scene, const Grasp& grasp,
                                                  const Eigen::Ref<const Eigen::VectorXd>& weights,
                                                  MeasureWorkspace& ws, bool warm = false,
                                                  MeasureScale scale = MeasureScale::Raw);

// N (eq. 13) as an explicit n x (n nj) matrix, after evaluate_dynamics; with tau > 0, block k
// scaled by tau^(2k) (the time-normalised N). For tools and tests; allocates.
Eigen::MatrixXd output_controllability(const Scene& scene, const Pose& pose, const Workspace& sys,
                                       double tau = 0.0);

// Convenience result for tools: copies out of a workspace.
struct MeasureResult {
  double mu_T = 0.0;
  MeasureScale scale = MeasureScale::Raw;
  double tau = 0.0;                 // seconds, TimeNormalised only
  Eigen::VectorXd singular_values;  // descending
  Eigen::VectorXd most_accurate;    // u_min
  Eigen::VectorXd least_accurate;   // u_max
  Eigen::MatrixXd joint_angles;     // contacts x dofs
};
MeasureResult result_of(const MeasureWorkspace& ws);

// Both values of one grasp, for tools (allocates): the raw measure, and the time-normalised one
// where the grasp has a time scale (nullopt where it has none: no gravity). Fails as the raw
// evaluate_measure does.
struct MeasureReport {
  MeasureResult raw;
  std::optional<MeasureResult> time_normalised;
};
[[nodiscard]] EvalStatus measure_report(const Scene& scene, const Grasp& grasp,
                                        const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureReport& out);

}  // namespace regrasp
