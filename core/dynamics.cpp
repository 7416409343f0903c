// Grasp and system matrices, eq. (1)-(9); G = d g_sys / d x_O (MODEL.md). Formulas in dynamics.hpp.
#include "core/dynamics.hpp"

#include <Eigen/Cholesky>

#include <cmath>

namespace regrasp {

namespace {
using FingerBlock = BoundedMat<kMaxFingerDofs, kMaxFingerDofs>;

Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}
}  // namespace

std::string EvalStatus::message() const {
  const std::string where = contact >= 0 ? " (contact " + std::to_string(contact) + ")" : "";
  switch (code) {
    case EvalCode::Ok: return "ok";
    case EvalCode::BadGrasp: return "invalid grasp" + where;
    case EvalCode::Unreachable: return "contact point unreachable by its finger" + where;
    case EvalCode::SingularJacobian: return "finger Jacobian J is singular (stretched or folded finger)" + where;
    case EvalCode::DegenerateGrasp: return "grasp matrix W is rank deficient: the contacts cannot balance every wrench";
    case EvalCode::SingularSystem: return "system inertia M_sys (eq. 6) is singular";
  }
  return "unknown status";
}

Workspace::Workspace() = default;

Vec3 contact_offset(const Scene& scene, const Pose& pose, const Vec3& p_OC) {
  if (scene.dimension == 2) return Vec3(pose.R(0, 0) * p_OC.x() + pose.R(0, 1) * p_OC.y(),
                                        pose.R(1, 0) * p_OC.x() + pose.R(1, 1) * p_OC.y(), 0.0);
  return pose.R * p_OC;
}

EvalStatus prepare(const Scene& scene, const Grasp& grasp, Workspace& ws) {
  ws.n = scene.pose_dim();
  ws.c = scene.contact_dim();
  ws.k = static_cast<int>(grasp.contacts.size());
  ws.nj = ws.c * ws.k;
  if (ws.k < 1 || ws.k > kMaxContacts) return {EvalCode::BadGrasp, -1};
  for (int i = 0; i < ws.k; ++i) {
    const int f = grasp.contacts[static_cast<std::size_t>(i)].finger;
    if (f < 0 || f >= static_cast<int>(scene.fingers.size())) return {EvalCode::BadGrasp, i};
    if (scene.fingers[static_cast<std::size_t>(f)].dofs() != ws.c) return {EvalCode::BadGrasp, i};
    for (int j = 0; j < i; ++j)
      if (grasp.contacts[static_cast<std::size_t>(j)].finger == f) return {EvalCode::BadGrasp, i};
  }
  if (ws.nj < ws.n) return {EvalCode::DegenerateGrasp, -1};
  ws.WOt.setZero(ws.nj, ws.n);
  ws.J.setZero(ws.nj, ws.nj);
  ws.M_H.setZero(ws.nj, ws.nj);
  ws.M_O.setZero(ws.n, ws.n);
  ws.g_O.setZero(ws.n);
  ws.W_pinv.setZero(ws.nj, ws.n);
  ws.E.setZero(ws.nj, ws.nj - ws.n);
  ws.M_sys.setZero(ws.nj, ws.nj);
  ws.g_sys.setZero(ws.nj);
  ws.Lambda_O.setZero(ws.n, ws.nj);
  ws.G.setZero(ws.nj, ws.n);
  ws.f_O.setZero(ws.nj);
  ws.dtheta_dx.setZero(ws.nj, ws.n);
  return {};
}

