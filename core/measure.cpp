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

EvalStatus evaluate_measure(const Scene& scene, const Grasp& grasp,
                            const Eigen::Ref<const Eigen::VectorXd>& weights, MeasureWorkspace& ws,
                            bool warm) {
  if (EvalStatus st = evaluate_dynamics(scene, grasp, ws.sys, /*with_G=*/true, warm); !st.ok()) return st;
  const int n = ws.sys.n;
  output_map(scene, grasp.pose, ws.S);

  // P = -Lambda_O G;  sum_k P^k (Lambda_O Lambda_O^T) P^kT,  k = 0 .. n-1  (eq. 13).
  ws.P.noalias() = -ws.sys.Lambda_O * ws.sys.G;
  ws.L.noalias() = ws.sys.Lambda_O * ws.sys.Lambda_O.transpose();
  ws.gram = ws.L;
  for (int k = 1; k < n; ++k) {
    ws.tmp.noalias() = ws.P * ws.L;
    ws.L.noalias() = ws.tmp * ws.P.transpose();
    ws.gram += ws.L;
  }
  // N_T N_T^T = T S (...) S^T T  (eq. 16).
  ws.tmp.noalias() = ws.S * ws.gram * ws.S.transpose();
  ws.gram = weights.asDiagonal() * ws.tmp * weights.asDiagonal();

  ws.eig.compute(ws.gram);  // ascending eigenvalues
  ws.sigma.resize(n);
  ws.U.resize(n, n);
  for (int i = 0; i < n; ++i) {
    ws.sigma[i] = std::sqrt(std::max(ws.eig.eigenvalues()[n - 1 - i], 0.0));
    ws.U.col(i) = ws.eig.eigenvectors().col(n - 1 - i);
  }
  if (!(ws.sigma[0] > 0.0) || !std::isfinite(ws.sigma[0])) return {EvalCode::SingularSystem, -1};
  ws.mu_T = ws.sigma[n - 1] / ws.sigma[0];

  if (ws.mu_T < kGramSvdSwitch) {
    // Accurate path for ill-conditioned N_T: an SVD of the explicit matrix (allocates).
    const Eigen::MatrixXd NT = weights.asDiagonal() * output_controllability(scene, grasp.pose, ws.sys);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(NT, Eigen::ComputeThinU);
    for (int i = 0; i < n; ++i) {
      ws.sigma[i] = svd.singularValues()[i];
      ws.U.col(i) = svd.matrixU().col(i);
    }
    ws.mu_T = ws.sigma[n - 1] / ws.sigma[0];
  }
  for (int i = 0; i < n; ++i) canonical_sign(ws.U.col(i));
  if (!std::isfinite(ws.mu_T)) return {EvalCode::SingularSystem, -1};
  return {};
}

Eigen::MatrixXd output_controllability(const Scene& scene, const Pose& pose, const Workspace& sys) {
  const int n = sys.n, nj = sys.nj;
  MatNN S;
  output_map(scene, pose, S);
  const Eigen::MatrixXd P = -sys.Lambda_O * sys.G;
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
  r.singular_values = ws.sigma.head(n);
  r.most_accurate = ws.U.col(n - 1);
  r.least_accurate = ws.U.col(0);
  r.joint_angles.resize(ws.sys.k, ws.sys.c);
  for (int i = 0; i < ws.sys.k; ++i)
    r.joint_angles.row(i) = ws.sys.q[static_cast<std::size_t>(i)].head(ws.sys.c).transpose();
  return r;
}

}  // namespace regrasp
