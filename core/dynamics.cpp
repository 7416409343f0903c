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
    case EvalCode::NoTimeScale:
      return "Lambda_O G is zero (no gravity?) or not finite: the time-normalised measure has no characteristic time";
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
// Compile-time sizes of one evaluation: N = dim x_O, C = contact dim, K = contacts, NJ = C K joints,
// NE = NJ - N = dim null W. The common grasps get fixed sizes (every product unrolled, no runtime
// size logic); Sizes<Dynamic, Dynamic, Dynamic> is the general path on the workspace's bounded
// types, so that one template serves both.
template <int N_, int C_, int K_>
struct Sizes {
  static constexpr bool kFixed = K_ != Eigen::Dynamic;
  static constexpr int N = N_, C = C_;
  static constexpr int NJ = kFixed ? C_ * K_ : Eigen::Dynamic;
  static constexpr int NE = kFixed ? C_ * K_ - N_ : Eigen::Dynamic;
  static constexpr int MaxN = kFixed ? N_ : kMaxPoseDim;
  static constexpr int MaxC = kFixed ? C_ : kMaxFingerDofs;
  static constexpr int MaxNJ = kFixed ? NJ : kMaxJoints;
  template <int R, int Co, int MR, int MC>
  using Mat = Eigen::Matrix<double, R, Co, Eigen::ColMajor, MR, MC>;
  using MatCC = Mat<C, C, MaxC, MaxC>;
  using MatNN = Mat<N, N, MaxN, MaxN>;
  using MatJN = Mat<NJ, N, MaxNJ, MaxN>;
  using MatJJ = Mat<NJ, NJ, MaxNJ, MaxNJ>;
  using VecN = Mat<N, 1, MaxN, 1>;
  using VecJ = Mat<NJ, 1, MaxNJ, 1>;
};
using GeneralSizes = Sizes<Eigen::Dynamic, Eigen::Dynamic, Eigen::Dynamic>;

// Triangular substitution written out for the tiny systems here (at most 18 unknowns, mostly 2-9):
// Eigen's general triangular kernels carry runtime-size and blocking overhead far above the
// arithmetic at these sizes. X <- T^-1 X for T lower (unit diagonal if `unit`) or upper.
template <class Tri, class Dst>
void solve_lower_in_place(const Tri& T, bool unit, Dst& X) {
  const Eigen::Index m = X.rows();
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      double s = X(i, j);
      for (Eigen::Index p = 0; p < i; ++p) s -= T(i, p) * X(p, j);
      X(i, j) = unit ? s : s / T(i, i);
    }
}
template <class Tri, class Dst>
void solve_upper_in_place(const Tri& T, Dst& X) {
  const Eigen::Index m = X.rows();
  for (Eigen::Index j = 0; j < X.cols(); ++j)
    for (Eigen::Index i = m - 1; i >= 0; --i) {
      double s = X(i, j);
      for (Eigen::Index p = i + 1; p < m; ++p) s -= T(i, p) * X(p, j);
      X(i, j) = s / T(i, i);
    }
}

// X = A^-1 B for an invertible A = P^-1 L U Q^-1 factorised by FullPivLU (what FullPivLU::solve
// computes at full rank).
template <class Lu, class Rhs, class Dst>
void lu_solve(const Lu& lu, const Rhs& B, Dst&& X) {
  X = lu.permutationP() * B;
  solve_lower_in_place(lu.matrixLU(), /*unit=*/true, X);
  solve_upper_in_place(lu.matrixLU(), X);
  X = lu.permutationQ() * X;
}

// The decompositions of one evaluation. The general path uses the workspace's own (so that
// ws.qr_W, ws.lu_sys and ws.lu_finger keep their meaning there); fixed sizes use local ones.
template <class S>
struct Factors {
  Eigen::FullPivLU<typename S::MatCC> lu_finger;
  Eigen::ColPivHouseholderQR<typename S::MatJN> qr_W;
  Eigen::FullPivLU<typename S::MatJJ> lu_sys;
};
template <>
struct Factors<GeneralSizes> {
  explicit Factors(Workspace& ws) : lu_finger(ws.lu_finger), qr_W(ws.qr_W), lu_sys(ws.lu_sys) {}
  Eigen::FullPivLU<GeneralSizes::MatCC>& lu_finger;
  Eigen::ColPivHouseholderQR<GeneralSizes::MatJN>& qr_W;
  Eigen::FullPivLU<GeneralSizes::MatJJ>& lu_sys;
};