namespace {
// IK, fingertip Jacobians and W_O^T (eq. 1), with the rank checks of J and W.
EvalStatus kinematics_and_grasp(const Scene& scene, const Grasp& grasp, Workspace& ws, bool warm) {
  const int c = ws.c, n = ws.n;
  for (int i = 0; i < ws.k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Contact& ct = grasp.contacts[s];
    const Finger& finger = scene.fingers[static_cast<std::size_t>(ct.finger)];
    ws.a[s] = contact_offset(scene, grasp.pose, ct.p_OC);
    const Vec3 target = grasp.pose.position + ws.a[s];
    if (inverse_kinematics(finger, scene.dimension, target, ws.q[s], warm) != IkStatus::Ok)
      return {EvalCode::Unreachable, i};
    forward_kinematics(finger, ws.q[s], ws.fk[s]);
    ws.lu_finger.compute(ws.fk[s].J.topLeftCorner(c, c));
    ws.lu_finger.setThreshold(kJacobianRankTolerance);
    if (!ws.lu_finger.isInvertible()) return {EvalCode::SingularJacobian, i};
    ws.J.block(c * i, c * i, c, c) = ws.fk[s].J.topLeftCorner(c, c);
    // dtheta/dx_O = J^-1 W_O^T, block by block.
    auto rows = ws.WOt.block(c * i, 0, c, n);
    if (scene.dimension == 2) {
      rows << 1, 0, -ws.a[s].y(), 0, 1, ws.a[s].x();
    } else {
      rows.leftCols(3).setIdentity();
      rows.rightCols(3) = -skew(ws.a[s]);
    }
    ws.dtheta_dx.block(c * i, 0, c, n) = ws.lu_finger.solve(rows);
  }
  // W^T = W_O^T = Q R P^T (column-pivoted Householder QR), rank-revealing.
  ws.qr_W.compute(ws.WOt);
  ws.qr_W.setThreshold(kGraspRankTolerance);
  if (ws.qr_W.rank() < n) return {EvalCode::DegenerateGrasp, -1};
  ws.Q = ws.qr_W.householderQ();
  ws.E = ws.Q.rightCols(ws.nj - n);
  // W# = W^T (W W^T)^-1 = Q_1 R_1^-T P^T.
  ws.Rinv_T = ws.qr_W.colsPermutation().transpose().toDenseMatrix().template cast<double>();
  ws.qr_W.matrixR().topLeftCorner(n, n).template triangularView<Eigen::Upper>().transpose().solveInPlace(ws.Rinv_T);
  ws.W_pinv.noalias() = ws.Q.leftCols(n) * ws.Rinv_T;
  return {};
}
}  // namespace

