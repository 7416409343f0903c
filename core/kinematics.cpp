// Finger kinematics and per-finger dynamics terms; formulas in kinematics.hpp.
#include "core/kinematics.hpp"

#include "core/constants.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <utility>

namespace regrasp {

namespace {
// Rotation by angle q about the unit axis a from cos q and sin q (Rodrigues):
//   R = cos q I + sin q [a]x + (1 - cos q) a a^T.
Mat3 axis_rotation(const Vec3& a, double q) {
  const double c = std::cos(q), s = std::sin(q), t = 1.0 - c;
  Mat3 R;
  R << c + t * a.x() * a.x(), t * a.x() * a.y() - s * a.z(), t * a.x() * a.z() + s * a.y(),
       t * a.x() * a.y() + s * a.z(), c + t * a.y() * a.y(), t * a.y() * a.z() - s * a.x(),
       t * a.x() * a.z() - s * a.y(), t * a.y() * a.z() + s * a.x(), c + t * a.z() * a.z();
  return R;
}
}  // namespace

void forward_kinematics(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                        FingerKinematics& fk) {
  // R_UL(i) = R_UL(i-1) Rot(axis_i, q_i): a rotation about the world axis z_i = R axis_i applied
  // after R equals the same rotation about axis_i applied before it.
  const int d = finger.dofs();
  Mat3 R = finger.base_rotation.toRotationMatrix();
  Vec3 p = finger.base_position;
  for (int i = 0; i < d; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const SpatialJoint& jt = finger.joints[s];
    p.noalias() += R * jt.origin;
    fk.joint_origin[s] = p;
    fk.joint_axis[s].noalias() = R * jt.axis;
    const Mat3 R_prev = R;
    R.noalias() = R_prev * axis_rotation(jt.axis, q[i]);
    fk.link_rotation[s] = R;
    fk.link_com[s].noalias() = p + R * finger.links[s].com;
  }
  fk.tip.noalias() = p + R * finger.tip;
  fk.J.setZero();
  for (int i = 0; i < d; ++i) {
    const auto s = static_cast<std::size_t>(i);
    fk.J.col(i) = fk.joint_axis[s].cross(fk.tip - fk.joint_origin[s]);
  }
}

Vec3 fingertip(const Finger& finger, const Eigen::Ref<const FingerVec>& q) {
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  return fk.tip;
}

namespace {
// Linear Jacobian of point p on link L (columns 0..L, the rest zero).
FingerMat point_jacobian(const FingerKinematics& fk, const Vec3& p, int L) {
  FingerMat Jv = FingerMat::Zero();
  for (int i = 0; i <= L; ++i)
    Jv.col(i) = fk.joint_axis[static_cast<std::size_t>(i)].cross(p - fk.joint_origin[static_cast<std::size_t>(i)]);
  return Jv;
}

// Adds link L's share of M_H (eq. 2): m Jv^T Jv + Jw^T (R I R^T) Jw with Jw = [z_0 .. z_L, 0] and
// Jv the point Jacobian of the link's com; only the (L+1) x (L+1) block is non-zero.
void add_link_inertia(const Finger& finger, const FingerKinematics& fk, int L, const FingerMat& Jv,
                      FingerMat& M) {
  const auto l = static_cast<std::size_t>(L);
  const SpatialLink& link = finger.links[l];
  const Mat3& R = fk.link_rotation[l];
  std::array<Vec3, kMaxFingerDofs> z_L;  // joint axes in the link frame: R^T z_i
  for (int i = 0; i <= L; ++i)
    z_L[static_cast<std::size_t>(i)].noalias() = R.transpose() * fk.joint_axis[static_cast<std::size_t>(i)];
  for (int b = 0; b <= L; ++b) {
    const Vec3 Izb = link.inertia * z_L[static_cast<std::size_t>(b)];
    for (int a = 0; a <= b; ++a) {
      const double m_ab = link.mass * Jv.col(a).dot(Jv.col(b)) + z_L[static_cast<std::size_t>(a)].dot(Izb);
      M(a, b) += m_ab;
      if (a != b) M(b, a) += m_ab;
    }
  }
}

// Adds d^2 (w . p) / dq^2 for point p on link L with point Jacobian Jv (columns z_b x (p - o_b)):
// H_ab = w . z_a x (z_b x (p - o_b)) = w . z_a x Jv_b for a <= b <= L.
void add_point_hessian(const FingerKinematics& fk, const FingerMat& Jv, int L, const Vec3& w, FingerMat& H) {
  for (int i = 0; i <= L; ++i) {
    const Vec3 wz = fk.joint_axis[static_cast<std::size_t>(i)].cross(w);  // w . (z x v) = -(z x w) . v
    for (int j = i; j <= L; ++j) {
      const double h = -wz.dot(Jv.col(j));
      H(i, j) += h;
      if (i != j) H(j, i) += h;
    }
  }
}
}  // namespace

FingerMat finger_inertia(const Finger& finger, const FingerKinematics& fk) {
  FingerMat M = FingerMat::Zero();
  for (int L = 0; L < finger.dofs(); ++L)
    add_link_inertia(finger, fk, L, point_jacobian(fk, fk.link_com[static_cast<std::size_t>(L)], L), M);
  return M;
}

FingerVec finger_gravity(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity) {
  FingerVec g = FingerVec::Zero();
  for (int L = 0; L < finger.dofs(); ++L) {
    const auto l = static_cast<std::size_t>(L);
    g.noalias() -= finger.links[l].mass * (point_jacobian(fk, fk.link_com[l], L).transpose() * gravity);
  }
  return g;
}

FingerMat finger_stiffness(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity,
                           const Vec3& f_tip) {
  FingerMat H = FingerMat::Zero();
  const int d = finger.dofs();
  for (int L = 0; L < d; ++L) {
    const auto l = static_cast<std::size_t>(L);
    add_point_hessian(fk, point_jacobian(fk, fk.link_com[l], L), L, -finger.links[l].mass * gravity, H);
  }
  add_point_hessian(fk, fk.J, d - 1, f_tip, H);
  return H;
}

void finger_dynamics(const Finger& finger, const FingerKinematics& fk, const Vec3& gravity,
                     const Vec3* f_tip, FingerDynamics& out) {
  const int d = finger.dofs();
  out.M_H.setZero();
  out.g_H.setZero();
  out.K.setZero();
  for (int L = 0; L < d; ++L) {
    const auto l = static_cast<std::size_t>(L);
    const FingerMat Jv = point_jacobian(fk, fk.link_com[l], L);
    add_link_inertia(finger, fk, L, Jv, out.M_H);
    out.g_H.noalias() -= finger.links[l].mass * (Jv.transpose() * gravity);
    if (f_tip) add_point_hessian(fk, Jv, L, -finger.links[l].mass * gravity, out.K);
  }
  if (f_tip) add_point_hessian(fk, fk.J, d - 1, *f_tip, out.K);
}

FingerVec finger_coriolis(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                          const Eigen::Ref<const FingerVec>& qd) {
  // Recursive Newton-Euler in U with qdd = 0 and no gravity: the torques are h_H(q, qd).
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  const int d = finger.dofs();
  std::array<Vec3, kMaxFingerDofs> w{}, wd{}, a_com{};
  Vec3 w_prev = Vec3::Zero(), wd_prev = Vec3::Zero(), a_prev = Vec3::Zero();  // a at previous origin
  Vec3 o_prev = finger.base_position;
  for (int i = 0; i < d; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Vec3& z = fk.joint_axis[s];
    const Vec3& o = fk.joint_origin[s];
    // Acceleration of this joint's origin (rigidly attached to the previous link).
    const Vec3 r = o - o_prev;
    const Vec3 a_o = a_prev + wd_prev.cross(r) + w_prev.cross(w_prev.cross(r));
    w[s] = w_prev + qd[i] * z;
    wd[s] = wd_prev + w_prev.cross(qd[i] * z);
    const Vec3 rc = fk.link_com[s] - o;
    a_com[s] = a_o + wd[s].cross(rc) + w[s].cross(w[s].cross(rc));
    w_prev = w[s];
    wd_prev = wd[s];
    a_prev = a_o;
    o_prev = o;
  }
  // Backward pass: forces and moments about each joint origin.
  FingerVec tau = FingerVec::Zero();
  Vec3 f_next = Vec3::Zero(), n_next = Vec3::Zero();  // force/moment exerted on link i+1 by link i
  for (int i = d - 1; i >= 0; --i) {
    const auto s = static_cast<std::size_t>(i);
    const SpatialLink& link = finger.links[s];
    const Mat3 I_U = fk.link_rotation[s] * link.inertia * fk.link_rotation[s].transpose();
    const Vec3 F = link.mass * a_com[s];
    const Vec3 Nc = I_U * wd[s] + w[s].cross(I_U * w[s]);
    const Vec3& o = fk.joint_origin[s];
    const Vec3 f = F + f_next;
    Vec3 n = Nc + (fk.link_com[s] - o).cross(F) + n_next;
    if (i + 1 < d) n += (fk.joint_origin[s + 1] - o).cross(f_next);
    tau[i] = n.dot(fk.joint_axis[s]);
    f_next = f;
    n_next = n;
  }
  return tau;
}

Vec3 fingertip_bias_acceleration(const Finger& finger, const Eigen::Ref<const FingerVec>& q,
                                 const Eigen::Ref<const FingerVec>& qd) {
  // Jdot qd = sum_ij qd_i qd_j d^2 p / dq_i dq_j.
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  const int d = finger.dofs();
  Vec3 acc = Vec3::Zero();
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < d; ++j) {
      const auto a = static_cast<std::size_t>(std::min(i, j)), b = static_cast<std::size_t>(std::max(i, j));
      acc += qd[i] * qd[j] * fk.joint_axis[a].cross(fk.joint_axis[b].cross(fk.tip - fk.joint_origin[b]));
    }
  return acc;
}

