// The verifier's motion and dynamics checks (core/verify.hpp): `closure` (eq. (1), (5) of
// core/MODEL.md), `motion` (the task's rotation about the mass centre; x_O', x_O'' against
// central differences of the poses), `object_dynamics` (eq. (3)), `finger_dynamics` (eq. (2)),
// `joint_limits` and `torque_limits` (core/collision.hpp margins), `collision` (clearance,
// core/collision.hpp) and `mu_T` (eq. (19), core/measure.hpp).
#include "core/verify_internal.hpp"

#include <algorithm>
#include <cmath>

namespace regrasp::verifier {

void check_closure(Context& ctx) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    if (!st.closure.evaluated) return;
    if (!st.closure.valid)
      ctx.rec.condition(kClosure, S, t, false, "contacts do not fix the object's motion (W has rank " +
                                                   std::to_string(st.closure.rank) + " < " + std::to_string(ctx.n) + ")");
    else
      ctx.rec.value(kClosure, S, t, st.closure.residual, ctx.tol.closure,
                    "fingertip velocities / accelerations off a rigid motion with the object (relative)");
  });
}

void check_motion(Context& ctx) {
  const Plan& plan = ctx.plan;
  const ManipulationTask& task = ctx.task;
  const VerifyTolerances& tol = ctx.tol;
  const int dim = ctx.dim, n = ctx.n;
  // Motion path: rotation about the mass centre from the start.
  for (std::size_t si = 0; si < plan.samples.size(); ++si) {
    const int S = static_cast<int>(si);
    const double t = plan.samples[si].t;
    const Pose& pose = ctx.samples[si].pose;
    const double pos_err = (pose.position - task.motion.start.position).head(dim).norm();
    ctx.rec.value(kMotion, S, t, pos_err, tol.position, "mass centre moved from the motion's start by");
    if (dim == 3) ctx.rec.value(kMotion, S, t, ctx.off_axis[si], tol.angle, "rotation off the motion's axis (rad)");
    const double ang = ctx.sample_angle[si] * ctx.rot_sign;
    const double total = std::abs(task.motion.rotate);
    ctx.rec.value(kMotion, S, t, std::max({0.0, -ang, ang - total}), tol.angle, "angle outside [0, rotate] by (rad)");
    if (si + 1 == plan.samples.size())
      ctx.rec.value(kMotion, S, t, std::abs(ang - total), tol.angle, "last sample short of the full rotation by (rad)");
    if (si == 0) ctx.rec.value(kMotion, S, t, std::abs(ang), tol.angle, "first sample away from the start angle by (rad)");
  }

  // Motion: closure derivatives vs central differences of the poses.
  for (std::size_t si = 1; si + 1 < plan.samples.size(); ++si) {
    const SampleState& m0 = ctx.samples[si - 1];
    const SampleState& m1 = ctx.samples[si];
    const SampleState& m2 = ctx.samples[si + 1];
    if (!(m0.closure.valid && m1.closure.valid && m2.closure.valid)) continue;
    const double t = plan.samples[si].t;
    const double hm = t - plan.samples[si - 1].t, hp = plan.samples[si + 1].t - t;
    if (!(hm > 0.0 && hp > 0.0)) continue;
    Eigen::VectorXd d_minus(n), d_plus(n);  // pose differences (rotation vectors for spatial)
    if (dim == 2) {
      d_minus << m1.pose.position.x() - m0.pose.position.x(), m1.pose.position.y() - m0.pose.position.y(),
          m1.pose.phi - m0.pose.phi;
      d_plus << m2.pose.position.x() - m1.pose.position.x(), m2.pose.position.y() - m1.pose.position.y(),
          m2.pose.phi - m1.pose.phi;
    } else {
      d_minus << m1.pose.position - m0.pose.position, log_rotation(m1.pose.R * m0.pose.R.transpose());
      d_plus << m2.pose.position - m1.pose.position, log_rotation(m2.pose.R * m1.pose.R.transpose());
    }
    const double h = 0.5 * (hm + hp);
    const Eigen::VectorXd v_fd = (d_minus + d_plus) / (hm + hp);
    const Eigen::VectorXd a_fd = (d_plus / hp - d_minus / hm) / h;
    // Truncation estimates from the closure's exact x_O'': x''' ~ dx''/dt, x'''' ~ d^2 x''/dt^2.
    const Eigen::VectorXd jerk = (m2.closure.xdd - m0.closure.xdd) / (hm + hp);
    const Eigen::VectorXd snap = ((m2.closure.xdd - m1.closure.xdd) / hp - (m1.closure.xdd - m0.closure.xdd) / hm) / h;
    const int S = static_cast<int>(si);
    const double tv = tol.fd_floor + tol.fd_safety * h * h / 6.0 * jerk.cwiseAbs().maxCoeff();
    const double ta = tol.fd_floor + tol.fd_safety * h * h / 12.0 * snap.cwiseAbs().maxCoeff();
    ctx.rec.value(kMotion, S, t, (v_fd - m1.closure.xd).cwiseAbs().maxCoeff(), tv,
                  "x_O' from the fingers vs central difference of the poses");
    ctx.rec.value(kMotion, S, t, (a_fd - m1.closure.xdd).cwiseAbs().maxCoeff(), ta,
                  "x_O'' from the fingers vs central difference of the poses");
  }
}

