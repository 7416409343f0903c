// The time-indexed plan: the holding forces and joint dynamics at each sample, handover windows
// and the schedule (see schedule.hpp; the rotation profile and the closure: schedule_motion.cpp).
#include "planner/schedule.hpp"

#include "core/constants.hpp"
#include "core/contact.hpp"
#include "core/dynamics.hpp"
#include "core/kinematics.hpp"
#include "core/measure.hpp"
#include "core/holding.hpp"
#include "core/shape.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <cmath>
#include <limits>

namespace regrasp::planner {

namespace {

// The holding forces (3)-(4) of one grasp at t: f_C = W# (M_O x_O'' + g_O) + E lambda, with the
// smallest squeeze along the LP's best internal force that reaches margins.squeeze in the cones
// of mu (1 - margins.friction) at every load of margins.mass (core/holding.hpp ForceMargins).
// `margin` is the nominal force's margin in the task's own cones.
struct GraspForces {
  Eigen::VectorXd f_C;      // 2 per contact
  Eigen::MatrixXd normals;  // inward unit normals (U), one column per contact
  Eigen::VectorXd lambda;
  double margin = 0.0;
};

bool grasp_forces(const Scene& scene, const RotationProfile& profile, const std::vector<Contact>& contacts, double t,
                  const ForceMargins& margins, GraspForces& out, std::string& error) {
  const Pose pose = profile.pose(t);
  Grasp grasp;
  grasp.pose = pose;
  grasp.contacts = contacts;
  const int k = static_cast<int>(contacts.size());
  Workspace ws;
  const EvalStatus st = evaluate_dynamics(scene, grasp, ws, /*with_G=*/false);
  if (!st.ok()) {
    error = st.message();
    return false;
  }
  out.normals.resize(2, k);
  const PlanarShape shape(scene.object.shape);
  for (int i = 0; i < k; ++i) {
    const Vec2 n_O = shape.normal_at(contacts[i].p_OC.head<2>());
    out.normals.col(i) = pose.R.topLeftCorner<2, 2>() * n_O;
  }
  // The squeeze (the smallest multiple of the LP's best internal force that reaches
  // margins.squeeze: hundreds of newtons at the LP's own, which joint-space servos cannot hold
  // stiffly; the MuJoCo replay diverged) and the forces: core/holding.hpp.
  const HoldingForces h = holding_forces(ws, profile.acceleration_vector(t), out.normals, scene.object.friction, margins);
  if (!h.finite()) {
    error = "holding: no finite internal force";
    return false;
  }
  out.lambda = h.lambda;
  out.f_C = h.f_C;
  if (out.lambda.size() > 0) {
    ConeParams cone;
    cone.mu = scene.object.friction;
    out.margin = grasp_margin(out.f_C, out.normals, cone).margin;
  } else {
    out.margin = h.best.margin;
  }
  return true;
}

// Joint states and torques of every finger at t, given the contacts in force and their forces:
// contacting fingers from the kinematic closure, tau = M_H qdd + h_H + g_H + J^T f; the others
// from `free` (or `rest`), tau = M_H qdd + h_H + g_H. Fills q, qd, qdd, tau, forces, normals,
// fingers of `out`.
bool joint_dynamics(const Scene& scene, const RotationProfile& profile, const std::vector<Contact>& contacts,
                    const std::vector<Eigen::Vector2d>& forces, const std::vector<Eigen::Vector2d>& normals, double t,
                    const std::vector<const FreeMotion*>& free, const std::vector<FingerVec>& rest,
                    SampleDynamics& out, std::string& error) {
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
  out.fingers.clear();
  std::vector<bool> in_contact(static_cast<std::size_t>(nf), false);
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const Contact& c = contacts[i];
    const Finger& f = scene.fingers[c.finger];
    in_contact[c.finger] = true;
    JointState js;
    if (!contact_joint_state(scene, profile, c, t, js)) {
      error = "finger \"" + f.name + "\" cannot follow its contact";
      return false;
    }
    FingerKinematics fk;
    forward_kinematics(f, js.q, fk);
    const Vec3 force3(forces[i].x(), forces[i].y(), 0.0);
    // (2): M_H q'' + h_H + g_H = tau - J^T f_C.
    const FingerVec tau = finger_inertia(f, fk) * js.qdd + finger_coriolis(f, js.q, js.qd) +
                          finger_gravity(f, fk, scene.gravity) + fk.J.transpose() * force3;
    const int d = f.dofs();
    out.q.segment(offset[c.finger], d) = js.q.head(d);
    out.qd.segment(offset[c.finger], d) = js.qd.head(d);
    out.qdd.segment(offset[c.finger], d) = js.qdd.head(d);
    out.tau.segment(offset[c.finger], d) = tau.head(d);
    out.forces.push_back(forces[i]);
    out.normals.push_back(normals[i]);
    out.fingers.push_back(c.finger);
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
  return true;
}

// Both values (core/measure.hpp): the raw mu_T, and the time-normalised one where it is defined.
bool measure_at(const Scene& scene, const RotationProfile& profile, const GraspPhase& phase, double t, double& mu,
                std::optional<double>& mu_normalised, std::string& error) {
  Grasp grasp;
  grasp.pose = profile.pose(t);
  grasp.contacts = phase.contacts;
  MeasureWorkspace mws;
  const EvalStatus st = evaluate_measure(scene, grasp, phase.weights, mws);
  if (!st.ok()) {
    error = st.message();
    return false;
  }
  mu = mws.mu_T;
  mu_normalised.reset();
  if (rescale_measure(phase.weights, mws, MeasureScale::TimeNormalised).ok()) mu_normalised = mws.mu_T;
  return true;
}

}  // namespace

bool sample_dynamics(const Scene& scene, const RotationProfile& profile, const GraspPhase& phase, double t,
                     const std::vector<const FreeMotion*>& free, const std::vector<FingerVec>& rest,
                     SampleDynamics& out, std::string& error, const ForceMargins& margins) {
  GraspForces g;
  if (!grasp_forces(scene, profile, phase.contacts, t, margins, g, error)) return false;
  std::vector<Eigen::Vector2d> forces, normals;
  for (std::size_t i = 0; i < phase.contacts.size(); ++i) {
    forces.push_back(g.f_C.segment<2>(2 * static_cast<Eigen::Index>(i)));
    normals.push_back(g.normals.col(static_cast<Eigen::Index>(i)));
  }
  if (!joint_dynamics(scene, profile, phase.contacts, forces, normals, t, free, rest, out, error)) return false;
  out.lambda = g.lambda;
  out.holding_margin = g.margin;
  return measure_at(scene, profile, phase, t, out.mu_T, out.mu_T_normalised, error);
}

bool handover_dynamics(const Scene& scene, const RotationProfile& profile, const GraspPhase& before,
                       const GraspPhase& after, const HandoverWindow& window, double t,
                       const std::vector<const FreeMotion*>& free, const std::vector<FingerVec>& rest,
                       SampleDynamics& out, std::string& error, const ForceMargins& margins) {
  GraspForces g_out, g_in;
  if (!grasp_forces(scene, profile, before.contacts, t, margins, g_out, error)) {
    error = "the outgoing grasp: " + error;
    return false;
  }
  if (!grasp_forces(scene, profile, after.contacts, t, margins, g_in, error)) {
    error = "the incoming grasp: " + error;
    return false;
  }
  const double a = handover_blend(window, t);
  const bool switched = t >= window.t_switch;
  // The contacts in force: the current grasp's (the incoming one from t_switch on) and then the
  // other grasp's finger that it lacks (the regrasping finger before the switch, the releasing one
  // from it on). A finger that keeps holding has the same contact in both grasps.
  const GraspPhase& first = switched ? after : before;
  const GraspPhase& second = switched ? before : after;
  std::vector<Contact> contacts = first.contacts;
  for (const Contact& c : second.contacts) {
    const bool listed = std::any_of(contacts.begin(), contacts.end(), [&](const Contact& x) { return x.finger == c.finger; });
    if (!listed) contacts.push_back(c);
  }
  const auto force_in = [](const GraspPhase& ph, const GraspForces& g, int finger, Eigen::Vector2d& f,
                           Eigen::Vector2d& n) {
    for (std::size_t i = 0; i < ph.contacts.size(); ++i)
      if (ph.contacts[i].finger == finger) {
        f = g.f_C.segment<2>(2 * static_cast<Eigen::Index>(i));
        n = g.normals.col(static_cast<Eigen::Index>(i));
        return true;
      }
    f.setZero();
    return false;
  };
  std::vector<Eigen::Vector2d> forces, normals;
  Eigen::VectorXd f_all(2 * static_cast<Eigen::Index>(contacts.size()));
  Eigen::MatrixXd n_all(2, static_cast<Eigen::Index>(contacts.size()));
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    Eigen::Vector2d fo, fi, no, ni;
    const bool ho = force_in(before, g_out, contacts[i].finger, fo, no);
    const bool hi = force_in(after, g_in, contacts[i].finger, fi, ni);
    forces.push_back((1.0 - a) * fo + a * fi);
    normals.push_back(ho ? no : ni);
    (void)hi;
    f_all.segment<2>(2 * static_cast<Eigen::Index>(i)) = forces.back();
    n_all.col(static_cast<Eigen::Index>(i)) = normals.back();
  }
  if (!joint_dynamics(scene, profile, contacts, forces, normals, t, free, rest, out, error)) return false;
  ConeParams cone;
  cone.mu = scene.object.friction;
  out.lambda = switched ? g_in.lambda : g_out.lambda;
  out.holding_margin = grasp_margin(f_all, n_all, cone).margin;
  return measure_at(scene, profile, first, t, out.mu_T, out.mu_T_normalised, error);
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

std::vector<HandoverWindow> phase_windows(const Task& task, const std::vector<GraspPhase>& phases) {
  return phase_windows(RotationProfile(task.motion), task.planner.handover_time, phases);
}

std::vector<HandoverWindow> phase_windows(const RotationProfile& profile, double handover_time,
                                          const std::vector<GraspPhase>& phases) {
  std::vector<double> switches;
  for (std::size_t p = 1; p < phases.size(); ++p) switches.push_back(profile.time_at(phases[p].from));
  std::vector<HandoverWindow> w = handover_windows(switches, profile.duration(), handover_time);
  // A half-width the search fixed (movable switches: from their ranges' narrowest gaps).
  for (std::size_t p = 1; p < phases.size(); ++p)
    if (phases[p].handover_half >= 0.0) {
      w[p - 1].t_contact = w[p - 1].t_switch - phases[p].handover_half;
      w[p - 1].t_release = w[p - 1].t_switch + phases[p].handover_half;
    }
  return w;
}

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

