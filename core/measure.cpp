// The task-oriented measure, eq. (10)-(19); see measure.hpp for the Gram-matrix route.
#include "core/measure.hpp"

#include <cmath>

namespace regrasp {

MeasureWorkspace::MeasureWorkspace() = default;

void output_map(const Scene& scene, const Pose& pose, MatNN& S) {
  const Vec3 b = contact_offset(scene, pose, scene.output_point);  // R r_p
  if (scene.dimension == 2) {
    S.setIdentity(3, 3);
    S(0, 2) = -b.y();
    S(1, 2) = b.x();
  } else {
    S.setIdentity(6, 6);
    Mat3 bx;
    bx << 0, -b.z(), b.y(), b.z(), 0, -b.x(), -b.y(), b.x(), 0;
    S.topRightCorner(3, 3) = -bx;
  }
}

namespace {
// Sign convention for singular vectors: the component of largest magnitude is positive.
template <typename Col>
void canonical_sign(Col&& u) {
  Eigen::Index i = 0;
  u.cwiseAbs().maxCoeff(&i);
  if (u[i] < 0) u = -u;
}
}  // namespace

namespace {
// N_T (eq. 13, 16), its QR and SVD for N = dim x_O and NJ joints known at compile time, or for the
// workspace's bounded sizes when both are Dynamic (then the workspace's own qr and svd are used).
template <int N, int NJ>
struct MeasureSizes {
  static constexpr bool kFixed = N != Eigen::Dynamic;
  static constexpr int MaxN = kFixed ? N : kMaxPoseDim;
  static constexpr int MaxNJ = kFixed ? NJ : kMaxJoints;
  static constexpr int NNJ = kFixed ? N * NJ : Eigen::Dynamic;
  using MatNN = Eigen::Matrix<double, N, N, Eigen::ColMajor, MaxN, MaxN>;
  using MatNJ = Eigen::Matrix<double, N, NJ, Eigen::ColMajor, MaxN, MaxNJ>;
  using MatJN = Eigen::Matrix<double, NJ, N, Eigen::ColMajor, MaxNJ, MaxN>;
  using MatNTt = Eigen::Matrix<double, NNJ, N, Eigen::ColMajor, MaxN * MaxNJ, MaxN>;
  using QR = Eigen::HouseholderQR<MatNTt>;
  using SVD = Eigen::JacobiSVD<MatNN>;
};

// rho(P), the largest |eigenvalue| (0 where the solver fails), on the workspace's bounded-size
// solver for every size: one instantiation of Eigen's solver for all the paths below.
double spectral_radius(const MatNN& P, Eigen::EigenSolver<MatNN>& eig) {
  eig.compute(P, /*computeEigenvectors=*/false);
  return eig.info() == Eigen::Success ? eig.eigenvalues().cwiseAbs().maxCoeff() : 0.0;
}

template <int N, int NJ>
EvalStatus measure_sized(const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                         typename MeasureSizes<N, NJ>::QR& qr, typename MeasureSizes<N, NJ>::SVD& svd,
                         MeasureScale scale) {
  using Z = MeasureSizes<N, NJ>;
  const int n = ws.sys.n, nj = ws.sys.nj;
  const typename Z::MatNJ Lambda_O = ws.sys.Lambda_O;
  const typename Z::MatJN G = ws.sys.G;
  const typename Z::MatNN S = ws.S;

  // N_T = T [S Lambda_O, S P Lambda_O, ..., S P^(n-1) Lambda_O], P = -Lambda_O G  (eq. 13, 16),
  // stored transposed, block k in rows k nj .. (k+1) nj - 1.
  typename Z::MatNN P, TS;
  // lazyProduct: these fixed sizes would otherwise go to Eigen's blocked GEMM (see dynamics.cpp).
  P = -Lambda_O.lazyProduct(G);
  ws.scale = scale;
  ws.tau = 0.0;
  if (scale == MeasureScale::TimeNormalised) {
    // tau^2 P = P / rho(P): block k scaled by tau^(2k) (header comment).
    if (!P.allFinite()) return {EvalCode::NoTimeScale, -1};
    ws.P = P;
    const double rho = spectral_radius(ws.P, ws.eig);
    if (!(rho > 0.0) || !std::isfinite(rho)) return {EvalCode::NoTimeScale, -1};
    ws.tau = 1.0 / std::sqrt(rho);
    P /= rho;
  }
  TS.noalias() = weights.asDiagonal() * S;
  typename Z::MatNJ block = Lambda_O, next;
  typename Z::MatNTt NT_t;
  NT_t.resize(n * nj, n);
  for (int k = 0; k < n; ++k) {
    NT_t.template middleRows<NJ>(k * nj, nj) = block.transpose().lazyProduct(TS.transpose());
    if (k + 1 < n) {
      next = P.lazyProduct(block);
      block.swap(next);
    }
  }
  qr.compute(NT_t);
  const typename Z::MatNN R_t = qr.matrixQR().template topRows<N>(n).template triangularView<Eigen::Upper>().transpose();
  // The powers P^k can overflow, and so can the QR's column norms of an N_T near 1e308: the SVD
  // of a non-finite R gives meaningless singular values, so none is computed.
  const bool finite = R_t.allFinite();
  if (finite) svd.compute(R_t, Eigen::ComputeFullU);

  ws.P = P;
  ws.TS = TS;
  ws.block = block;
  ws.next = next;
  ws.NT_t = NT_t;
  ws.R_t = R_t;
  if (!finite) return {EvalCode::SingularSystem, -1};
  ws.sigma = svd.singularValues();
  ws.U = svd.matrixU();
  if (!(ws.sigma[0] > 0.0) || !ws.sigma.allFinite() || !ws.U.allFinite()) return {EvalCode::SingularSystem, -1};
  ws.mu_T = ws.sigma[n - 1] / ws.sigma[0];
  for (int i = 0; i < n; ++i) canonical_sign(ws.U.col(i));
  if (!std::isfinite(ws.mu_T)) return {EvalCode::SingularSystem, -1};
  return {};
}

template <int N, int NJ>
EvalStatus measure_fixed(const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                         MeasureScale scale) {
  typename MeasureSizes<N, NJ>::QR qr;
  typename MeasureSizes<N, NJ>::SVD svd;
  return measure_sized<N, NJ>(weights, ws, qr, svd, scale);
}
}  // namespace

EvalStatus rescale_measure(const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                           MeasureScale scale) {
  // Fixed sizes for the grasps evaluate_dynamics has fast paths for; the rest on bounded sizes.
  const int n = ws.sys.n, nj = ws.sys.nj;
  if (n == 3 && nj == 4) return measure_fixed<3, 4>(weights, ws, scale);
  if (n == 3 && nj == 6) return measure_fixed<3, 6>(weights, ws, scale);
  if (n == 6 && nj == 9) return measure_fixed<6, 9>(weights, ws, scale);
  if (n == 6 && nj == 12) return measure_fixed<6, 12>(weights, ws, scale);
  return measure_sized<Eigen::Dynamic, Eigen::Dynamic>(weights, ws, ws.qr, ws.svd, scale);
}

EvalStatus evaluate_measure(const Scene& scene, const Grasp& grasp,
                            const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                            bool warm, MeasureScale scale) {
  if (EvalStatus st = evaluate_dynamics(scene, grasp, ws.sys, /*with_G=*/true, warm); !st.ok()) return st;
  output_map(scene, grasp.pose, ws.S);
  return rescale_measure(weights, ws, scale);
}

EvalStatus evaluate_measure_general(const Scene& scene, const Grasp& grasp,
                                    const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                                    bool warm, MeasureScale scale) {
  if (EvalStatus st = evaluate_dynamics_general(scene, grasp, ws.sys, /*with_G=*/true, warm); !st.ok()) return st;
  output_map(scene, grasp.pose, ws.S);
  return measure_sized<Eigen::Dynamic, Eigen::Dynamic>(weights, ws, ws.qr, ws.svd, scale);
}

Eigen::MatrixXd output_controllability(const Scene& scene, const Pose& pose, const Workspace& sys,
                                       double tau) {
  const int n = sys.n, nj = sys.nj;
  MatNN S;
  output_map(scene, pose, S);
  const Eigen::MatrixXd P = -(tau > 0.0 ? tau * tau : 1.0) * sys.Lambda_O * sys.G;
  Eigen::MatrixXd N(n, n * nj);
  Eigen::MatrixXd block = sys.Lambda_O;
  for (int k = 0; k < n; ++k) {
    N.middleCols(k * nj, nj) = S * block;
    block = P * block;
  }
  return N;
}

MeasureResult result_of(const MeasureWorkspace& ws) {
  MeasureResult r;
  const int n = ws.sys.n;
  r.mu_T = ws.mu_T;
  r.scale = ws.scale;
  r.tau = ws.tau;
  r.singular_values = ws.sigma.head(n);
  r.most_accurate = ws.U.col(n - 1);
  r.least_accurate = ws.U.col(0);
  r.joint_angles.resize(ws.sys.k, ws.sys.c);
  for (int i = 0; i < ws.sys.k; ++i)
    r.joint_angles.row(i) = ws.sys.q[static_cast<std::size_t>(i)].head(ws.sys.c).transpose();
  return r;
}

EvalStatus measure_report(const Scene& scene, const Grasp& grasp,
                          const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureReport& out) {
  MeasureWorkspace ws;
  if (EvalStatus st = evaluate_measure(scene, grasp, weights, ws); !st.ok()) return st;
  out.raw = result_of(ws);
  out.time_normalised.reset();
  if (rescale_measure(weights, ws, MeasureScale::TimeNormalised).ok()) out.time_normalised = result_of(ws);
  return {};
}

}  // namespace regrasp
