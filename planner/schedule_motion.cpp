// The object's rotation profile phi(t) and the kinematic closure of the fingers that follow it:
// joint states from the contacts (planner/schedule.hpp RotationProfile, offset_joint_state,
// contact_joint_state; core/MODEL.md frames and signs).
#include "planner/schedule.hpp"

#include "core/constants.hpp"
#include "core/dynamics.hpp"
#include "core/kinematics.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>

namespace regrasp::planner {
namespace {

// s(u) = 10u^3 - 15u^4 + 6u^5 and its derivatives in u.
double quintic(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double quintic_d(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double quintic_dd(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }

// z x a for a planar vector a.
Vec3 perp(const Vec3& a) { return Vec3(-a.y(), a.x(), 0.0); }

// Whether the finger's 2x2 (planar) Jacobian is regular (same relative threshold as
// core/dynamics.hpp). !(s1 < tol s0) rather than s1 >= tol s0: a NaN s1 passes, as it always did.
bool well_conditioned(const Eigen::Matrix2d& Jp) {
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(Jp);
  const auto s = svd.singularValues();
  return s(0) > 0.0 && !(s(1) < kJacobianRankTolerance * s(0));
}

// Solves the finger's 2x2 system J x = b; false when J is singular or x is not finite.
bool solve_finger(const FingerMat& J, const Vec3& b, Vec3& x) {
  const Eigen::Matrix2d Jp = J.topLeftCorner<2, 2>();
  if (!well_conditioned(Jp)) return false;
  x.setZero();
  x.head<2>() = Jp.fullPivLu().solve(b.head<2>());
  return x.allFinite();
}

}  // namespace

RotationProfile::RotationProfile(const Motion& motion)
    : start_(motion.start), rotate_(motion.rotate), duration_(motion.duration) {}

double RotationProfile::angle(double t) const {
  const double u = std::clamp(t / duration_, 0.0, 1.0);
  return rotate_ * quintic(u);
}
double RotationProfile::rate(double t) const {
  const double u = std::clamp(t / duration_, 0.0, 1.0);
  return rotate_ * quintic_d(u) / duration_;
}
double RotationProfile::acceleration(double t) const {
  const double u = std::clamp(t / duration_, 0.0, 1.0);
  return rotate_ * quintic_dd(u) / (duration_ * duration_);
}

double RotationProfile::time_at(double magnitude) const {
  const double total = std::abs(rotate_);
  if (magnitude <= 0.0) return 0.0;
  if (magnitude >= total) return duration_;
  const double target = magnitude / total;
  double lo = 0.0, hi = 1.0;
  for (int i = 0; i < 200 && hi - lo > 1e-16; ++i) {
    const double mid = 0.5 * (lo + hi);
    (quintic(mid) < target ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi) * duration_;
}

Pose RotationProfile::pose(double t) const {
  return Pose::planar(start_.position.x(), start_.position.y(), start_.phi + angle(t));
}
Eigen::Vector3d RotationProfile::velocity(double t) const { return Eigen::Vector3d(0.0, 0.0, rate(t)); }
Eigen::Vector3d RotationProfile::acceleration_vector(double t) const {
  return Eigen::Vector3d(0.0, 0.0, acceleration(t));
}
Pose RotationProfile::pose_at_angle(double magnitude) const {
  const double signed_angle = rotate_ >= 0.0 ? magnitude : -magnitude;
  return Pose::planar(start_.position.x(), start_.position.y(), start_.phi + signed_angle);
}

bool offset_joint_state(const Scene& scene, const RotationProfile& profile, int finger,
                        const Vec3& p_OC, const Vec3& n_out_O, double d, double dd, double ddd,
                        double t, JointState& out) {
  const Finger& f = scene.fingers[static_cast<std::size_t>(finger)];
  const Pose pose = profile.pose(t);
  const double w = profile.rate(t);
  const double wd = profile.acceleration(t);
  const Mat3& R = pose.R;
  // Tip at p_O + R (r + d n): relative velocity dd R n, relative acceleration ddd R n.
  const Vec3 r = p_OC + d * n_out_O;
  const Vec3 a = R * r;
  const Vec3 nU = R * n_out_O;
  const Vec3 tip = pose.position + a;
  // v = w z x a + dd nU;  A = wd z x a - w^2 a + 2 w dd z x nU + ddd nU.
  const Vec3 v = w * perp(a) + dd * nU;
  const Vec3 A = wd * perp(a) - w * w * a + 2.0 * w * dd * perp(nU) + ddd * nU;
  FingerVec q = FingerVec::Zero();
  if (inverse_kinematics(f, scene.dimension, tip, q) != IkStatus::Ok) return false;
  FingerKinematics fk;
  forward_kinematics(f, q, fk);
  Vec3 qd, qdd;
  if (!solve_finger(fk.J, v, qd)) return false;
  const Vec3 bias = fingertip_bias_acceleration(f, q, qd);
  if (!solve_finger(fk.J, A - bias, qdd)) return false;
  out.q = q;
  out.qd = qd;
  out.qdd = qdd;
  return true;
}

bool contact_joint_state(const Scene& scene, const RotationProfile& profile, const Contact& contact,
                         double t, JointState& out) {
  return offset_joint_state(scene, profile, contact.finger, contact.p_OC, Vec3::Zero(), 0.0, 0.0,
                            0.0, t, out);
}

bool contact_joint_angles(const Scene& scene, const RotationProfile& profile, const Contact& contact, double t,
                          FingerVec& q) {
  // offset_joint_state's tip with d = 0 and n_out = 0, term by term (p_OC + 0 n is p_OC + 0.0).
  const Finger& f = scene.fingers[static_cast<std::size_t>(contact.finger)];
  const Pose pose = profile.pose(t);
  const Mat3& R = pose.R;
  const Vec3 r = contact.p_OC + 0.0 * Vec3::Zero();
  const Vec3 a = R * r;
  const Vec3 tip = pose.position + a;
  FingerVec angles = FingerVec::Zero();
  if (inverse_kinematics(f, scene.dimension, tip, angles) != IkStatus::Ok) return false;
  FingerKinematics fk;
  forward_kinematics(f, angles, fk);
  if (!well_conditioned(fk.J.topLeftCorner<2, 2>())) return false;
  q = angles;
  return true;
}

}  // namespace regrasp::planner
