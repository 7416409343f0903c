// Grasp and system matrices of the linearised manipulation system (paper eq. 1-9, MODEL.md).
//
//   (1)  W_O^T x_O' = J theta'          W_O^T block k: planar [[1, 0, -a_y], [0, 1, a_x]],
//                                        spatial [I_3, -[a]x], a = R_UO p_OC_k
//   (3)  M_O x_O'' + g_O = W f_C         g_O = -m [gravity; 0]
//   (4)  f_C = W# (M_O x_O'' + g_O) + E lambda,   W# = W^T (W W^T)^-1,  E orthonormal, W E = 0
//   (6)  M_sys [x_O''; lambda] = tau - g_sys     (velocities zero at the equilibrium)
//        M_sys = [ M_H J^-1 W_O^T + J^T W# M_O ,  J^T E ]
//        g_sys = g_H(theta(x_O)) + J^T W# g_O
//   (8)  Lambda_O = first dim(x_O) rows of M_sys^-1
//
// Sizes: n = dim x_O (3 or 6), c = contact dim (2 or 3), K contacts, nj = c K joints,
// M_sys is nj x nj because dim null W = nj - n when W has full row rank.
#pragma once

#include "core/kinematics.hpp"

#include <Eigen/LU>
#include <Eigen/QR>

#include <string>

namespace regrasp {

// Fixed-capacity dynamic matrices: runtime sizes, static storage, no heap.
template <int MaxRows, int MaxCols>
using BoundedMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, MaxRows, MaxCols>;
template <int MaxRows>
using BoundedVec = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, MaxRows, 1>;
using MatNN = BoundedMat<kMaxPoseDim, kMaxPoseDim>;
using MatNJ = BoundedMat<kMaxPoseDim, kMaxJoints>;
using MatJN = BoundedMat<kMaxJoints, kMaxPoseDim>;
using MatJJ = BoundedMat<kMaxJoints, kMaxJoints>;
using VecN = BoundedVec<kMaxPoseDim>;
using VecJ = BoundedVec<kMaxJoints>;

// Rank thresholds (relative to the largest singular value or pivot of the matrix):
// a finger Jacobian, the grasp matrix W and M_sys count as singular below these. 1e-9 is far
// above round-off (~1e-16 times the condition growth of a few products) and far below any
// configuration the optimiser or planner would accept as usable.
inline constexpr double kJacobianRankTolerance = 1e-9;
inline constexpr double kGraspRankTolerance = 1e-9;
inline constexpr double kSystemRankTolerance = 1e-12;

enum class EvalCode {
  Ok,
  BadGrasp,          // wrong contact count, unknown finger, finger used twice
  Unreachable,       // IK has no solution for a contact
  SingularJacobian,  // a finger's J is singular (e.g. a stretched planar finger)
  DegenerateGrasp,   // W is rank deficient (e.g. two contacts on a spatial object)
  SingularSystem,    // M_sys is singular
  NoTimeScale,       // the time-normalised measure's P = -Lambda_O G is zero or not finite
};

struct [[nodiscard]] EvalStatus {
  EvalCode code = EvalCode::Ok;
  int contact = -1;  // index into Grasp::contacts, where the cause is one contact
  bool ok() const { return code == EvalCode::Ok; }
  std::string message() const;  // one line naming the cause
};

// Per-evaluation workspace (the "Data" half of Model/Data). Create once, reuse in loops.
struct Workspace {
  int n = 0;   // dim x_O
  int c = 0;   // contact dim
  int k = 0;   // contacts
  int nj = 0;  // joints in contact = c k

  std::array<FingerVec, kMaxContacts> q{};  // joint angles of the contacting fingers
  std::array<FingerKinematics, kMaxContacts> fk{};
  std::array<Vec3, kMaxContacts> a{};      // R p_OC_k: contact point relative to the mass centre, in U

  MatJN WOt;        // W_O^T (nj x n)
  MatJJ J;          // blockdiag(J_k) (nj x nj)
  MatJJ M_H;        // blockdiag(M_H,k)
  MatNN M_O;
  VecN g_O;
  MatJN W_pinv;     // W# (nj x n)
  MatJJ E;          // null-space basis of W (nj x (nj - n))
  MatJJ M_sys;
  VecJ g_sys;
  MatNJ Lambda_O;   // first n rows of M_sys^-1
  MatJN G;          // d g_sys / d x_O (nj x n)
  VecJ f_O;         // W# g_O: the manipulating force holding the object at rest
  MatJN dtheta_dx;  // J^-1 W_O^T: joint motion per object motion (contacts fixed)
  MatJJ M_sys_inv;

  // Scratch.
  MatJJ Q;
  MatNN Rinv_T, WWt;
  VecN y, v;
  VecJ u;

  // Decompositions of the general path; the fixed-size fast paths use their own fixed-size ones.
  Eigen::ColPivHouseholderQR<MatJN> qr_W;  // QR of W^T: rank check, W#, E
  Eigen::FullPivLU<MatJJ> lu_sys;
  Eigen::FullPivLU<BoundedMat<kMaxFingerDofs, kMaxFingerDofs>> lu_finger;

  Workspace();
};

// Sets up sizes for the scene and grasp (no evaluation).
[[nodiscard]] EvalStatus prepare(const Scene& scene, const Grasp& grasp, Workspace& ws);

// Solves IK for every contact (warm: start spatial Newton from ws.q), then evaluates J, W_O^T,
// W#, E, M_H, M_O, g_O, M_sys, g_sys and Lambda_O, and, when with_G is set, G.
[[nodiscard]] EvalStatus evaluate_dynamics(const Scene& scene, const Grasp& grasp, Workspace& ws,
                                           bool with_G = true, bool warm = false);

// evaluate_dynamics on the general bounded-size path whatever the sizes: the reference that the
// fixed-size fast paths (planar 2-3 contacts, spatial 3-4) are tested against.
[[nodiscard]] EvalStatus evaluate_dynamics_general(const Scene& scene, const Grasp& grasp, Workspace& ws,
                                                   bool with_G = true, bool warm = false);

// g_sys(x_O) alone (IK included): the function whose derivative is G, for tests and tools.
[[nodiscard]] EvalStatus system_gravity(const Scene& scene, const Grasp& grasp, Workspace& ws,
                                        VecJ& g_sys);

// Contact points in U, a_k = R p_OC_k, and the grasp matrix block rows of contact k.
Vec3 contact_offset(const Scene& scene, const Pose& pose, const Vec3& p_OC);

}  // namespace regrasp