EvalStatus evaluate_dynamics(const Scene& scene, const Grasp& grasp, Workspace& ws, bool with_G,
                             bool warm) {
  if (EvalStatus st = prepare(scene, grasp, ws); !st.ok()) return st;
  if (EvalStatus st = kinematics_and_grasp(scene, grasp, ws, warm); !st.ok()) return st;
  const int c = ws.c, n = ws.n;
  const Object& obj = scene.object;

  // (3): M_O and g_O = -m [gravity; 0].
  if (scene.dimension == 2) {
    ws.M_O.diagonal() << obj.mass, obj.mass, obj.inertia_planar;
    ws.g_O << -obj.mass * scene.gravity.x(), -obj.mass * scene.gravity.y(), 0.0;
  } else {
    ws.M_O.topLeftCorner(3, 3) = obj.mass * Mat3::Identity();
    ws.M_O.bottomRightCorner(3, 3) = grasp.pose.R * obj.inertia * grasp.pose.R.transpose();
    ws.g_O.head(3) = -obj.mass * scene.gravity;
    ws.g_O.tail(3).setZero();
  }
  ws.f_O.noalias() = ws.W_pinv * ws.g_O;

  // (2), (6): M_sys = [M_H J^-1 W_O^T + J^T W# M_O, J^T E], g_sys = g_H + J^T W# g_O.
  for (int i = 0; i < ws.k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Finger& finger = scene.fingers[static_cast<std::size_t>(grasp.contacts[s].finger)];
    const FingerMat MH = finger_inertia(finger, ws.fk[s]);
    const FingerVec gH = finger_gravity(finger, ws.fk[s], scene.gravity);
    const auto Jk = ws.fk[s].J.topLeftCorner(c, c);
    ws.M_H.block(c * i, c * i, c, c) = MH.topLeftCorner(c, c);
    ws.M_sys.block(c * i, 0, c, n).noalias() =
        MH.topLeftCorner(c, c) * ws.dtheta_dx.block(c * i, 0, c, n) +
        Jk.transpose() * (ws.W_pinv.block(c * i, 0, c, n) * ws.M_O);
    ws.M_sys.block(c * i, n, c, ws.nj - n).noalias() = Jk.transpose() * ws.E.block(c * i, 0, c, ws.nj - n);
    ws.g_sys.segment(c * i, c).noalias() = gH.head(c) + Jk.transpose() * ws.f_O.segment(c * i, c);
  }

  // (7)-(8): Lambda_O = first n rows of M_sys^-1, via a rank-revealing LU.
  ws.lu_sys.compute(ws.M_sys);
  ws.lu_sys.setThreshold(kSystemRankTolerance);
  if (!ws.lu_sys.isInvertible()) return {EvalCode::SingularSystem, -1};
  ws.M_sys_inv = ws.lu_sys.inverse();
  ws.Lambda_O = ws.M_sys_inv.topRows(n);

  if (!with_G) return {};

  // G = d g_sys / d x_O = K dtheta/dx + J^T (dW#/dx) g_O, with K = blockdiag d^2/dq^2 [V + f_O . tip]
  // and dW# g_O = dW^T y - W# (dW f_O + W dW^T y), y = (W W^T)^-1 g_O. Only the rotation components
  // of x_O move W (through a_k = R p_OC_k: da_k/dphi_i = e_i x a_k, planar [-a_y, a_x]).
  for (int i = 0; i < ws.k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Finger& finger = scene.fingers[static_cast<std::size_t>(grasp.contacts[s].finger)];
    Vec3 f_tip = Vec3::Zero();
    f_tip.head(c) = ws.f_O.segment(c * i, c);
    const FingerMat K = finger_stiffness(finger, ws.fk[s], scene.gravity, f_tip);
    ws.G.block(c * i, 0, c, n).noalias() = K.topLeftCorner(c, c) * ws.dtheta_dx.block(c * i, 0, c, n);
  }
  ws.WWt.noalias() = ws.WOt.transpose() * ws.WOt;
  ws.y = ws.WWt.llt().solve(ws.g_O);
  const int rot0 = scene.dimension == 2 ? 2 : 3;
  for (int j = rot0; j < n; ++j) {
    // u = dW_O^T y, v = dW f_O + W u.
    ws.u.setZero(ws.nj);
    ws.v.setZero(n);
    for (int i = 0; i < ws.k; ++i) {
      const auto s = static_cast<std::size_t>(i);
      const Vec3& a = ws.a[s];
      if (scene.dimension == 2) {
        // d rows / dphi = [[0, 0, -a_x], [0, 0, -a_y]].
        ws.u.segment(c * i, 2) = -ws.y[2] * a.head<2>();
        ws.v[2] += -a.head<2>().dot(ws.f_O.segment(c * i, 2));
      } else {
        const Vec3 b = Vec3::Unit(j - 3).cross(a);  // d a / d phi_j
        // d rows / dphi_j = [0, -[b]x].
        ws.u.segment(c * i, 3) = -b.cross(Vec3(ws.y.tail<3>()));
        ws.v.tail(3) += b.cross(Vec3(ws.f_O.segment(c * i, 3)));
      }
    }
    ws.v.noalias() += ws.WOt.transpose() * ws.u;
    ws.u.noalias() -= ws.W_pinv * ws.v;  // u is now (dW#/dphi_j) g_O
    for (int i = 0; i < ws.k; ++i) {
      const auto s = static_cast<std::size_t>(i);
      ws.G.block(c * i, j, c, 1).noalias() +=
          ws.fk[s].J.topLeftCorner(c, c).transpose() * ws.u.segment(c * i, c);
    }
  }
  return {};
}

EvalStatus system_gravity(const Scene& scene, const Grasp& grasp, Workspace& ws, VecJ& g_sys) {
  EvalStatus st = evaluate_dynamics(scene, grasp, ws, /*with_G=*/false);
  if (st.ok()) g_sys = ws.g_sys;
  return st;
}

}  // namespace regrasp
