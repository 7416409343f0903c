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

  // N_T = T [S Lambda_O, S P Lambda_O, ..., S P^(n-1) Lambda_O], P = -Lambda_O G  (eq. 13, 16),
  // stored transposed, block k in rows k nj .. (k+1) nj - 1.
  const int nj = ws.sys.nj;
  ws.P.noalias() = -ws.sys.Lambda_O * ws.sys.G;
  ws.TS.noalias() = weights.asDiagonal() * ws.S;
  ws.block = ws.sys.Lambda_O;
  ws.NT_t.resize(n * nj, n);
  for (int k = 0; k < n; ++k) {
    ws.NT_t.middleRows(k * nj, nj).noalias() = ws.block.transpose() * ws.TS.transpose();
    if (k + 1 < n) {
      ws.next.noalias() = ws.P * ws.block;
      ws.block.swap(ws.next);
    }
  }
  ws.qr.compute(ws.NT_t);
  ws.R_t = ws.qr.matrixQR().topRows(n).template triangularView<Eigen::Upper>().transpose();
  ws.svd.compute(ws.R_t, Eigen::ComputeFullU);
  ws.sigma = ws.svd.singularValues();
  ws.U = ws.svd.matrixU();
  if (!(ws.sigma[0] > 0.0) || !std::isfinite(ws.sigma[0])) return {EvalCode::SingularSystem, -1};
  ws.mu_T = ws.sigma[n - 1] / ws.sigma[0];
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
