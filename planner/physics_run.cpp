// The physics replay's run (simulate_plan, planner/physics.hpp "The run"): the initial state at
// the plan's first sample, the perturbed world (PhysicsPerturbation: contact offsets, start pose,
// torque noise), the joint-pd gains Kp = w^2 M_ii, Kd = 2 zeta w M_ii, and every step's
// references (cubic Hermite q_plan, qd_plan; feedforward tau_ff linear within a phase, held
// across an instantaneous event; under the object controller a finger that touches nothing has
// the quintic Hermite of the samples' q, qd, qdd and its inverse dynamics instead,
// free_finger_reference), the controller's torques (joint PD
// tau = tau_ff + Kp (q_plan - q) + Kd (qd_plan - qd), or the object controller of
// planner/physics_controller.hpp for the holding fingers), the torque limits and MuJoCo's step;
// physics_measure.cpp measures each step. Conventions: core/MODEL.md (planar poses [x, y, phi],
// q1 from the base x axis, q2 relative to link 1), the plan's fields as core/io/FORMATS.md
// "Plan file" gives them.
#include "planner/physics_internal.hpp"
#include "planner/physics_handover.hpp"
#include "planner/physics_random.hpp"
#include "planner/transit_internal.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace regrasp::planner {
namespace detail {
namespace {

// ---- perturbations (PhysicsPerturbation) -------------------------------------------------------

// Per holding period, the tip sphere's position in its last link's frame while the period holds:
// the fingertip point plus contact_offset * L along the object's surface tangent at the planned
// contact, the tangent taken at the planned configuration of the period's first sample. Empty
// when no period is offset.
std::vector<Eigen::Vector3d> offset_tips(const Plan& plan, const ModelSpec& spec, const std::vector<HoldingPeriod>& periods,
                                         const std::vector<std::array<int, 2>>& finger_joints, const PhysicsOptions& o) {
  const std::vector<double>& offset = o.perturbation.contact_offset;
  if (std::none_of(offset.begin(), offset.end(), [](double v) { return v != 0.0; })) return {};
  std::vector<Eigen::Vector3d> tips;
  for (std::size_t pi = 0; pi < periods.size(); ++pi) {
    const HoldingPeriod& hp = periods[pi];
    const Finger& f = spec.task.scene.fingers[hp.finger];
    const double delta = pi < offset.size() ? offset[pi] * spec.length : 0.0;
    std::size_t k = 0;
    while (k + 1 < plan.samples.size() && plan.samples[k].t + kTimeEps < hp.t_start) ++k;
    const PlanSample& s = plan.samples[k];
    const double link = f.base_angle + s.q[finger_joints[hp.finger][0]] + s.q[finger_joints[hp.finger][1]];
    const double a = s.pose.phi - link;  // object frame -> last link frame
    const Vec2 t(std::cos(a) * hp.tangent.x() - std::sin(a) * hp.tangent.y(),
                 std::sin(a) * hp.tangent.x() + std::cos(a) * hp.tangent.y());
    tips.emplace_back(f.planar_links[1].length + delta * t.x(), delta * t.y(), 0.0);
  }
  return tips;
}

// The fingers that hold at the start close on the object where the perturbed start pose put it
// (PhysicsPerturbation::start): each such fingertip moves with its planned body point, from
// x_0 + R(phi_0) r to x_0' + R(phi_0') r, by the finger's closed-form IK (its own elbow branch).
// Writes the joint angles into q (the plan's first sample's, hand order); a finger whose target
// is out of reach keeps the plan's angles, and its gap is then the start grace's to close.
void close_on_start_pose(const Plan& plan, const ModelSpec& spec, const std::vector<HoldingPeriod>& periods,
                         const std::vector<std::array<int, 2>>& finger_joints, const Eigen::Vector3d& start,
                         Eigen::VectorXd& q) {
  const PlanSample& s0 = plan.samples[0];
  const Vec2 x0(s0.pose.position.x(), s0.pose.position.y());
  const Vec2 x1 = x0 + spec.length * start.head<2>();
  const Eigen::Rotation2Dd R0(s0.pose.phi), R1(s0.pose.phi + start.z());
  for (const HoldingPeriod& hp : periods) {
    if (hp.t_start > s0.t + kTimeEps) continue;
    const Finger& f = spec.task.scene.fingers[static_cast<std::size_t>(hp.finger)];
    const std::array<int, 2>& jj = finger_joints[static_cast<std::size_t>(hp.finger)];
    FingerVec qf = FingerVec::Zero();
    qf[0] = q[jj[0]];
    qf[1] = q[jj[1]];
    FingerKinematics fk;
    forward_kinematics(f, qf, fk);
    const Vec2 move = (x1 + R1 * hp.contact) - (x0 + R0 * hp.contact);
    const Vec3 target = fk.tip + Vec3(move.x(), move.y(), 0.0);
    FingerVec qs = qf;
    if (inverse_kinematics(f, 2, target, qs) != IkStatus::Ok) continue;
    q[jj[0]] = nearest_turn(qs[0], qf[0]);  // the planned angles' turns (core/kinematics.hpp)
    q[jj[1]] = nearest_turn(qs[1], qf[1]);
  }
}

// The noise of joint a over sample interval k, in [-1, 1): a hash of (seed, k, a).
double torque_noise_unit(std::uint64_t seed, int k, int a) {
  return symmetric_unit(splitmix64(splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(k))) + static_cast<std::uint64_t>(a)));
}

}  // namespace