// Eq. (1)-(9) and G for sizes S. Results are built in S-sized locals and published into the
// workspace's bounded members at the end.
template <class S>
EvalStatus evaluate_sized(const Scene& scene, const Grasp& grasp, Workspace& ws, bool with_G,
                          bool warm, Factors<S>& fac) {
  using MatCC = typename S::MatCC;
  constexpr int N = S::N, C = S::C, NE = S::NE;
  const int n = ws.n, c = ws.c, k = ws.k, nj = ws.nj, ne = nj - n;
  const bool planar = S::kFixed ? C == 2 : scene.dimension == 2;  // a constant on fixed paths
  const Object& obj = scene.object;
  const auto finger_of = [&](int i) -> const Finger& {
    return scene.fingers[static_cast<std::size_t>(grasp.contacts[static_cast<std::size_t>(i)].finger)];
  };
  const auto J_of = [&](int i) {  // J_k, c x c
    return ws.fk[static_cast<std::size_t>(i)].J.template topLeftCorner<C, C>(c, c);
  };

  // (1) IK, J_k (rank-revealing LU), W_O^T block rows and dtheta/dx_O = J^-1 W_O^T block by block.
  typename S::MatJN WOt, D;
  WOt.setZero(nj, n);
  D.resize(nj, n);
  for (int i = 0; i < k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Contact& ct = grasp.contacts[s];
    const Finger& finger = finger_of(i);
    ws.a[s] = contact_offset(scene, grasp.pose, ct.p_OC);
    const Vec3 target = grasp.pose.position + ws.a[s];
    if (inverse_kinematics(finger, scene.dimension, target, ws.q[s], warm, ws.fk[s]) != IkStatus::Ok)
      return {EvalCode::Unreachable, i};
    fac.lu_finger.compute(J_of(i));
    fac.lu_finger.setThreshold(kJacobianRankTolerance);
    if (!fac.lu_finger.isInvertible()) return {EvalCode::SingularJacobian, i};
    auto rows = WOt.template block<C, N>(c * i, 0, c, n);
    if (planar) {
      rows(0, 0) = 1.0;
      rows(1, 1) = 1.0;
      rows(0, 2) = -ws.a[s].y();
      rows(1, 2) = ws.a[s].x();
    } else {  // [I_3, -[a]x], coefficient-wise so that the planar instantiation compiles too
      const Mat3 minus_ax = -skew(ws.a[s]);
      for (int r = 0; r < 3; ++r) {
        rows(r, r) = 1.0;
        for (int col = 0; col < 3; ++col) rows(r, 3 + col) = minus_ax(r, col);
      }
    }
    auto Di = D.template middleRows<C>(c * i, c);
    lu_solve(fac.lu_finger, rows, Di);
  }

  // W^T = W_O^T = Q R P^T (column-pivoted Householder QR), rank-revealing; E = Q_2,
  // W# = W^T (W W^T)^-1 = Q_1 R_1^-T P^T.
  fac.qr_W.compute(WOt);
  fac.qr_W.setThreshold(kGraspRankTolerance);
  if (fac.qr_W.rank() < n) return {EvalCode::DegenerateGrasp, -1};
  typename S::MatJJ Q;
  Q.resize(nj, nj);
  fac.qr_W.householderQ().evalTo(Q);
  typename S::MatNN Rinv_T = fac.qr_W.colsPermutation().transpose().toDenseMatrix().template cast<double>();
  solve_lower_in_place(fac.qr_W.matrixR().template topLeftCorner<N, N>(n, n).transpose(), /*unit=*/false, Rinv_T);
  // Small fixed-size products are written as lazyProduct: Eigen would otherwise send those with
  // rows + cols + depth >= 20 to its blocked GEMM, which costs more than the arithmetic here.
  const typename S::MatJN W_pinv = Q.template leftCols<N>(n).lazyProduct(Rinv_T);
  const auto E = Q.template rightCols<NE>(ne);

  // (3): M_O and g_O = -m [gravity; 0].
  typename S::MatNN M_O;
  typename S::VecN g_O;
  M_O.setZero(n, n);
  g_O.setZero(n);
  if (planar) {
    M_O.diagonal() << obj.mass, obj.mass, obj.inertia_planar;
    g_O << -obj.mass * scene.gravity.x(), -obj.mass * scene.gravity.y(), 0.0;
  } else {
    M_O.template topLeftCorner<3, 3>(3, 3) = obj.mass * Mat3::Identity();
    M_O.template bottomRightCorner<3, 3>(3, 3) = grasp.pose.R * obj.inertia * grasp.pose.R.transpose();
    g_O.template head<3>(3) = -obj.mass * scene.gravity;
  }
  typename S::VecJ f_O;
  f_O.noalias() = W_pinv * g_O;

  // (2), (6): M_sys = [M_H J^-1 W_O^T + J^T W# M_O, J^T E], g_sys = g_H + J^T W# g_O; with G also
  // the per-finger stiffness K = d^2/dq^2 [V + f_O . tip] for G's first term K dtheta/dx.
  typename S::MatJJ M_H, M_sys;
  typename S::VecJ g_sys;
  typename S::MatJN G;
  M_H.setZero(nj, nj);
  M_sys.resize(nj, nj);
  g_sys.resize(nj);
  G.resize(nj, n);
  const typename S::MatJN WpMO = W_pinv.lazyProduct(M_O);
  for (int i = 0; i < k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    Vec3 f_tip = Vec3::Zero();
    f_tip.template head<C>(c) = f_O.template segment<C>(c * i, c);
    FingerDynamics fd;
    finger_dynamics(finger_of(i), ws.fk[s], scene.gravity, with_G ? &f_tip : nullptr, fd);
    const MatCC MH = fd.M_H.template topLeftCorner<C, C>(c, c);
    const MatCC Jt = J_of(i).transpose();
    const auto Di = D.template middleRows<C>(c * i, c);
    M_H.template block<C, C>(c * i, c * i, c, c) = MH;
    M_sys.template block<C, N>(c * i, 0, c, n).noalias() = MH * Di + Jt * WpMO.template middleRows<C>(c * i, c);
    M_sys.template block<C, NE>(c * i, n, c, ne).noalias() = Jt * E.template middleRows<C>(c * i, c);
    g_sys.template segment<C>(c * i, c).noalias() = fd.g_H.template head<C>(c) + Jt * f_O.template segment<C>(c * i, c);
    if (with_G) G.template middleRows<C>(c * i, c).noalias() = fd.K.template topLeftCorner<C, C>(c, c) * Di;
  }

  // (7)-(8): Lambda_O = first n rows of M_sys^-1, via a rank-revealing LU.
  fac.lu_sys.compute(M_sys);
  fac.lu_sys.setThreshold(kSystemRankTolerance);
  if (!fac.lu_sys.isInvertible()) return {EvalCode::SingularSystem, -1};
  typename S::MatJJ M_sys_inv;
  M_sys_inv.resize(nj, nj);
  lu_solve(fac.lu_sys, S::MatJJ::Identity(nj, nj), M_sys_inv);

  // G = d g_sys / d x_O = K dtheta/dx + J^T (dW#/dx) g_O, with
  // dW# g_O = dW^T y - W# (dW f_O + W dW^T y), y = (W W^T)^-1 g_O. Only the rotation components
  // of x_O move W (through a_k = R p_OC_k: da_k/dphi_i = e_i x a_k, planar [-a_y, a_x]).
  typename S::MatNN WWt;
  typename S::VecN y, v;
  typename S::VecJ u;
  if (with_G) {
    WWt = WOt.transpose().lazyProduct(WOt);
    y = WWt.llt().solve(g_O);
    const int rot0 = planar ? 2 : 3;
    for (int j = rot0; j < n; ++j) {
      // u = dW_O^T y, v = dW f_O + W u.
      u.resize(nj);
      v.setZero(n);
      for (int i = 0; i < k; ++i) {
        const Vec3& a = ws.a[static_cast<std::size_t>(i)];
        if (planar) {
          // d rows / dphi = [[0, 0, -a_x], [0, 0, -a_y]].
          u.template segment<2>(c * i, 2) = -y[2] * a.head<2>();
          v[2] += -a.head<2>().dot(f_O.template segment<2>(c * i, 2));
        } else {
          const Vec3 b = Vec3::Unit(j - 3).cross(a);  // d a / d phi_j
          // d rows / dphi_j = [0, -[b]x].
          u.template segment<3>(c * i, 3) = -b.cross(Vec3(y.template tail<3>(3)));
          v.template tail<3>(3) += b.cross(Vec3(f_O.template segment<3>(c * i, 3)));
        }
      }
      v += WOt.transpose().lazyProduct(u);
      u -= W_pinv.lazyProduct(v);  // u is now (dW#/dphi_j) g_O
      for (int i = 0; i < k; ++i)
        G.template block<C, 1>(c * i, j, c, 1).noalias() += J_of(i).transpose() * u.template segment<C>(c * i, c);
    }
  }

  // Publish.
  ws.WOt = WOt;
  ws.dtheta_dx = D;
  ws.Q = Q;
  ws.Rinv_T = Rinv_T;
  ws.W_pinv = W_pinv;
  ws.E = E;
  ws.M_O = M_O;
  ws.g_O = g_O;
  ws.f_O = f_O;
  ws.M_H = M_H;
  ws.J.setZero(nj, nj);
  for (int i = 0; i < k; ++i) ws.J.template block<C, C>(c * i, c * i, c, c) = J_of(i);
  ws.M_sys = M_sys;
  ws.g_sys = g_sys;
  ws.M_sys_inv = M_sys_inv;
  ws.Lambda_O = M_sys_inv.template topRows<N>(n);
  if (with_G) {
    ws.G = G;
    ws.WWt = WWt;
    ws.y = y;
    ws.u = u;
    ws.v = v;
  }
  return {};
}

