// The time-indexed plan: phi(t), kinematic closure, inverse dynamics (see schedule.hpp).
#include "planner/schedule.hpp"

#include "core/contact.hpp"
#include "core/dynamics.hpp"
#include "core/kinematics.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>

namespace regrasp::planner {
namespace {

constexpr double kPi = 3.14159265358979323846;

// s(u) = 10u^3 - 15u^4 + 6u^5 and its derivatives in u.
double quintic(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double quintic_d(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double quintic_dd(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }

// z x a for a planar vector a.
Vec3 perp(const Vec3& a) { return Vec3(-a.y(), a.x(), 0.0); }

// Solves the finger's 2x2 (planar) system J x = b; false when J is singular (same relative
// threshold as core/dynamics.hpp).
bool solve_finger(const FingerMat& J, const Vec3& b, Vec3& x) {
  const Eigen::Matrix2d Jp = J.topLeftCorner<2, 2>();
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(Jp);
  const auto s = svd.singularValues();
  if (!(s(0) > 0.0) || s(1) < kJacobianRankTolerance * s(0)) return false;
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

Vec2 inward_normal_O(const Scene& scene, const Vec3& p_OC) {
  const PlanarShape shape(scene.object.shape);
  const Vec2 p = p_OC.head<2>();
  return shape.eval(shape.project(p)).n;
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

bool sample_dynamics(const Scene& scene, const RotationProfile& profile, const GraspPhase& phase,
                     double t, const std::vector<const FreeMotion*>& free,
                     const std::vector<FingerVec>& rest, SampleDynamics& out, std::string& error,
                     double squeeze_margin) {
  const int nf = static_cast<int>(scene.fingers.size());
  std::vector<int> offset(static_cast<std::size_t>(nf) + 1, 0);
  for (int i = 0; i < nf; ++i) offset[i + 1] = offset[i] + scene.fingers[i].dofs();
  const int total = offset[nf];
  out.q = Eigen::VectorXd::Zero(total);
  out.qd = Eigen::VectorXd::Zero(total);
  out.qdd = Eigen::VectorXd::Zero(total);
  out.tau = Eigen::VectorXd::Zero(total);
  out.forces.clear();
  out.normals.clear();

  const Pose pose = profile.pose(t);
  Grasp grasp;
  grasp.pose = pose;
  grasp.contacts = phase.contacts;
  const int k = static_cast<int>(phase.contacts.size());

  // Contact forces (3)-(4): f_C = W# (M_O x_O'' + g_O) + E lambda.
  Workspace ws;
  EvalStatus st = evaluate_dynamics(scene, grasp, ws, /*with_G=*/false);
  if (!st.ok()) {
    error = st.message();
    return false;
  }
  const Eigen::Vector3d xdd = profile.acceleration_vector(t);
  const Eigen::VectorXd wrench = ws.M_O * xdd + ws.g_O;
  const Eigen::VectorXd f_m = ws.W_pinv * wrench;
  const Eigen::MatrixXd E = ws.E;
  Eigen::MatrixXd normals(2, k);
  for (int i = 0; i < k; ++i) {
    const Vec2 n_O = inward_normal_O(scene, phase.contacts[i].p_OC);
    normals.col(i) = pose.R.topLeftCorner<2, 2>() * n_O;
  }
  HoldingOptions hold;
  hold.cone.mu = scene.object.friction;
  const HoldingResult h = solve_holding(f_m, E, normals, hold);
  if (!h.f_C.allFinite()) {
    error = "holding: no finite internal force";
    return false;
  }
  // The squeeze. The LP maximises the margin, which for a force-closure grasp keeps growing with
  // the squeeze up to its box |lambda| <= 10 x load: hundreds of newtons on the baton, a squeeze
  // that a joint-space PD hand cannot hold stiffly (the MuJoCo replay diverged). The plan takes
  // the smallest multiple s lambda* (s in [0, 1]) whose margin reaches kPlanHoldingMargin (or the
  // LP's margin when that is lower): smallest_squeeze.
  Eigen::VectorXd lambda = h.lambda;
  Eigen::VectorXd f_C = h.f_C;
  double margin = h.margin;
  if (lambda.size() > 0) {
    lambda = smallest_squeeze(f_m, E, h.lambda, normals, hold.cone, squeeze_margin) * h.lambda;
    f_C = f_m + E * lambda;
    margin = grasp_margin(f_C, normals, hold.cone).margin;
  }
  out.lambda = lambda;
  out.holding_margin = margin;

  std::vector<bool> in_contact(static_cast<std::size_t>(nf), false);
  for (int i = 0; i < k; ++i) {
    const Contact& c = phase.contacts[i];
    const Finger& f = scene.fingers[c.finger];
    in_contact[c.finger] = true;
    JointState js;
    if (!contact_joint_state(scene, profile, c, t, js)) {
      error = "finger \"" + f.name + "\" cannot follow its contact";
      return false;
    }
    FingerKinematics fk;
    forward_kinematics(f, js.q, fk);
    const Eigen::Vector2d fk_force = f_C.segment<2>(2 * i);
    Vec3 force3(fk_force.x(), fk_force.y(), 0.0);
    // (2): M_H q'' + h_H + g_H = tau - J^T f_C.
    const FingerVec tau = finger_inertia(f, fk) * js.qdd + finger_coriolis(f, js.q, js.qd) +
                          finger_gravity(f, fk, scene.gravity) + fk.J.transpose() * force3;
    const int d = f.dofs();
    out.q.segment(offset[c.finger], d) = js.q.head(d);
    out.qd.segment(offset[c.finger], d) = js.qd.head(d);
    out.qdd.segment(offset[c.finger], d) = js.qdd.head(d);
    out.tau.segment(offset[c.finger], d) = tau.head(d);
    out.forces.push_back(fk_force);
    out.normals.push_back(normals.col(i));
  }
  for (int fi = 0; fi < nf; ++fi) {
    if (in_contact[fi]) continue;
    const Finger& f = scene.fingers[fi];
    JointState js;
    js.q = rest[fi];
    for (const FreeMotion* m : free)
      if (m && m->finger == fi && t >= m->t_start && t <= m->t_end) js = m->state(t);
    FingerKinematics fk;
    forward_kinematics(f, js.q, fk);
    const FingerVec tau = finger_inertia(f, fk) * js.qdd + finger_coriolis(f, js.q, js.qd) +
                          finger_gravity(f, fk, scene.gravity);
    const int d = f.dofs();
    out.q.segment(offset[fi], d) = js.q.head(d);
    out.qd.segment(offset[fi], d) = js.qd.head(d);
    out.qdd.segment(offset[fi], d) = js.qdd.head(d);
    out.tau.segment(offset[fi], d) = tau.head(d);
  }

  MeasureWorkspace mws;
  st = evaluate_measure(scene, grasp, phase.weights, mws);
  if (!st.ok()) {
    error = st.message();
    return false;
  }
  out.mu_T = mws.mu_T;
  return true;
}

namespace {

double grasp_mu(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                const Eigen::VectorXd& weights, bool& ok) {
  Grasp g;
  g.pose = pose;
  g.contacts = contacts;
  MeasureWorkspace mws;
  const EvalStatus st = evaluate_measure(scene, g, weights, mws);
  ok = st.ok() && std::isfinite(mws.mu_T);
  return ok ? mws.mu_T : 0.0;
}

Eigen::VectorXd point_vec(const Vec3& p) { return p.head<2>(); }

}  // namespace

ScheduleResult build_schedule(const ScheduleInput& in) {
  ScheduleResult result;
  const Task& task = *in.task;
  const Scene& scene = task.scene;
  if (scene.dimension != 2) {
    result.error = "dimension: the plan schedule supports planar tasks only";
    return result;
  }
  const RotationProfile profile(task.motion);
  const double D = profile.duration();
  const double rate = task.planner.sample_rate;

  Plan& plan = result.plan;
  plan.task = in.task_json;
  plan.dimension = 2;
  std::vector<std::string> names;
  std::vector<int> dofs;
  for (const Finger& f : scene.fingers) {
    names.push_back(f.name);
    dofs.push_back(f.dofs());
  }
  plan.joint_names = plan_joint_names(names, dofs);

  // Phase times.
  std::vector<double> t_start(in.phases.size()), t_end(in.phases.size());
  for (std::size_t p = 0; p < in.phases.size(); ++p) {
    t_start[p] = p == 0 ? 0.0 : profile.time_at(in.phases[p].from);
    t_end[p] = p + 1 == in.phases.size() ? D : profile.time_at(in.phases[p + 1].from);
  }
  for (std::size_t p = 0; p < in.phases.size(); ++p) {
    PlanPhase ph;
    ph.t_start = t_start[p];
    ph.t_end = t_end[p];
    for (const Contact& c : in.phases[p].contacts) {
      ph.fingers.push_back(scene.fingers[c.finger].name);
      ph.contacts.push_back(point_vec(c.p_OC));
    }
    ph.weights = in.phases[p].weights;
    plan.phases.push_back(ph);
  }

  // Events: finger released / regrasped at each switch, mu_T left and right limits.
  for (std::size_t p = 1; p < in.phases.size(); ++p) {
    const auto& before = in.phases[p - 1].contacts;
    const auto& after = in.phases[p].contacts;
    PlanEvent ev;
    ev.t = t_start[p];
    ev.phi_deg = in.phases[p].from * 180.0 / kPi;
    for (const Contact& c : before) {
      const bool kept = std::any_of(after.begin(), after.end(), [&](const Contact& a) { return a.finger == c.finger; });
      if (!kept) ev.release = scene.fingers[c.finger].name;
    }
    for (const Contact& c : after) {
      const bool kept = std::any_of(before.begin(), before.end(), [&](const Contact& b) { return b.finger == c.finger; });
      if (!kept) {
        ev.regrasp = scene.fingers[c.finger].name;
        ev.contact = point_vec(c.p_OC);
      }
    }
    const Pose pose = profile.pose_at_angle(in.phases[p].from);
    bool ok_b = false, ok_a = false;
    ev.mu_T_before = grasp_mu(scene, pose, before, in.phases[p - 1].weights, ok_b);
    ev.mu_T_after = grasp_mu(scene, pose, after, in.phases[p].weights, ok_a);
    if (!ok_b || !ok_a) {
      result.error = "phases[" + std::to_string(p) + "]: the grasp cannot be evaluated at the switch";
      return result;
    }
    plan.events.push_back(ev);
  }

  std::vector<const FreeMotion*> free;
  for (const FreeMotion& m : in.free_motions) free.push_back(&m);

  // Samples on the exact grid i / rate.
  const long n = static_cast<long>(std::floor(D * rate + 1e-9));
  std::vector<double> times;
  for (long i = 0; i <= n; ++i) times.push_back(static_cast<double>(i) / rate);
  if (D - times.back() > 1e-9 / rate) times.push_back(D);

  double sum_mu = 0.0, min_mu = std::numeric_limits<double>::infinity();
  std::size_t p = 0;
  SampleDynamics sd;
  for (double t : times) {
    while (p + 1 < in.phases.size() && t >= t_start[p + 1]) ++p;
    std::string err;
    if (!sample_dynamics(scene, profile, in.phases[p], t, free, in.rest, sd, err, in.feasibility.squeeze_margin)) {
      result.error = "plan: at t = " + std::to_string(t) + " s: " + err;
      return result;
    }
    if (in.recheck) {
      FeasibilityOptions opt = in.feasibility;
      opt.object_acceleration = profile.acceleration_vector(t);
      const GraspCheck chk = check_grasp(scene, profile.pose(t), in.phases[p].contacts, Eigen::VectorXd(), opt);
      if (!chk.ok()) {
        result.error = "plan: at t = " + std::to_string(t) + " s the grasp of phase " + std::to_string(p) +
                       " fails: " + chk.message();
        return result;
      }
    }
    PlanSample s;
    s.t = t;
    const Pose pose = profile.pose(t);
    s.pose.position = Eigen::Vector3d(pose.position.x(), pose.position.y(), 0.0);
    s.pose.phi = pose.phi;
    s.q = sd.q;
    s.qd = sd.qd;
    s.qdd = sd.qdd;
    s.tau = sd.tau;
    for (std::size_t i = 0; i < in.phases[p].contacts.size(); ++i) {
      PlanContactForce cf;
      cf.finger = scene.fingers[in.phases[p].contacts[i].finger].name;
      cf.force = sd.forces[i];
      cf.normal = Eigen::VectorXd(sd.normals[i]);
      s.contact_forces.push_back(cf);
    }
    std::vector<std::string> moving;
    for (const FreeMotion* m : free)
      if (t >= m->t_start && t <= m->t_end && m->moving && m->moving(t))
        moving.push_back(scene.fingers[m->finger].name);
    if (!moving.empty()) s.transit = moving;
    s.mu_T = sd.mu_T;
    sum_mu += sd.mu_T;
    min_mu = std::min(min_mu, sd.mu_T);
    plan.samples.push_back(std::move(s));
  }
  plan.summary.min_mu_T = min_mu;
  plan.summary.mean_mu_T = sum_mu / static_cast<double>(times.size());
  plan.summary.regrasps = static_cast<int>(plan.events.size());
  plan.summary.duration = D;
  plan.summary.sample_rate = rate;
  result.ok = true;
  return result;
}

}  // namespace regrasp::planner