void free_finger_reference(const Finger& finger, const Vec3& gravity, const PlanSample& sa, const PlanSample& sb,
                           double h, double u, const std::array<int, 2>& joints, Eigen::VectorXd& qref,
                           Eigen::VectorXd& qdref, Eigen::VectorXd& ff) {
  // The quintic Hermite from (q, qd, qdd) at both samples: the transit's segment with both ends'
  // velocities and accelerations given (transit_internal::segment_state).
  FingerVec qa = FingerVec::Zero(), qb = qa, va = qa, vb = qa, aa = qa, ab = qa;
  for (int i = 0; i < 2; ++i) {
    const int a = joints[static_cast<std::size_t>(i)];
    qa[i] = sa.q[a], qb[i] = sb.q[a], va[i] = sa.qd[a], vb[i] = sb.qd[a], aa[i] = sa.qdd[a], ab[i] = sb.qdd[a];
  }
  JointState js;
  transit_internal::segment_state(qa, 0.0, qb, h, &va, &aa, &vb, &ab, u * h, js);
  FingerKinematics fk;
  forward_kinematics(finger, js.q, fk);
  FingerDynamics dyn;
  finger_dynamics(finger, fk, gravity, nullptr, dyn);
  const FingerVec tau = dyn.M_H * js.qdd + finger_coriolis(finger, js.q, js.qd) + dyn.g_H;
  for (int i = 0; i < 2; ++i) {
    const int a = joints[static_cast<std::size_t>(i)];
    qref[a] = js.q[i];
    qdref[a] = js.qd[i];
    ff[a] = tau[i];
  }
}

}  // namespace detail