template <int N, int C, int K>
EvalStatus evaluate_fixed(const Scene& scene, const Grasp& grasp, Workspace& ws, bool with_G, bool warm) {
  Factors<Sizes<N, C, K>> fac;
  return evaluate_sized<Sizes<N, C, K>>(scene, grasp, ws, with_G, warm, fac);
}
}  // namespace

EvalStatus evaluate_dynamics(const Scene& scene, const Grasp& grasp, Workspace& ws, bool with_G,
                             bool warm) {
  if (EvalStatus st = prepare(scene, grasp, ws); !st.ok()) return st;
  // Fixed-size paths for the common grasps: planar with 2 or 3 contacts, spatial with 3 or 4.
  if (ws.c == 2 && ws.k == 2) return evaluate_fixed<3, 2, 2>(scene, grasp, ws, with_G, warm);
  if (ws.c == 2 && ws.k == 3) return evaluate_fixed<3, 2, 3>(scene, grasp, ws, with_G, warm);
  if (ws.c == 3 && ws.k == 3) return evaluate_fixed<6, 3, 3>(scene, grasp, ws, with_G, warm);
  if (ws.c == 3 && ws.k == 4) return evaluate_fixed<6, 3, 4>(scene, grasp, ws, with_G, warm);
  Factors<GeneralSizes> fac(ws);
  return evaluate_sized<GeneralSizes>(scene, grasp, ws, with_G, warm, fac);
}

EvalStatus evaluate_dynamics_general(const Scene& scene, const Grasp& grasp, Workspace& ws,
                                     bool with_G, bool warm) {
  if (EvalStatus st = prepare(scene, grasp, ws); !st.ok()) return st;
  Factors<GeneralSizes> fac(ws);
  return evaluate_sized<GeneralSizes>(scene, grasp, ws, with_G, warm, fac);
}

EvalStatus system_gravity(const Scene& scene, const Grasp& grasp, Workspace& ws, VecJ& g_sys) {
  EvalStatus st = evaluate_dynamics(scene, grasp, ws, /*with_G=*/false);
  if (st.ok()) g_sys = ws.g_sys;
  return st;
}

}  // namespace regrasp
