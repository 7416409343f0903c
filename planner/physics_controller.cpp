// The physics replay's object-level controller (planner/physics_controller.hpp).
#include "planner/physics_controller.hpp"

#include "core/contact.hpp"
#include "core/dynamics.hpp"
#include "core/kinematics.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include <cmath>
#include <limits>

namespace regrasp::planner {
namespace {

// J counts as singular below this |det J| relative to |J|^2 (core/dynamics.hpp's rank tolerance).
constexpr double kSingular = 1e-9;

Eigen::Matrix2d rotation(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix2d R;
  R << c, -s, s, c;
  return R;
}

bool invertible(const Eigen::Matrix2d& J) {
  return std::abs(J.determinant()) > kSingular * std::max(J.squaredNorm(), 1e-300);
}

}  // namespace

const char* controller_name(PhysicsController c) {
  return c == PhysicsController::JointPd ? "joint-pd" : "object";
}

std::optional<PhysicsController> parse_controller(const std::string& name) {
  if (name == "joint-pd") return PhysicsController::JointPd;
  if (name == "object") return PhysicsController::Object;
  return std::nullopt;
}

Eigen::MatrixXd planar_grasp_matrix(const Eigen::Ref<const Eigen::Matrix2Xd>& a) {
  const Eigen::Index k = a.cols();
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(3, 2 * k);
  for (Eigen::Index i = 0; i < k; ++i) {
    W(0, 2 * i) = 1.0;
    W(1, 2 * i + 1) = 1.0;
    W(2, 2 * i) = -a(1, i);
    W(2, 2 * i + 1) = a(0, i);
  }
  return W;
}

Eigen::Matrix3d object_space_inertia(const Eigen::Matrix3d& M_O, const Eigen::Ref<const Eigen::Matrix2Xd>& a,
                                     const std::vector<Eigen::Matrix2d>& J, const std::vector<Eigen::Matrix2d>& M) {
  Eigen::Matrix3d L = M_O;
  for (Eigen::Index i = 0; i < a.cols(); ++i) {
    Eigen::Matrix<double, 2, 3> Wt;  // W_i^T: fingertip velocity per object velocity
    Wt << 1.0, 0.0, -a(1, i), 0.0, 1.0, a(0, i);
    const Eigen::Matrix<double, 2, 3> A = J[static_cast<std::size_t>(i)].partialPivLu().solve(Wt);  // J^-1 W^T
    L += A.transpose() * M[static_cast<std::size_t>(i)] * A;
  }
  return 0.5 * (L + L.transpose());
}

ObjectControlStiffness object_control_stiffness(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                                                const ObjectControlOptions& options) {
  ObjectControlStiffness out;
  if (scene.dimension != 2 || contacts.size() < 2) return out;
  const auto k = static_cast<Eigen::Index>(contacts.size());
  Eigen::Matrix2Xd a(2, k);
  std::vector<Eigen::Matrix2d> J(contacts.size()), M(contacts.size());
  for (Eigen::Index i = 0; i < k; ++i) {
    const Contact& c = contacts[static_cast<std::size_t>(i)];
    const Finger& finger = scene.fingers[static_cast<std::size_t>(c.finger)];
    const Vec3 tip = pose.position + contact_offset(scene, pose, c.p_OC);
    FingerVec q = FingerVec::Zero();
    FingerKinematics fk;
    if (inverse_kinematics(finger, 2, tip, q, false, fk) != IkStatus::Ok) return out;
    a.col(i) = fk.tip.head<2>() - pose.position.head<2>();
    J[static_cast<std::size_t>(i)] = fk.J.topLeftCorner<2, 2>();
    M[static_cast<std::size_t>(i)] = finger_inertia(finger, fk).topLeftCorner<2, 2>();
    if (!invertible(J[static_cast<std::size_t>(i)])) return out;
  }
  Eigen::Matrix3d M_O = Eigen::Matrix3d::Zero();
  M_O(0, 0) = M_O(1, 1) = scene.object.mass;
  M_O(2, 2) = scene.object.inertia_planar;
  out.K = options.frequency * options.frequency * object_space_inertia(M_O, a, J, M);
  const double L = characteristic_length(scene.object.shape, scene.dimension);
  const Eigen::Vector3d d(1.0, 1.0, 1.0 / L);
  out.min_eigenvalue = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(d.asDiagonal() * out.K * d.asDiagonal())
                           .eigenvalues()
                           .minCoeff();
  out.evaluable = true;
  return out;
}

std::vector<Eigen::Vector3d> plan_object_velocities(const Plan& plan) {
  const std::size_t n = plan.samples.size();
  std::vector<Eigen::Vector3d> v(n, Eigen::Vector3d::Zero());
  auto x = [&](std::size_t k) {
    const PlanSample& s = plan.samples[k];
    return Eigen::Vector3d(s.pose.position.x(), s.pose.position.y(), s.pose.phi);
  };
  auto t = [&](std::size_t k) { return plan.samples[k].t; };
  if (n < 2) return v;
  if (n == 2) {
    v[0] = v[1] = (x(1) - x(0)) / (t(1) - t(0));
    return v;
  }
  for (std::size_t k = 1; k + 1 < n; ++k) v[k] = (x(k + 1) - x(k - 1)) / (t(k + 1) - t(k - 1));
  // One-sided second order (uniform spacing, as the plan's fixed sample rate).
  v[0] = (-3.0 * x(0) + 4.0 * x(1) - x(2)) / (t(2) - t(0));
  v[n - 1] = (3.0 * x(n - 1) - 4.0 * x(n - 2) + x(n - 3)) / (t(n - 1) - t(n - 3));
  return v;
}

ObjectControlOutput object_control(const Scene& scene, const ObjectControlOptions& o, const ObjectControlInput& in) {
  ObjectControlOutput out;
  const int k = static_cast<int>(in.fingers.size());
  if (k < 2) return out;
  const double w = o.frequency, zeta = o.damping;
  const Eigen::Vector2d p_O = in.x.head<2>();

  // Measured grasp: fingertips, Jacobians, inertias; the plan's Jacobians at q_ref.
  Eigen::Matrix2Xd a(2, k);
  std::vector<Eigen::Matrix2d> J(k), M(k), J_ref(k);
  for (int i = 0; i < k; ++i) {
    const ObjectControlFinger& f = in.fingers[static_cast<std::size_t>(i)];
    const Finger& finger = scene.fingers[static_cast<std::size_t>(f.finger)];
    FingerVec q = FingerVec::Zero();
    q.head<2>() = f.q;
    FingerKinematics fk;
    forward_kinematics(finger, q, fk);
    a.col(i) = fk.tip.head<2>() - p_O;
    J[i] = fk.J.topLeftCorner<2, 2>();
    M[i] = finger_inertia(finger, fk).topLeftCorner<2, 2>();
    if (!invertible(J[i])) return out;
    q.head<2>() = f.q_ref;
    forward_kinematics(finger, q, fk);
    J_ref[i] = fk.J.topLeftCorner<2, 2>();
  }
  const Eigen::MatrixXd W = planar_grasp_matrix(a);
  const Eigen::Matrix2d R_d = rotation(in.x.z() - in.x_ref.z());
  // Load shares (see the file comment): D = diag(d_i I2), d_i the plan's normal force of contact
  // i plus share_floor times their mean; all 1 where a normal is unknown.
  Eigen::VectorXd d = Eigen::VectorXd::Ones(2 * k);
  if (o.share_floor > 0.0) {
    bool known = true;
    double sum = 0.0;
    for (int i = 0; i < k; ++i) {
      const ObjectControlFinger& f = in.fingers[static_cast<std::size_t>(i)];
      known = known && f.n_ref.squaredNorm() > 0.5;
      const double fn = std::max(f.n_ref.dot(f.f_ref), 0.0);
      d.segment<2>(2 * i).setConstant(fn);
      sum += fn;
    }
    if (known && sum > 0.0) d.array() += o.share_floor * sum / k;
    else d.setOnes();
  }
  const Eigen::Matrix3d WWt = W * d.asDiagonal() * W.transpose();
  Eigen::LDLT<Eigen::Matrix3d> ldlt(WWt);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > kSingular * WWt.trace())) return out;
  const Eigen::MatrixXd W_pinv = d.asDiagonal() * W.transpose() * ldlt.solve(Eigen::Matrix3d::Identity());
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(2 * k, 2 * k) - W_pinv * W;

  Eigen::Matrix3d M_O = Eigen::Matrix3d::Zero();
  M_O(0, 0) = M_O(1, 1) = scene.object.mass;
  M_O(2, 2) = scene.object.inertia_planar;
  out.Lambda = object_space_inertia(M_O, a, J, M);
  const Eigen::Vector3d e = in.x_ref - in.x, e_dot = in.xd_ref - in.xd;
  out.w_c = out.Lambda * (w * w * e) + M_O * (2.0 * zeta * w * e_dot);

  // The plan's forces carried with the object, and the measured ones.
  Eigen::VectorXd f_turned(2 * k), f_meas(2 * k);
  for (int i = 0; i < k; ++i) {
    f_turned.segment<2>(2 * i) = R_d * in.fingers[static_cast<std::size_t>(i)].f_ref;
    f_meas.segment<2>(2 * i) = in.fingers[static_cast<std::size_t>(i)].f_meas;
  }
  Eigen::VectorXd f_int = P * f_turned;
  const Eigen::VectorXd f_man = W_pinv * (in.w_plan + out.w_c);
  // Squeeze guard: where the corrective wrench takes a contact's force closer to its friction
  // cone than the plan's own force is (or outside it), raise the internal force by the factor s
  // in [1, max_squeeze] that best restores every contact's margin: g(s) = min_i (m_i(s) - t_i),
  // t_i = max(the plan's margin of contact i, 0), is concave in s (each cone margin is concave in
  // the force, the force affine in s), so the smallest s with g(s) >= 0 is found by bisection,
  // and where no s reaches it the maximiser of g by ternary search.
  bool guarded = o.max_squeeze > 1.0;
  for (const ObjectControlFinger& f : in.fingers) guarded = guarded && f.n_ref.squaredNorm() > 0.5;
  if (guarded) {
    ConeParams cone;
    cone.mu = scene.object.friction;
    std::vector<Eigen::Vector2d> n(static_cast<std::size_t>(k));
    std::vector<double> target(static_cast<std::size_t>(k));
    for (int i = 0; i < k; ++i) {
      const ObjectControlFinger& f = in.fingers[static_cast<std::size_t>(i)];
      n[static_cast<std::size_t>(i)] = (R_d * f.n_ref).normalized();
      target[static_cast<std::size_t>(i)] = std::max(cone_margin(R_d * f.f_ref, n[static_cast<std::size_t>(i)], cone), 0.0);
    }
    auto g = [&](double s) {
      double m = std::numeric_limits<double>::infinity();
      for (int i = 0; i < k; ++i)
        m = std::min(m, cone_margin(Eigen::Vector2d(f_man.segment<2>(2 * i) + s * f_int.segment<2>(2 * i)),
                                    n[static_cast<std::size_t>(i)], cone) -
                            target[static_cast<std::size_t>(i)]);
      return m;
    };
    if (g(1.0) < -1e-9 * (1.0 + f_turned.norm())) {  // round-off at the plan's own state is no loss
      double lo = 1.0, hi = o.max_squeeze;
      if (g(hi) >= 0.0) {
        for (int it = 0; it < 40; ++it) {
          const double mid = 0.5 * (lo + hi);
          (g(mid) >= 0.0 ? hi : lo) = mid;
        }
        out.squeeze = hi;
      } else {
        for (int it = 0; it < 60; ++it) {
          const double s1 = lo + (hi - lo) / 3.0, s2 = hi - (hi - lo) / 3.0;
          if (g(s1) < g(s2)) lo = s1;
          else hi = s2;
        }
        out.squeeze = 0.5 * (lo + hi);
      }
      f_int *= out.squeeze;
    }
  }
  out.f_d = f_man + f_int;
  const Eigen::VectorXd f_reg = o.force_gain * (f_int - P * f_meas);

  out.tau.resize(static_cast<std::size_t>(k));
  for (int i = 0; i < k; ++i) {
    const ObjectControlFinger& f = in.fingers[static_cast<std::size_t>(i)];
    const Eigen::Vector2d dynamics = f.tau_ff - J_ref[i].transpose() * f.f_ref;
    out.tau[static_cast<std::size_t>(i)] = dynamics + J[i].transpose() * (out.f_d.segment<2>(2 * i) + f_reg.segment<2>(2 * i)) +
                                           2.0 * zeta * w * M[i] * (f.qd_ref - f.qd);
  }
  out.ok = true;
  return out;
}

}  // namespace regrasp::planner