// Object dynamics (3), with x_O'' from the closure, where every holding finger lists its force.
void check_object_dynamics(Context& ctx) {
  const Scene& scene = ctx.scene;
  const int dim = ctx.dim, n = ctx.n;
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    if (!st.closure.valid || !st.forces_complete) return;
    const Pose& pose = st.pose;
    const Vec3 w = omega_of(dim, st.closure.xd);
    const double m = scene.object.mass;
    Eigen::MatrixXd M_O = Eigen::MatrixXd::Zero(n, n);
    Eigen::VectorXd g_O = Eigen::VectorXd::Zero(n), h_O = Eigen::VectorXd::Zero(n);
    if (dim == 2) {
      M_O.diagonal() << m, m, scene.object.inertia_planar;
      g_O.head<2>() = -m * scene.gravity.head<2>();
    } else {
      const Mat3 I_U = pose.R * scene.object.inertia * pose.R.transpose();
      M_O.topLeftCorner<3, 3>() = m * Mat3::Identity();
      M_O.bottomRightCorner<3, 3>() = I_U;
      g_O.head<3>() = -m * scene.gravity;
      h_O.tail<3>() = w.cross(I_U * w);
    }
    const Eigen::VectorXd r = M_O * st.closure.xdd + h_O + g_O - contact_wrench(dim, st.a, st.force);
    double fscale = m * scene.gravity.norm();
    for (const Vec3& f : st.force) fscale = std::max(fscale, f.norm());
    ctx.rec.value(kObjectDynamics, S, t, r.cwiseAbs().maxCoeff(), ctx.tol.dynamics * (1.0 + fscale),
                  "|M_O x_O'' + h_O + g_O - W f_C|");
  });
}

// Finger dynamics (2): contacting fingers with their force, free fingers without.
void check_finger_dynamics(Context& ctx) {
  const Scene& scene = ctx.scene;
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (int i = 0; i < ctx.nf; ++i) {
      const Finger& f = scene.fingers[i];
      const int d = f.dofs();
      FingerVec expect = finger_inertia(f, st.fk[i]) * st.qdd[i] + finger_coriolis(f, st.q[i], st.qd[i]) +
                         finger_gravity(f, st.fk[i], scene.gravity);
      double fscale = 1.0 + max_abs(expect, d);
      if (st.in_contact[i] && st.force_of[i]) {
        const Vec3 fc = point3(st.force_of[i]->force);
        expect += st.fk[i].J.transpose() * fc;
        fscale = std::max(fscale, 1.0 + max_abs(expect, d));
      }
      if (!st.in_contact[i] || st.force_of[i])
        ctx.rec.value(kFingerDynamics, S, t, max_abs(st.tau[i] - expect, d), ctx.tol.dynamics * fscale,
                      "finger \"" + f.name + "\"" + (st.in_contact[i] ? " (in contact)" : " (free)") +
                          ": |tau - inverse dynamics|");
    }
  });
}

namespace {

// Margins of q (joint limits) or of the listed tau (torque limits) of every finger with limits.
void limit_margins(Context& ctx, Check check, bool torque) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (int i = 0; i < ctx.nf; ++i) {
      const Finger& f = ctx.scene.fingers[i];
      if (torque ? f.torque_limits.empty() : f.joint_limits.empty()) continue;
      ctx.rec.value(check, S, t, torque ? torque_limit_margin(f, st.tau[i]) : joint_limit_margin(f, st.q[i]),
                    ctx.tol.limit, "finger \"" + f.name + (torque ? "\": torque limit margin" : "\": joint limit margin"));
    }
  });
}

}  // namespace

