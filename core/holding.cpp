// The holding forces a plan uses (core/holding.hpp).
#include "core/holding.hpp"

namespace regrasp {

HoldingForces holding_forces(const Workspace& sys, const Eigen::VectorXd& object_acceleration,
                             const Eigen::MatrixXd& normals_U, double mu, const ForceMargins& margins,
                             double f_min) {
  HoldingForces out;
  Eigen::VectorXd xdd = Eigen::VectorXd::Zero(sys.n);
  if (object_acceleration.size() == sys.n) xdd = object_acceleration;
  out.loads = load_vertices(sys.W_pinv, sys.M_O * xdd + sys.g_O, margins.mass);
  HoldingOptions options;
  options.cone.mu = mu * (1.0 - margins.friction);
  options.cone.f_min = f_min;
  out.best = solve_holding_robust(out.loads, sys.E, normals_U, options);
  if (!out.best.f_C.allFinite()) return out;
  // The LP maximises the margin, which for a force-closure grasp keeps growing with the squeeze
  // up to its box |lambda| <= 10 x load: hundreds of newtons on a heavy object, a squeeze that
  // joint-space servos cannot hold stiffly. The plan takes the smallest multiple that reaches
  // margins.squeeze.
  out.squeeze = out.best.lambda.size() > 0
                    ? smallest_squeeze_robust(out.loads, sys.E, out.best.lambda, normals_U, options.cone, margins.squeeze)
                    : 0.0;
  out.lambda = out.squeeze * out.best.lambda;
  out.f_C = out.loads.col(0) + sys.E * out.lambda;
  return out;
}

}  // namespace regrasp
