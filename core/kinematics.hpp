// Finger kinematics and per-finger dynamics terms (paper section II, eq. 1-2).
//
// Every finger is a serial chain of d <= 3 revolute joints ending in a point fingertip. Joint i has
// world origin o_i and unit axis z_i; a point p rigidly attached to link L moves with
//   dp/dq_i = z_i x (p - o_i)                      (i <= L, else 0)
//   d^2 p / dq_a dq_b = z_a x (z_b x (p - o_b))      (a = min(i, j), b = max(i, j) <= L)
// which gives the fingertip Jacobian J, the joint-space inertia
//   M_H = sum_L m_L Jv_L^T Jv_L + Jw_L^T (R_L I_L R_L^T) Jw_L,
// the gravity torque g_H = dV/dq = -sum_L m_L Jv_L^T g, and the Hessian
//   K(f) = d^2/dq^2 [ V(q) + f . p_tip(q) ]
// used by G = d g_sys / d x_O (MODEL.md). Planar fingers are chains with all axes along z, so
// planar quantities are the x, y (and z-rotation) parts of the same formulas.
//
// Quantities are stored in fixed 3-sized storage; a planar finger (2 joints) uses the leading
// 2x2 block of every matrix and the x, y components of every vector.
#pragma once

#include "core/model.hpp"

#include <array>

namespace regrasp {

using FingerVec = Eigen::Vector3d;  // joint vector q (first dofs() entries used)
using FingerMat = Eigen::Matrix3d;

// Forward kinematics of one finger at q.
struct FingerKinematics {
  Vec3 tip = Vec3::Zero();                       // fingertip p_UT in U
  FingerMat J = FingerMat::Zero();               // d tip / dq (contact_dim x dofs)
  std::array<Vec3, kMaxFingerDofs> joint_origin{};  // o_i in U
  std::array<Vec3, kMaxFingerDofs> joint_axis{};    // z_i in U
  std::array<Vec3, kMaxFingerDofs> link_com{};      // c_L in U
  std::array<Mat3, kMaxFingerDofs> link_rotation{}; // R_UL
};

// Evaluates joint frames, link coms and the fingertip with its Jacobian.
void forward_kinematics(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                        FingerKinematics& fk);

// Fingertip position only.
Vec3 fingertip(const Finger& finger, const Eigen::Ref<const FingerVec>& q);

// Joint-space inertia M_H of one finger (eq. 2).
FingerMat finger_inertia(const Finger& finger, const FingerKinematics& fk);

// Gravity torque g_H = dV/dq for gravity vector g in U (eq. 2).
FingerVec finger_gravity(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity);

// K = d^2/dq^2 [ V(q) + f_tip . p_tip(q) ] with f_tip held fixed.
FingerMat finger_stiffness(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity,
                           const Vec3& f_tip);

// M_H, g_H and (when f_tip is given) K of one finger in one pass over its links, sharing the link
// point Jacobians: the values of finger_inertia, finger_gravity and finger_stiffness.
struct FingerDynamics {
  FingerMat M_H = FingerMat::Zero();
  FingerVec g_H = FingerVec::Zero();
  FingerMat K = FingerMat::Zero();  // zero when f_tip is null
};
void finger_dynamics(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity,
                     const Vec3* f_tip, FingerDynamics& out);

// Coriolis and centrifugal torques h_H(q, qd) of one finger (for inverse dynamics of plans).
FingerVec finger_coriolis(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                          const Eigen::Ref<const FingerVec>& qd);

// Time derivative of the fingertip Jacobian times qd: Jdot qd (for acceleration closure, eq. 5).
Vec3 fingertip_bias_acceleration(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                                 const Eigen::Ref<const FingerVec>& qd);

enum class IkStatus { Ok, Unreachable };

// Joint angles are defined up to whole turns: q and q + 2 pi k put a finger in the same place.
// The planar IK below returns q1 in (-2 pi, 2 pi), with a cut where the tip crosses the base
// frame's -x axis, so that the IK of a moving contact jumps by 2 pi there. A trajectory keeps
// each joint continuous by taking, of an angle's turns, the one nearest a reference (the previous
// sample's angle, or the other end of a transit): nearest_turn(angle, reference) is
// angle + 2 pi k with k the integer that brings it within pi of `reference`.
[[nodiscard]] double nearest_turn(double angle, double reference);

// Inverse kinematics of the fingertip to tip_U. Planar 2R: analytic on the finger's `elbow`
// branch; unreachable when |cos q2| exceeds 1 by more than kIkReachTolerance. Spatial: damped
// Newton from q_seed (or from the given q when warm is true); unreachable when the residual does
// not fall below kIkResidualTolerance within kIkMaxIterations.
inline constexpr double kIkReachTolerance = 1e-12;
inline constexpr double kIkResidualTolerance = 1e-12;
inline constexpr int kIkMaxIterations = 100;
[[nodiscard]] IkStatus inverse_kinematics(const Finger& finger, int dimension, const Vec3& tip_U,
                                          FingerVec& q, bool warm = false);
// The same, also returning the kinematics at the solution (fk = forward_kinematics(finger, q)
// when Ok; the spatial Newton iteration has it already).
[[nodiscard]] IkStatus inverse_kinematics(const Finger& finger, int dimension, const Vec3& tip_U,
                                          FingerVec& q, bool warm, FingerKinematics& fk);

}  // namespace regrasp
