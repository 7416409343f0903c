#include "core/stiffness.hpp"

#include "core/contact.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <cmath>

namespace regrasp {

FingerVec servo_stiffness(const Finger& finger, double w) {
  FingerKinematics fk;
  forward_kinematics(finger, FingerVec::Zero(), fk);
  const FingerMat M = finger_inertia(finger, fk);
  FingerVec kp = FingerVec::Zero();
  for (int j = 0; j < finger.dofs(); ++j) kp[j] = w * w * M(j, j);
  return kp;
}

GraspStiffness grasp_stiffness(const Scene& scene, const Pose& pose,
                               const std::vector<Contact>& contacts,
                               const Eigen::Ref<const Eigen::VectorXd>& forces, double w) {
  GraspStiffness s;
  const int k = static_cast<int>(contacts.size());
  if (scene.dimension != 2 || forces.size() != 2 * k || !(w > 0.0) || !forces.allFinite()) return s;
  const Eigen::Matrix2d R = pose.R.topLeftCorner<2, 2>();
  for (int i = 0; i < k; ++i) {
    const Contact& c = contacts[static_cast<std::size_t>(i)];
    if (c.finger < 0 || c.finger >= static_cast<int>(scene.fingers.size())) return s;
    const Finger& f = scene.fingers[static_cast<std::size_t>(c.finger)];
    if (f.dofs() != 2) return s;
    const Eigen::Vector2d r = R * c.p_OC.head<2>();
    const Vec3 tip(pose.position.x() + r.x(), pose.position.y() + r.y(), 0.0);
    FingerVec q = FingerVec::Zero();
    FingerKinematics fk;
    if (inverse_kinematics(f, 2, tip, q, false, fk) != IkStatus::Ok) return s;
    const Eigen::Matrix2d J = fk.J.topLeftCorner<2, 2>();
    Eigen::FullPivLU<Eigen::Matrix2d> lu(J);
    if (!lu.isInvertible()) return s;
    // d tip / d x_O = [I, perp(r)].
    Eigen::Matrix<double, 2, 3> B;
    B << 1.0, 0.0, -r.y(), 0.0, 1.0, r.x();
    const Eigen::Matrix<double, 2, 3> A = lu.solve(B);
    const Eigen::Vector2d fi = forces.segment<2>(2 * i);
    const FingerMat K = finger_stiffness(f, fk, scene.gravity, Vec3(fi.x(), fi.y(), 0.0));
    const FingerVec kp = servo_stiffness(f, w);
    const Eigen::Matrix2d Kp = kp.head<2>().asDiagonal();
    s.H_servo += A.transpose() * Kp * A;
    s.H += A.transpose() * (Kp + K.topLeftCorner<2, 2>()) * A;
    s.squeeze_term += r.dot(fi);
  }
  s.H(2, 2) += s.squeeze_term;
  const double L = characteristic_length(scene.object.shape, scene.dimension);
  const Eigen::Vector3d d(1.0, 1.0, 1.0 / L);
  auto min_eig = [&](const Eigen::Matrix3d& M) {
    const Eigen::Matrix3d Ms = d.asDiagonal() * (0.5 * (M + M.transpose())) * d.asDiagonal();
    return Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(Ms, Eigen::EigenvaluesOnly).eigenvalues()[0];
  };
  s.min_eigenvalue = min_eig(s.H);
  s.servo_min_eigenvalue = min_eig(s.H_servo);
  if (!(s.servo_min_eigenvalue > 0.0) || !std::isfinite(s.min_eigenvalue)) return s;
  s.ratio = s.min_eigenvalue / s.servo_min_eigenvalue;
  s.evaluable = true;
  return s;
}

}  // namespace regrasp