void check_joint_limits(Context& ctx) { limit_margins(ctx, kJointLimits, false); }

void check_torque_limits(Context& ctx) { limit_margins(ctx, kTorqueLimits, true); }

// The clearance resolve() computed: contacting fingers, and a finger released at this very
// sample, touch the object at their tip and get the tip exclusion.
void check_collision(Context& ctx) {
  const Scene& scene = ctx.scene;
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    const ClearanceResult& cr = st.clearance;
    const std::vector<FingerState>& states = st.states;
    if (std::isfinite(cr.clearance)) {
      std::string who = cr.state_a >= 0 ? "finger \"" + scene.fingers[states[cr.state_a].finger].name + "\" link " +
                                              std::to_string(cr.link_a + 1)
                                        : std::string("?");
      who += cr.state_b < 0 ? " vs the object"
                            : " vs finger \"" + scene.fingers[states[cr.state_b].finger].name + "\" link " +
                                  std::to_string(cr.link_b + 1);
      ctx.rec.value(kCollision, S, t, cr.clearance, ctx.tol.clearance, who + ": clearance");
    }
  });
}

// mu_T (19) of the phase's grasp (inside a window too) under its task phase's weights.
void check_mu_T(Context& ctx) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    const double listed = ctx.plan.samples[static_cast<std::size_t>(S)].mu_T;
    const auto p = static_cast<std::size_t>(st.phase);
    const Phase* tp = ctx.task_phase(p);
    const Eigen::VectorXd& weights = tp ? tp->weights : ctx.plan.phases[p].weights;
    double mu = 0.0;
    std::string why;
    if (!ctx.recompute_mu(st.pose, ctx.phases[p].contacts, weights, mu, why)) {  // the phase's k-contact grasp
      ctx.rec.condition(kMuT, S, t, false, "grasp cannot be evaluated: " + why);
      return;
    }
    ctx.rec.value(kMuT, S, t, mu_residual(listed, mu), ctx.tol.mu_T,
                  "mu_T " + num(listed) + " vs recomputed " + num(mu) + ": relative error");
    // The time-normalised value, where the plan lists one, from the same dynamics.
    const std::optional<double>& listed_n = ctx.plan.samples[static_cast<std::size_t>(S)].mu_T_normalised;
    if (!listed_n) return;
    if (!rescale_measure(weights, ctx.mws, MeasureScale::TimeNormalised).ok()) {
      ctx.rec.condition(kMuT, S, t, false, "mu_T_normalised listed, but the grasp has no time scale (no gravity)");
      return;
    }
    ctx.rec.value(kMuT, S, t, mu_residual(*listed_n, ctx.mws.mu_T), ctx.tol.mu_T,
                  "mu_T_normalised " + num(*listed_n) + " vs recomputed " + num(ctx.mws.mu_T) + ": relative error");
  });
}

void check_joint_motion(Context& ctx) {
  const Plan& plan = ctx.plan;
  for (std::size_t k = 1; k < plan.samples.size(); ++k) {
    const PlanSample& a = plan.samples[k - 1];
    const PlanSample& b = plan.samples[k];
    const double dt = b.t - a.t;
    if (!(dt > 0.0)) continue;  // the time check's business
    double worst = 0.0;
    Eigen::Index worst_j = 0;
    for (Eigen::Index j = 0; j < b.q.size(); ++j) {  // validate_plan: one entry per joint name
      const double r = b.q[j] - a.q[j] - 0.5 * dt * (a.qd[j] + b.qd[j]) - dt * dt / 12.0 * (a.qdd[j] - b.qdd[j]);
      if (std::abs(r) > worst) {
        worst = std::abs(r);
        worst_j = j;
      }
    }
    ctx.rec.value(kJointMotion, static_cast<int>(k), b.t, worst, ctx.tol.joint_step,
                  "joint \"" + plan.joint_names[static_cast<std::size_t>(worst_j)] + "\": q from samples[" +
                      std::to_string(k - 1) +
                      "] does not follow qd, qdd (a jump)");
  }
}

}  // namespace regrasp::verifier
