// The plan verifier's context (core/verify_internal.hpp): geometry helpers and what the checks
// read, derived once from the task and the plan: the phases resolved against the hand, the plan
// to task phase map, the sample angles about the motion axis, and per sample the holding contacts
// (handover windows included), the joint states with their kinematics, the closure's x_O', x_O''
// from eq. (1) and its derivative (5) of core/MODEL.md (core/verify.hpp, `closure`), the
// fingertips' distances to the boundary and the links' clearance (core/collision.hpp).
#include "core/verify_internal.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace regrasp::verifier {
namespace {

Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Signed rotation of `pose` from the task's start, about the motion's axis (and the part of the
// rotation off that axis, which must be zero).
double motion_angle(const ManipulationTask& task, const Pose& pose, double& off_axis) {
  if (task.scene.dimension == 2) {
    off_axis = 0.0;
    return pose.phi - task.motion.start.phi;
  }
  const Vec3 w = log_rotation(pose.R * task.motion.start.R.transpose());
  const double along = w.dot(task.motion.axis);
  off_axis = (w - along * task.motion.axis).norm();
  return along;
}

// W_O^T block of a contact at offset a (MODEL.md (1)).
Eigen::MatrixXd closure_block(int dimension, const Vec3& a) {
  if (dimension == 2) {
    Eigen::MatrixXd b(2, 3);
    b << 1.0, 0.0, -a.y(), 0.0, 1.0, a.x();
    return b;
  }
  Eigen::MatrixXd b(3, 6);
  b.leftCols<3>().setIdentity();
  b.rightCols<3>() = -skew(a);
  return b;
}

// Closure (1), (5): x_O', x_O'' from the contacting fingers' qd, qdd.
void solve_closure(const Context& ctx, SampleState& st) {
  const int K = static_cast<int>(st.contacts.size());
  const int n = ctx.n, dim = ctx.dim;
  if (K == 0) return;
  st.closure.evaluated = true;
  const int c = dim;
  Eigen::MatrixXd A(c * K, n);
  Eigen::VectorXd v(c * K), acc(c * K);
  std::vector<Vec3> tip_acc(static_cast<std::size_t>(K));
  double scale = 1.0;
  for (int k = 0; k < K; ++k) {
    const Contact& ct = st.contacts[k];
    A.middleRows(c * k, c) = closure_block(dim, st.a[k]);
    const Vec3 vk = st.fk[ct.finger].J * st.qd[ct.finger];
    tip_acc[k] = st.fk[ct.finger].J * st.qdd[ct.finger] +
                 fingertip_bias_acceleration(ctx.scene.fingers[ct.finger], st.q[ct.finger], st.qd[ct.finger]);
    v.segment(c * k, c) = vk.head(c);
    scale = std::max({scale, vk.norm(), tip_acc[k].norm()});
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
  st.closure.rank = static_cast<int>(qr.rank());
  if (qr.rank() < n) return;
  const Eigen::VectorXd xd = qr.solve(v);
  const Vec3 w = omega_of(dim, xd);
  for (int k = 0; k < K; ++k) acc.segment(c * k, c) = (tip_acc[k] - w.cross(w.cross(st.a[k]))).head(c);
  const Eigen::VectorXd xdd = qr.solve(acc);
  const double res_v = (A * xd - v).cwiseAbs().maxCoeff();
  const double res_a = (A * xdd - acc).cwiseAbs().maxCoeff();
  st.closure.residual = std::max(res_v, res_a) / scale;
  st.closure.valid = true;
  st.closure.xd = xd;
  st.closure.xdd = xdd;
}

// Sample si as the checks see it (phase, holding contacts, forces, joint states, closure,
// clearance). The two computations that can throw (a fingertip's distance to the boundary, the
// clearance: std::invalid_argument for geometry the model rejects) run here sample by sample, in
// the order of the checks, so that the first sample rejected is the one reported.
void resolve_sample(const Context& ctx, std::size_t si, SampleState& st) {
  const Plan& plan = ctx.plan;
  const Scene& scene = ctx.scene;
  const int nf = ctx.nf;
  const PlanSample& s = plan.samples[si];
  const double t = s.t;
  const Pose& pose = st.pose;
  st.phase = phase_at(plan.phases, t, ctx.tol.phase_time);
  const int p = st.phase;
  st.usable = p >= 0 && ctx.phases[p].ok;
  if (!st.usable) return;
  const PlanPhase& phase = plan.phases[p];
  // The fingers holding at t: the phase's, and inside an event's handover window the one that
  // the other side of the switch adds (the regrasping finger in [t_contact, t), the releasing
  // one in [t, t_release]) at its contact.
  std::vector<Contact>& contacts = st.contacts;
  std::vector<std::string>& holding = st.holding;
  contacts = ctx.phases[p].contacts;
  holding = phase.fingers;
  st.held_in.assign(contacts.size(), phase_label(static_cast<std::size_t>(p)));
  for (std::size_t e = 0; e < plan.events.size() && e + 1 < plan.phases.size(); ++e) {
    const PlanEvent& ev = plan.events[e];
    if (!ev.t_contact || !ev.t_release) continue;
    const bool regrasping = t >= *ev.t_contact - ctx.tol.phase_time && t < ev.t - ctx.tol.phase_time;
    const bool releasing = t >= ev.t - ctx.tol.phase_time && t <= *ev.t_release + ctx.tol.phase_time;
    if (!regrasping && !releasing) continue;
    const std::string& name = regrasping ? ev.regrasp : ev.release;
    const auto it = ctx.finger_of.find(name);
    if (it == ctx.finger_of.end() || std::find(holding.begin(), holding.end(), name) != holding.end()) continue;
    Contact c;
    c.finger = it->second;
    bool found = regrasping && ev.contact.size() == ctx.dim;
    if (found) c.p_OC = point3(ev.contact);
    if (releasing && ctx.phases[e].ok)
      for (const Contact& b : ctx.phases[e].contacts)
        if (b.finger == c.finger) {
          c.p_OC = b.p_OC;
          found = true;
        }
    if (!found) continue;
    contacts.push_back(c);
    holding.push_back(name);
    st.held_in.push_back("the handover window of events[" + std::to_string(e) + "]");
  }
  const int K = static_cast<int>(contacts.size());

  // Which finger holds, with which force.
  st.force_of.assign(static_cast<std::size_t>(nf), nullptr);
  for (const auto& cf : s.contact_forces) {
    const auto it = ctx.finger_of.find(cf.finger);
    if (it != ctx.finger_of.end()) st.force_of[it->second] = &cf;
  }
  for (const Contact& c : contacts) st.forces_complete = st.forces_complete && st.force_of[c.finger] != nullptr;

  // Joint states.
  st.q.assign(nf, FingerVec::Zero());
  st.qd.assign(nf, FingerVec::Zero());
  st.qdd.assign(nf, FingerVec::Zero());
  st.tau.assign(nf, FingerVec::Zero());
  st.fk.resize(static_cast<std::size_t>(nf));
  for (int i = 0; i < nf; ++i) {
    const int d = scene.fingers[i].dofs();
    st.q[i].head(d) = s.q.segment(ctx.offset[i], d);
    st.qd[i].head(d) = s.qd.segment(ctx.offset[i], d);
    st.qdd[i].head(d) = s.qdd.segment(ctx.offset[i], d);
    st.tau[i].head(d) = s.tau.segment(ctx.offset[i], d);
    forward_kinematics(scene.fingers[i], st.q[i], st.fk[i]);
  }

  // Contacts: offsets and normals in U, the fingertips' distances to the boundary (in O) and the
  // listed forces.
  st.in_contact.assign(static_cast<std::size_t>(nf), false);
  st.a.assign(static_cast<std::size_t>(K), Vec3::Zero());
  st.force.assign(static_cast<std::size_t>(K), Vec3::Zero());
  st.normal.assign(static_cast<std::size_t>(K), Vec3::Zero());
  st.tip_distance.assign(static_cast<std::size_t>(K), 0.0);
  for (int k = 0; k < K; ++k) {
    const Contact& c = contacts[k];
    st.in_contact[c.finger] = true;
    st.a[k] = pose.R * c.p_OC;
    const Vec3 tip_O = pose.R.transpose() * (st.fk[c.finger].tip - pose.position);
    st.tip_distance[k] = ctx.shape.distance(tip_O);
    st.normal[k] = pose.R * ctx.shape.normal_O(c.p_OC);
    if (const PlanContactForce* cf = st.force_of[c.finger]) st.force[k] = point3(cf->force);
  }
  solve_closure(ctx, st);

  // Collisions: a finger released at this very sample (the end of its window) still touches at
  // its tip.
  for (int i = 0; i < nf; ++i) {
    bool touching = st.in_contact[i];
    for (const PlanEvent& ev : plan.events)
      if (std::abs(ev.window_end() - t) <= ctx.tol.phase_time && ev.release == scene.fingers[i].name) touching = true;
    st.states.push_back({i, st.q[i], touching});
  }
  st.clearance = clearance(scene, pose, st.states);
}

}  // namespace

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

// Rotation vector of R (log map), for spatial finite differences.
Vec3 log_rotation(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

Pose pose_of(const PlanPose& p, int dimension) {
  if (dimension == 2) return Pose::planar(p.position.x(), p.position.y(), p.phi);
  return Pose::spatial(p.position, Quat(p.quaternion[0], p.quaternion[1], p.quaternion[2], p.quaternion[3]));
}

double max_abs(const FingerVec& v, int d) {
  double m = 0.0;
  for (int i = 0; i < d; ++i) m = std::max(m, std::abs(v[i]));
  return m;
}

Vec3 point3(const Eigen::VectorXd& v) {
  Vec3 p = Vec3::Zero();
  p.head(v.size()) = v;
  return p;
}

ShapeView::ShapeView(const ShapeSpec& spec, int dim) : dimension(dim) {
  if (dim == 2) planar = std::make_unique<PlanarShape>(spec);
  else spatial = std::make_unique<SpatialShape>(spec);
}

double ShapeView::distance(const Vec3& p_O) const {
  return planar ? planar->boundary_distance(p_O.head<2>()) : spatial->boundary_distance(p_O);
}

Vec3 ShapeView::normal_O(const Vec3& p_O) const {
  if (planar) {
    const Vec2 n = planar->normal_at(p_O.head<2>());
    return Vec3(n.x(), n.y(), 0.0);
  }
  return spatial->normal_at(p_O);
}

Pose motion_pose(const ManipulationTask& task, double angle) {
  const Pose& s = task.motion.start;
  if (task.scene.dimension == 2) return Pose::planar(s.position.x(), s.position.y(), s.phi + angle);
  Pose p = s;
  p.R = Eigen::AngleAxisd(angle, task.motion.axis).toRotationMatrix() * s.R;
  return p;
}

Eigen::VectorXd contact_wrench(int dimension, const std::vector<Vec3>& a, const std::vector<Vec3>& f) {
  const int n = dimension == 2 ? 3 : 6;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(n);
  for (std::size_t k = 0; k < a.size(); ++k) {
    const Vec3 torque = a[k].cross(f[k]);
    if (dimension == 2) {
      w.head<2>() += f[k].head<2>();
      w[2] += torque.z();
    } else {
      w.head<3>() += f[k];
      w.tail<3>() += torque;
    }
  }
  return w;
}

Vec3 omega_of(int dimension, const Eigen::VectorXd& xd) {
  return dimension == 2 ? Vec3(0.0, 0.0, xd[2]) : Vec3(xd.tail<3>());
}

Context::Context(const ManipulationTask& task_, const Plan& plan_, const VerifyTolerances& tol_, Recorder& rec_)
    : task(task_), plan(plan_), tol(tol_), rec(rec_), scene(task_.scene), dim(scene.dimension),
      n(scene.pose_dim()), nf(static_cast<int>(scene.fingers.size())),
      rot_sign(task_.motion.rotate >= 0.0 ? 1.0 : -1.0), shape(scene.object.shape, dim) {
  for (int i = 0; i < nf; ++i) finger_of[scene.fingers[i].name] = i;
  offset.assign(static_cast<std::size_t>(nf) + 1, 0);
  for (int i = 0; i < nf; ++i) offset[i + 1] = offset[i] + scene.fingers[i].dofs();
}

const Phase* Context::task_phase(std::size_t i) const {
  return i < task_of.size() && task_of[i] < task.phases.size() ? &task.phases[task_of[i]] : nullptr;
}

bool Context::recompute_mu(const Pose& pose, const std::vector<Contact>& contacts, const Eigen::VectorXd& weights,
                           double& mu, std::string& why) {
  Grasp g;
  g.pose = pose;
  g.contacts = contacts;
  const EvalStatus st = evaluate_measure(scene, g, weights, mws);
  if (!st.ok() || !std::isfinite(mws.mu_T)) {
    why = st.ok() ? "non-finite measure" : st.message();
    return false;
  }
  mu = mws.mu_T;
  return true;
}

std::string phase_label(std::size_t i) { return "phases[" + std::to_string(i) + "]"; }

double mu_residual(double listed, double recomputed) {
  return std::abs(listed - recomputed) / std::max(std::abs(recomputed), 1e-6);
}

void resolve(Context& ctx) {
  const Plan& plan = ctx.plan;
  // Resolved phases: finger indices and body-fixed contacts; not ok when a finger is unusable.
  ctx.phases.assign(plan.phases.size(), ResolvedPhase{});
  for (std::size_t i = 0; i < plan.phases.size(); ++i) {
    const PlanPhase& ph = plan.phases[i];
    for (std::size_t k = 0; k < ph.fingers.size(); ++k) {
      const auto it = ctx.finger_of.find(ph.fingers[k]);
      const bool known = it != ctx.finger_of.end() && k < ph.contacts.size();
      ctx.phases[i].finger.push_back(known ? it->second : -1);
      if (!known) {
        ctx.phases[i].ok = false;
        continue;
      }
      Contact c;
      c.finger = it->second;
      c.p_OC = point3(ph.contacts[k]);
      ctx.phases[i].contacts.push_back(c);
    }
  }
  ctx.task_of.assign(plan.phases.size(), 0);
  std::size_t j = 0;
  for (std::size_t i = 1; i < plan.phases.size(); ++i) {
    const bool inserted = i - 1 < plan.events.size() && plan.events[i - 1].inserted.value_or(false);
    if (!inserted) ++j;
    ctx.task_of[i] = j;
  }
  ctx.sample_angle.assign(plan.samples.size(), 0.0);
  ctx.off_axis.assign(plan.samples.size(), 0.0);
  ctx.samples.resize(plan.samples.size());
  for (std::size_t s = 0; s < plan.samples.size(); ++s) {
    ctx.samples[s].pose = pose_of(plan.samples[s].pose, ctx.dim);
    ctx.sample_angle[s] = motion_angle(ctx.task, ctx.samples[s].pose, ctx.off_axis[s]);
  }
  for (std::size_t s = 0; s < plan.samples.size(); ++s) resolve_sample(ctx, s, ctx.samples[s]);
}

}  // namespace regrasp::verifier