  // Handover windows (the header comment); windows[p - 1] belongs to the switch into phase p.
  const std::vector<HandoverWindow> windows = phase_windows(task, in.phases);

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
    const HandoverWindow& w = windows[p - 1];
    if (w.t_release > w.t_contact) {
      ev.t_contact = w.t_contact;
      ev.t_release = w.t_release;
    }
    if (in.phases[p].inserted) ev.inserted = true;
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
    // The window that holds t, if any: the switch into phase p (t >= t_switch) or into p + 1.
    int window = -1;
    if (p > 0 && t <= windows[p - 1].t_release && windows[p - 1].t_release > windows[p - 1].t_contact)
      window = static_cast<int>(p) - 1;
    if (p + 1 < in.phases.size() && t >= windows[p].t_contact && windows[p].t_release > windows[p].t_contact)
      window = static_cast<int>(p);
    std::string err;
    const bool ok = window < 0
                        ? sample_dynamics(scene, profile, in.phases[p], t, free, in.rest, sd, err,
                                          in.feasibility.force_margins())
                        : handover_dynamics(scene, profile, in.phases[static_cast<std::size_t>(window)],
                                            in.phases[static_cast<std::size_t>(window) + 1],
                                            windows[static_cast<std::size_t>(window)], t, free, in.rest, sd, err,
                                            in.feasibility.force_margins());
    if (!ok) {
      result.error = "plan: at t = " + std::to_string(t) + " s: " + err;
      return result;
    }
    if (in.recheck) {
      // The k-contact grasps whose forces the sample uses: both in a window.
      std::vector<std::size_t> used{p};
      if (window >= 0) used = {static_cast<std::size_t>(window), static_cast<std::size_t>(window) + 1};
      FeasibilityOptions opt = in.feasibility;
      opt.object_acceleration = profile.acceleration_vector(t);
      for (std::size_t g : used) {
        const GraspCheck chk = check_grasp(scene, profile.pose(t), in.phases[g].contacts, Eigen::VectorXd(), opt);
        if (!chk.ok()) {
          result.error = "plan: at t = " + std::to_string(t) + " s the grasp of phase " + std::to_string(g) +
                         (g == p ? "" : " (in the handover window of its switch)") + " fails: " + chk.message();
          return result;
        }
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
    std::vector<bool> touching(scene.fingers.size(), false);
    for (std::size_t i = 0; i < sd.forces.size(); ++i) {
      PlanContactForce cf;
      cf.finger = scene.fingers[static_cast<std::size_t>(sd.fingers[i])].name;
      cf.force = sd.forces[i];
      cf.normal = Eigen::VectorXd(sd.normals[i]);
      s.contact_forces.push_back(cf);
      touching[static_cast<std::size_t>(sd.fingers[i])] = true;
    }
    // A finger in contact is never in transit (a transit's ends touch the contact).
    std::vector<std::string> moving;
    for (const FreeMotion* m : free)
      if (!touching[static_cast<std::size_t>(m->finger)] && t >= m->t_start && t <= m->t_end && m->moving &&
          m->moving(t))
        moving.push_back(scene.fingers[m->finger].name);
    if (!moving.empty()) s.transit = moving;
    s.mu_T = sd.mu_T;
    s.mu_T_normalised = sd.mu_T_normalised;
    sum_mu += sd.mu_T;
    min_mu = std::min(min_mu, sd.mu_T);
    plan.samples.push_back(std::move(s));
  }
  // Each sample's q comes from its own IK (or transit piece), which may name a joint's angle a
  // whole turn away from the previous sample's (nearest_turn, core/kinematics.hpp): every joint is
  // kept continuous in time, at the turn nearest the previous angle advanced by the trapezoid of
  // qd, so that a controller tracking q never sees a 2 pi step.
  for (std::size_t k = 1; k < plan.samples.size(); ++k) {
    const PlanSample& a = plan.samples[k - 1];
    PlanSample& b = plan.samples[k];
    const double dt = b.t - a.t;
    for (Eigen::Index j = 0; j < b.q.size(); ++j)
      b.q[j] = nearest_turn(b.q[j], a.q[j] + 0.5 * dt * (a.qd[j] + b.qd[j]));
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