namespace regrasp::planner {

ObjectControlHook::ObjectControlHook(const Plan& plan, const Scene& scene, const ObjectControlOptions& options,
                                     std::vector<std::array<int, 2>> finger_joints)
    : plan_(plan), scene_(scene), options_(options), joints_(std::move(finger_joints)) {
  report.gains = options;
  velocity_ = plan_object_velocities(plan);
  const std::size_t nf = scene.fingers.size();
  force_.assign(plan.samples.size(), std::vector<Eigen::Vector2d>(nf, Eigen::Vector2d::Zero()));
  for (std::size_t k = 0; k < plan.samples.size(); ++k)
    for (const PlanContactForce& c : plan.samples[k].contact_forces) {
      const int j = scene.finger_index(c.finger);
      if (j >= 0) force_[k][static_cast<std::size_t>(j)] = c.force.head<2>();
    }
  normal_.assign(plan.samples.size(), std::vector<Eigen::Vector2d>(nf, Eigen::Vector2d::Zero()));
  for (std::size_t k = 0; k < plan.samples.size(); ++k)
    for (const PlanContactForce& c : plan.samples[k].contact_forces) {
      const int j = scene.finger_index(c.finger);
      if (j >= 0 && c.normal) normal_[k][static_cast<std::size_t>(j)] = c.normal->head<2>();
    }
  joined_.assign(nf, 0);
  absent_.assign(nf, 0.0);
  seek_.assign(nf, 0.0);
  int nj = 0;
  for (const auto& fj : joints_) nj = std::max({nj, fj[0] + 1, fj[1] + 1});
  seek_dq = Eigen::VectorXd::Zero(nj);
  seek_dqd = Eigen::VectorXd::Zero(nj);
}

void ObjectControlHook::seek(const Step& s, int j, const Eigen::Vector2d& n_ref, double dphi) {
  const auto J = static_cast<std::size_t>(j);
  double speed = 0.0;
  if (!joined_[J] && options_.seek_speed > 0.0 && n_ref.squaredNorm() > 0.0) {
    speed = seek_[J] < options_.seek_limit ? options_.seek_speed : 0.0;
    seek_[J] = std::min(seek_[J] + speed * s.dt, options_.seek_limit);
  }
  if (joined_[J] || seek_[J] == 0.0) return;  // in the grasp: the object controller's torques
  const Finger& finger = scene_.fingers[J];
  FingerVec q = FingerVec::Zero();
  for (int i = 0; i < 2; ++i) q[i] = s.q_ref[joints_[J][static_cast<std::size_t>(i)]];
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  const Eigen::Matrix2d Jt = fk.J.topLeftCorner<2, 2>();
  if (!invertible(Jt)) return;
  const Eigen::Vector2d n = (rotation(dphi) * n_ref).normalized();
  const Eigen::Vector2d dq = Jt.lu().solve(seek_[J] * n), dqd = Jt.lu().solve(speed * n);
  for (int i = 0; i < 2; ++i) {
    seek_dq[joints_[J][static_cast<std::size_t>(i)]] = dq[i];
    seek_dqd[joints_[J][static_cast<std::size_t>(i)]] = dqd[i];
  }
}

bool ObjectControlHook::apply(const Step& s, Eigen::VectorXd& tau) {
  const int nf = static_cast<int>(scene_.fingers.size());
  const int k = s.k;
  const PlanSample& sa = plan_.samples[static_cast<std::size_t>(k)];
  const PlanSample& sb = plan_.samples[static_cast<std::size_t>(k + 1)];
  const double h = sb.t - sa.t, u = s.u;
  auto pose3 = [](const PlanSample& p) { return Eigen::Vector3d(p.pose.position.x(), p.pose.position.y(), p.pose.phi); };
  // The object's reference: cubic Hermite of the sample poses and velocities.
  const double u2 = u * u, u3 = u2 * u;
  const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
  const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
  const Eigen::Vector3d &va = velocity_[static_cast<std::size_t>(k)], &vb = velocity_[static_cast<std::size_t>(k + 1)];
  ObjectControlInput in;
  in.x = s.x;
  in.xd = s.xd;
  in.x_ref = h00 * pose3(sa) + h10 * h * va + h01 * pose3(sb) + h11 * h * vb;
  in.xd_ref = (d00 * pose3(sa) + d10 * h * va + d01 * pose3(sb) + d11 * h * vb) / h;
  const double c = std::cos(in.x_ref.z()), sn = std::sin(in.x_ref.z());
  bool any_holding = false;
  seek_dq.setZero();
  seek_dqd.setZero();
  for (int j = 0; j < nf; ++j) {
    const auto J = static_cast<std::size_t>(j);
    if (!s.holding[J]) {
      joined_[J] = 0;
      seek_[J] = 0.0;
      continue;
    }
    any_holding = true;
    const Eigen::Vector2d& fa = force_[static_cast<std::size_t>(k)][J];
    const Eigen::Vector2d& fb = force_[static_cast<std::size_t>(k + 1)][J];
    const Eigen::Vector2d f_ref = !s.ff_steps ? Eigen::Vector2d((1.0 - u) * fa + u * fb) : (s.ff_left ? fa : fb);
    // The plan's wrench: every holding finger's force at its planned point.
    const Eigen::Vector2d r(c * s.points[J].x() - sn * s.points[J].y(), sn * s.points[J].x() + c * s.points[J].y());
    in.w_plan += Eigen::Vector3d(f_ref.x(), f_ref.y(), r.x() * f_ref.y() - r.y() * f_ref.x());
    if (s.touching[J]) {
      joined_[J] = 1;
      absent_[J] = 0.0;
    } else if (joined_[J] && (absent_[J] += s.dt) > options_.absence + 1e-12) {
      joined_[J] = 0;
    }
    // The plan's normal: the sample's on the side of t (a finger's normal is 0 where it holds not).
    Eigen::Vector2d n_ref = Eigen::Vector2d::Zero();
    {
      const Eigen::Vector2d& na = normal_[static_cast<std::size_t>(k)][J];
      const Eigen::Vector2d& nb = normal_[static_cast<std::size_t>(k + 1)][J];
      const Eigen::Vector2d nm = (na.squaredNorm() == 0.0 || (s.ff_steps && !s.ff_left)) ? nb
                                 : (nb.squaredNorm() == 0.0 || (s.ff_steps && s.ff_left)) ? na
                                                                                            : Eigen::Vector2d((1.0 - u) * na + u * nb);
      if (nm.squaredNorm() > 0.0) n_ref = nm.normalized();
    }
    seek(s, j, n_ref, in.x.z() - in.x_ref.z());
    if (!joined_[J]) continue;
    ObjectControlFinger f;
    f.finger = j;
    for (int i = 0; i < 2; ++i) {
      const int a = joints_[J][static_cast<std::size_t>(i)];
      f.q[i] = s.q[a];
      f.qd[i] = s.qd[a];
      f.q_ref[i] = s.q_ref[a];
      f.qd_ref[i] = s.qd_ref[a];
      f.tau_ff[i] = s.tau_ff[a];
    }
    f.f_ref = f_ref;
    f.f_meas = s.f_meas[J];
    f.n_ref = n_ref;
    in.fingers.push_back(f);
  }
  const ObjectControlOutput out = object_control(scene_, options_, in);
  if (!out.ok) {
    if (any_holding) ++report.no_grasp_steps;
    return false;
  }
  for (std::size_t i = 0; i < in.fingers.size(); ++i)
    for (int c2 = 0; c2 < 2; ++c2) tau[joints_[static_cast<std::size_t>(in.fingers[i].finger)][static_cast<std::size_t>(c2)]] = out.tau[i][c2];
  const Eigen::Vector3d diag = out.Lambda.diagonal();
  report.lambda_min = report.steps == 0 ? diag : Eigen::Vector3d(report.lambda_min.cwiseMin(diag));
  report.lambda_max = report.steps == 0 ? diag : Eigen::Vector3d(report.lambda_max.cwiseMax(diag));
  report.max_wrench = report.max_wrench.cwiseMax(out.w_c.cwiseAbs());
  if (out.squeeze > 1.01) ++report.squeezed_steps;
  report.max_squeeze = std::max(report.max_squeeze, out.squeeze);
  ++report.steps;
  return true;
}

}  // namespace regrasp::planner