namespace {
IkStatus planar_ik(const Finger& f, const Vec3& tip_U, FingerVec& q) {
  const double l1 = f.planar_links[0].length, l2 = f.planar_links[1].length;
  const double c = std::cos(f.base_angle), s = std::sin(f.base_angle);
  const Vec2 d_U = tip_U.head<2>() - f.base;
  const Vec2 d(c * d_U.x() + s * d_U.y(), -s * d_U.x() + c * d_U.y());  // in the base frame
  const double r2 = d.squaredNorm();
  double c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
  if (!std::isfinite(c2) || std::abs(c2) > 1.0 + kIkReachTolerance) return IkStatus::Unreachable;
  c2 = std::clamp(c2, -1.0, 1.0);
  const double q2 = (f.elbow >= 0 ? 1.0 : -1.0) * std::acos(c2);
  const double q1 = std::atan2(d.y(), d.x()) - std::atan2(l2 * std::sin(q2), l1 + l2 * std::cos(q2));
  q = FingerVec(q1, q2, 0.0);
  return IkStatus::Ok;
}

IkStatus spatial_ik(const Finger& f, const Vec3& tip_U, FingerVec& q, bool warm, FingerKinematics& fk_out) {
  if (!warm) q = f.q_seed;
  // Damped Newton (Levenberg-Marquardt with a fixed small damping near convergence). `fk` always
  // holds the kinematics at q; the trial buffer is swapped in when a step is accepted.
  FingerKinematics buffer;
  FingerKinematics* fk = &fk_out;
  FingerKinematics* trial = &buffer;
  double lambda = 1e-6;
  forward_kinematics(f, q, *fk);
  Vec3 err = tip_U - fk->tip;
  double e2 = err.squaredNorm();
  for (int it = 0; it < kIkMaxIterations; ++it) {
    if (std::sqrt(e2) < kIkResidualTolerance) break;
    const FingerMat A = fk->J.transpose() * fk->J + lambda * FingerMat::Identity();
    const FingerVec step = A.fullPivLu().solve(fk->J.transpose() * err);
    const FingerVec q_try = q + step;
    forward_kinematics(f, q_try, *trial);
    const Vec3 err_try = tip_U - trial->tip;
    if (err_try.squaredNorm() < e2) {
      q = q_try;
      std::swap(fk, trial);
      err = err_try;
      e2 = err.squaredNorm();
      lambda = std::max(lambda * 0.1, 1e-12);
    } else {
      lambda *= 10.0;
      if (lambda > 1e6) break;
    }
  }
  if (fk != &fk_out) fk_out = *fk;
  return std::sqrt(e2) < kIkResidualTolerance ? IkStatus::Ok : IkStatus::Unreachable;
}
}  // namespace

IkStatus inverse_kinematics(const Finger& finger, int dimension, const Vec3& tip_U, FingerVec& q,
                            bool warm) {
  FingerKinematics fk;
  return inverse_kinematics(finger, dimension, tip_U, q, warm, fk);
}

IkStatus inverse_kinematics(const Finger& finger, int dimension, const Vec3& tip_U, FingerVec& q,
                            bool warm, FingerKinematics& fk) {
  if (dimension == 2) {
    const IkStatus st = planar_ik(finger, tip_U, q);
    if (st == IkStatus::Ok) forward_kinematics(finger, q, fk);
    return st;
  }
  return spatial_ik(finger, tip_U, q, warm, fk);
}

double nearest_turn(double angle, double reference) {
  const double turn = 2.0 * kPi;
  return angle + turn * std::round((reference - angle) / turn);
}

}  // namespace regrasp
