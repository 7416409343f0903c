// Static stiffness of a grasp held by joint-space PD servos (planar hands).
//
// MODEL.md's G linearises the hand-plus-object dynamics about the grasp with the contact forces
// as they are; it does not ask whether the grasp springs back when the object is pushed. A hand
// whose joints are servoed by tau = tau_ff + Kp (q_ref - q) + Kd (qd_ref - qd) holds the object
// through sticking point contacts, so for small displacements the fingers follow the object
// (q = q(x_O) by inverse kinematics of the body-fixed contact points) and the closed loop has the
// potential
//   V(x_O) = sum_i [ 1/2 (q_i - q_i0)^T Kp_i (q_i - q_i0) - tau_i0^T q_i + V_i(q_i) ] - m_O g.p_O
// with q_i = q_i(x_O), tau_i0 = g_H,i(q_i0) + J_i^T f_i the torques holding the contact force f_i
// (on the object, in U) and V_i the finger's gravity potential. Its Hessian at the grasp is
//   H = sum_i A_i^T (Kp_i + K_i(f_i)) A_i + (sum_i r_i . f_i) e_phi e_phi^T
// with A_i = J_i^-1 [I, perp(r_i)] = d q_i / d x_O, r_i = R p_OC,i (from the mass centre),
// K_i(f) = d^2/dq^2 [V_i + f . p_tip] (finger_stiffness) and perp(r) = (-r_y, r_x). The second
// term is the squeeze's: contact forces that point towards the mass centre (r . f < 0) make a
// negative rotational stiffness |sum r . f|, of the order of the squeeze times the contacts'
// distance, which the servos must overcome. The grasp is statically stable when H is positive
// definite.
//
// The servo gains are those of the physics replay (planner/physics.hpp): Kp_j = w^2 M_H,jj with
// M_H the finger's joint-space inertia with every joint at zero (the stretched finger, where each
// diagonal entry is largest), so that they do not depend on the configuration.
#pragma once

#include "core/kinematics.hpp"
#include "core/model.hpp"

#include <Eigen/Core>

#include <vector>

namespace regrasp {

// Kp of every joint of `finger` for tracking natural frequency w (rad/s): w^2 M_H,jj(q = 0).
FingerVec servo_stiffness(const Finger& finger, double w);

struct GraspStiffness {
  bool evaluable = false;       // planar, every contact reachable and J_i invertible
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();        // d^2 V / d x_O^2 (x, y, phi)
  Eigen::Matrix3d H_servo = Eigen::Matrix3d::Zero();  // the servo part sum A_i^T Kp_i A_i
  double squeeze_term = 0.0;    // sum_i r_i . f_i (N m / rad)
  // Smallest eigenvalue of D H D and of D H_servo D, D = diag(1, 1, 1 / L) with L the object's
  // characteristic length (so that both are in N / m), and their ratio: 1 when the forces cost
  // nothing, 0 at the stability limit, negative when the grasp is unstable.
  double min_eigenvalue = 0.0;
  double servo_min_eigenvalue = 0.0;
  double ratio = 0.0;
};

// `forces`: contact force on the object at each contact (U, stacked c per contact, the layout of
// f_C); `w`: the servos' natural frequency (rad/s).
GraspStiffness grasp_stiffness(const Scene& scene, const Pose& pose,
                               const std::vector<Contact>& contacts,
                               const Eigen::Ref<const Eigen::VectorXd>& forces, double w);

}  // namespace regrasp