PhysicsReport simulate_plan(const Task& task, const Plan& plan, const PhysicsOptions& o) {
  using Clock = std::chrono::steady_clock;
  using namespace detail;
  const auto wall0 = Clock::now();
  if (!(o.timestep > 0.0)) throw PhysicsError("physics: the timestep must be > 0");
  const ModelSpec spec = model_spec(task, plan, o);
  const Scene& scene = spec.task.scene;
  const int nf = static_cast<int>(scene.fingers.size());
  const int ns = static_cast<int>(plan.samples.size());
  if (ns < 2) throw PhysicsError("physics: the plan needs at least two samples");
  if (plan.phases.empty()) throw PhysicsError("physics: the plan has no phases");

  ModelPtr model = load_mjcf(mjcf_text(plan, spec, o));
  mjModel* m = model.get();
  DataPtr data(mj_makeData(m));
  mjData* d = data.get();
  std::string first_warning;
  warning_sink = &first_warning;
  struct SinkReset {
    ~SinkReset() { warning_sink = nullptr; }
  } sink_reset;

  auto id = [&](mjtObj type, const std::string& name) {
    const int i = mj_name2id(m, type, name.c_str());
    if (i < 0) throw PhysicsError("physics: model has no " + name);
    return i;
  };

  // Plan joint a <-> MuJoCo joint, dof, actuator (the plan's joints are the hand's, model_spec).
  const int nj = static_cast<int>(plan.joint_names.size());
  std::vector<int> qadr(nj), dadr(nj), act(nj);
  std::vector<std::array<int, 2>> finger_joints(nf);  // plan joints of each finger's q1, q2
  std::vector<double> tlim(nj, std::numeric_limits<double>::infinity());
  for (int j = 0; j < nf; ++j) {
    const Finger& f = scene.fingers[j];
    for (int i = 0; i < 2; ++i) {
      const std::string jn = f.name + "/q" + std::to_string(i + 1);
      const auto it = std::find(plan.joint_names.begin(), plan.joint_names.end(), jn);
      const int a = static_cast<int>(it - plan.joint_names.begin());
      const int mj = id(mjOBJ_JOINT, jn);
      qadr[a] = m->jnt_qposadr[mj];
      dadr[a] = m->jnt_dofadr[mj];
      act[a] = id(mjOBJ_ACTUATOR, jn);
      finger_joints[j][i] = a;
      if (static_cast<int>(f.torque_limits.size()) > i) tlim[a] = f.torque_limits[i];
    }
  }
  const int ox = m->jnt_qposadr[id(mjOBJ_JOINT, "object/x")];
  const int oy = m->jnt_qposadr[id(mjOBJ_JOINT, "object/y")];
  const int ophi = m->jnt_qposadr[id(mjOBJ_JOINT, "object/phi")];
  const int vx = m->jnt_dofadr[id(mjOBJ_JOINT, "object/x")];
  const int vy = m->jnt_dofadr[id(mjOBJ_JOINT, "object/y")];
  const int vphi = m->jnt_dofadr[id(mjOBJ_JOINT, "object/phi")];
  const int object_geom_id = id(mjOBJ_GEOM, "object");
  std::vector<int> tip_geom(nf), last_body(nf);
  for (int j = 0; j < nf; ++j) {
    tip_geom[j] = id(mjOBJ_GEOM, scene.fingers[j].name + "/tip");
    last_body[j] = id(mjOBJ_BODY, scene.fingers[j].name + "/link2");
  }
  const PlanSampleForces plan_forces = plan_sample_forces(plan, scene);

  // Who holds the object when (the handover windows), and the holding periods.
  const HandoverTimeline timeline(plan, scene);
  std::vector<HoldingPeriod> periods = holding_periods(plan, scene, timeline, spec.length);

  // Initial state: the first sample; the object's velocity from the first three poses.
  const PlanSample& s0 = plan.samples[0];
  auto pose3 = [&](int k) {
    const PlanSample& s = plan.samples[k];
    return Eigen::Vector3d(s.pose.position.x(), s.pose.position.y(), s.pose.phi);
  };
  d->qpos[ox] = s0.pose.position.x();
  d->qpos[oy] = s0.pose.position.y();
  d->qpos[ophi] = s0.pose.phi;
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  if (ns >= 3) {
    const double h = plan.samples[1].t - s0.t;
    v0 = (-3.0 * pose3(0) + 4.0 * pose3(1) - pose3(2)) / (2.0 * h);
  }
  d->qvel[vx] = v0.x();
  d->qvel[vy] = v0.y();
  d->qvel[vphi] = v0.z();
  const PhysicsPerturbation& pert = o.perturbation;
  if (!pert.start.isZero(0.0)) {  // PhysicsPerturbation::start
    d->qpos[ox] += pert.start.x() * spec.length;
    d->qpos[oy] += pert.start.y() * spec.length;
    d->qpos[ophi] += pert.start.z();
  }
  const std::vector<Eigen::Vector3d> tip_pos = offset_tips(plan, spec, periods, finger_joints, o);
  // The plan's RMS torque per joint (not its peak: a fast transit's peak is many times the
  // torque the joint applies while it holds).
  std::vector<double> noise_scale(nj, 0.0);
  for (const PlanSample& s : plan.samples)
    for (int a = 0; a < nj; ++a) noise_scale[a] += s.tau[a] * s.tau[a];
  for (int a = 0; a < nj; ++a) noise_scale[a] = std::sqrt(noise_scale[a] / static_cast<double>(plan.samples.size()));
  Eigen::VectorXd q_start = s0.q;
  if (!pert.start.isZero(0.0)) close_on_start_pose(plan, spec, periods, finger_joints, pert.start, q_start);
  for (int a = 0; a < nj; ++a) {
    d->qpos[qadr[a]] = q_start[a];
    d->qvel[dadr[a]] = s0.qd[a];
  }
  d->time = s0.t;
  mj_forward(m, d);

  PhysicsReport r;
  start_report(r, plan, spec, periods, o);
  // The servos: the options' frequency, else the one the plan was planned for, else the default.
  r.tracking_frequency = o.tracking_frequency > 0.0                   ? o.tracking_frequency
                         : spec.task.planner.servo_frequency > 0.0 ? spec.task.planner.servo_frequency
                                                                     : kDefaultTrackingFrequency;
  // The object controller's PD only drives fingers that touch nothing (physics_controller.hpp).
  if (o.controller == PhysicsController::Object && !(o.tracking_frequency > 0.0))
    r.tracking_frequency = o.object_control.free_frequency;

  // Gains from the diagonal of the hand's joint-space inertia with every joint at zero (the
  // stretched fingers: configuration-independent, and what the planner's servo stability check
  // assumes, core/stiffness.hpp).
  {
    DataPtr zero(mj_makeData(m));  // qpos0: every hinge at 0
    mj_forward(m, zero.get());
    std::vector<mjtNum> M(static_cast<std::size_t>(m->nv) * m->nv);
    mj_fullM(m, M.data(), zero->qM);
    r.kp.resize(nj);
    r.kd.resize(nj);
    const double w = r.tracking_frequency;
    for (int a = 0; a < nj; ++a) {
      const double mii = M[static_cast<std::size_t>(dadr[a]) * m->nv + dadr[a]];
      r.kp[a] = w * w * mii;
      r.kd[a] = 2.0 * o.tracking_damping * w * mii;
    }
  }

  const double t_begin = s0.t, t_final = plan.samples.back().t;
  const long steps = std::lround((t_final - t_begin) / o.timestep);
  r.steps = steps;
  r.duration = t_final - t_begin;
  r.torque_peak = Eigen::VectorXd::Zero(nj);
  Eigen::VectorXd torque_sq = Eigen::VectorXd::Zero(nj);
  Eigen::VectorXd ff(nj), qref(nj), qdref(nj);

  const RunContext ctx{o, spec.rho, t_begin, t_final, tip_geom, last_body, object_geom_id};
  Eigen::VectorXd cmd(nj);
  r.controller = controller_name(o.controller);
  std::unique_ptr<ObjectControlHook> object_hook;
  ObjectControlHook::Step control_step;
  if (o.controller == PhysicsController::Object) {
    object_hook = std::make_unique<ObjectControlHook>(plan, scene, o.object_control, finger_joints);
    control_step.q.resize(nj);
    control_step.qd.resize(nj);
    control_step.touching.assign(nf, 0);
    control_step.points.assign(nf, Vec2::Zero());
    control_step.f_meas.assign(nf, Vec2::Zero());
  }

  int k = 0;  // interpolation interval [t_k, t_k+1]
  for (long n = 0; n <= steps; ++n) {
    const double t = n == steps ? t_final : t_begin + static_cast<double>(n) * o.timestep;
    d->time = t;
    while (k + 2 < ns && plan.samples[k + 1].t <= t + kTimeEps) ++k;
    const PlanSample& sa = plan.samples[k];
    const PlanSample& sb = plan.samples[k + 1];
    const double h = sb.t - sa.t;
    const double u = std::clamp((t - sa.t) / h, 0.0, 1.0);
    const int phase = timeline.phase_at(t);
    const bool ff_steps = timeline.steps_between(sa.t, sb.t);
    const bool ff_left = timeline.phase_at(sa.t) == phase;  // across a step: the side of t
    const std::vector<int> holding = timeline.holds(t);
    for (int j = 0; j < nf; ++j) m->geom_contype[tip_geom[j]] = holding[static_cast<std::size_t>(j)] ? 1 : 0;
    for (std::size_t pi = 0; pi < tip_pos.size(); ++pi)  // PhysicsPerturbation::contact_offset
      if (covers(periods[pi], t, t_final))
        for (int i = 0; i < 3; ++i) m->geom_pos[3 * tip_geom[periods[pi].finger] + i] = tip_pos[pi][i];

    mj_step1(m, d);  // kinematics and collisions at the state of time t

    // Object pose against the plan (linear between samples).
    const Eigen::Vector3d plan_pose = (1.0 - u) * pose3(k) + u * pose3(k + 1);
    const Eigen::Vector3d sim_pose(d->qpos[ox], d->qpos[oy], d->qpos[ophi]);
    measure_pose(r, t, sim_pose, plan_pose);

    // Contacts of the holding periods that cover t.
    measure_contacts(r, periods, ctx, d, sim_pose, t);

    if (n == steps) break;

    // Feedforward and references.
    const double u2 = u * u, u3 = u2 * u;
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    const double d00 = 6 * u2 - 6 * u, d10 = 3 * u2 - 4 * u + 1, d01 = -6 * u2 + 6 * u, d11 = 3 * u2 - 2 * u;
    double step_peak = 0.0;
    int step_peak_joint = -1;
    bool saturated = false;
    for (int a = 0; a < nj; ++a) {
      qref[a] = h00 * sa.q[a] + h10 * h * sa.qd[a] + h01 * sb.q[a] + h11 * h * sb.qd[a];
      qdref[a] = (d00 * sa.q[a] + d10 * h * sa.qd[a] + d01 * sb.q[a] + d11 * h * sb.qd[a]) / h;
      // Within a phase, and across a windowed event, the torques are smooth; across an
      // instantaneous event every holding finger's force jumps (the grasp changes), so each side
      // keeps the torque of its own sample.
      if (!ff_steps) ff[a] = (1.0 - u) * sa.tau[a] + u * sb.tau[a];
      else ff[a] = ff_left ? sa.tau[a] : sb.tau[a];
    }
    // Under the object controller a finger that touches nothing tracks by computed torque on the
    // quintic reference (free_finger_reference); joint PD keeps the references above throughout.
    if (object_hook && o.object_control.free_computed_torque)
      for (int j = 0; j < nf; ++j)
        if (!holding[static_cast<std::size_t>(j)])
          free_finger_reference(scene.fingers[static_cast<std::size_t>(j)], scene.gravity, sa, sb, h, u,
                                finger_joints[static_cast<std::size_t>(j)], qref, qdref, ff);
    for (int a = 0; a < nj; ++a) {
      const double e = qref[a] - d->qpos[qadr[a]];
      if (std::abs(e) > r.max_tracking_error) {
        r.max_tracking_error = std::abs(e);
        r.max_tracking_error_joint = a;
        r.max_tracking_error_t = t;
      }
      cmd[a] = ff[a] + r.kp[a] * e + r.kd[a] * (qdref[a] - d->qvel[dadr[a]]);  // joint PD
    }
    if (object_hook) {  // the fingers in the grasp: the object controller (physics_controller.hpp)
      ObjectControlHook::Step& cs = control_step;
      cs.k = k;
      cs.dt = o.timestep;
      cs.u = u;
      cs.ff_steps = ff_steps;
      cs.ff_left = ff_left;
      for (int a = 0; a < nj; ++a) {
        cs.q[a] = d->qpos[qadr[a]];
        cs.qd[a] = d->qvel[dadr[a]];
      }
      cs.q_ref = qref;
      cs.qd_ref = qdref;
      cs.tau_ff = ff;
      cs.x = sim_pose;
      cs.xd = Eigen::Vector3d(d->qvel[vx], d->qvel[vy], d->qvel[vphi]);
      cs.holding = holding;
      for (int j = 0; j < nf; ++j) cs.touching[j] = 0;
      for (int i = 0; i < d->ncon; ++i)
        for (int j = 0; j < nf; ++j)
          if (ctx.tip_contact(d->contact[i], j)) cs.touching[j] = 1;
      for (const HoldingPeriod& hp : periods)
        if (covers(hp, t, t_final)) cs.points[hp.finger] = hp.contact;
      object_hook->apply(cs, cmd);
      for (int a = 0; a < nj; ++a)  // the guarded approach of the holding fingers out of the grasp
        cmd[a] += r.kp[a] * object_hook->seek_dq[a] + r.kd[a] * object_hook->seek_dqd[a];
    }
    for (int a = 0; a < nj; ++a) {
      double tau = cmd[a];
      if (std::abs(tau) >= tlim[a]) {
        tau = std::copysign(tlim[a], tau);
        saturated = true;
      }
      d->ctrl[act[a]] = tau;
      const double diff = std::abs(tau - ff[a]);
      torque_sq[a] += diff * diff;
      r.torque_peak[a] = std::max(r.torque_peak[a], diff);
      if (diff > step_peak) {
        step_peak = diff;
        step_peak_joint = a;
      }
    }
    if (step_peak > r.torque_peak_all) {
      r.torque_peak_all = step_peak;
      r.torque_peak_joint = step_peak_joint;
      r.torque_peak_t = t;
    }
    if (saturated) ++r.saturated_steps;
    if (pert.torque_noise > 0.0)  // PhysicsPerturbation::torque_noise, on top of any controller
      for (int a = 0; a < nj; ++a) {
        const double noise = pert.torque_noise * noise_scale[a] * torque_noise_unit(pert.torque_noise_seed, k, a);
        d->ctrl[act[a]] = std::clamp(d->ctrl[act[a]] + noise, -tlim[a], tlim[a]);
      }

    mj_step2(m, d);  // constraint forces at t, then the state of t + dt
    if (object_hook) control_step.f_meas = tip_forces(ctx, m, d);  // the fingertip force sensors

    // Contact forces against the plan's at the sample times (efc_force now solves the state of t).
    if (std::abs(t - sa.t) < 0.5 * o.timestep) {
      PhysicsTraceSample ts;
      ts.t = t;
      ts.pose = sim_pose;
      ts.plan_pose = pose3(k);
      ts.force = object_hook ? control_step.f_meas : tip_forces(ctx, m, d);
      measure_sample(r, periods, plan_forces, k, std::move(ts), o);
    }

    // Warnings: a bad acceleration resets mjData, so the run stops at the first fatal one.
    for (int i = 0; i < mjNWARNING; ++i)
      if (warning_fatal(i) && d->warning[i].number > 0 && r.stopped.empty())
        r.stopped = std::string("MuJoCo warning ") + warning_name(i) + " at t = " + fmt("%.4g", t) + " s" +
                    (first_warning.empty() ? "" : " (" + first_warning + ")");
    if (!r.stopped.empty()) break;
  }

  finish_report(r, d, periods, torque_sq, steps);

  if (object_hook) r.object_control = object_hook->report;

  // Verdict.
  judge(r);
  r.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  return r;
}

}  // namespace regrasp::planner
