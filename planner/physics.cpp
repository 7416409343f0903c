// Physics replay of a plan in MuJoCo; see physics.hpp for the model, the run and the criteria.
#include "planner/physics_internal.hpp"
#include "planner/mu_band.hpp"
#include "planner/physics_handover.hpp"
#include "planner/physics_random.hpp"

#include "core/constants.hpp"
#include "core/contact.hpp"
#include "core/io/atomic_write.hpp"
#include "core/io/json_numbers.hpp"
#include "core/io/json_reader.hpp"
#include "core/io/scene_io.hpp"
#include "core/model.hpp"
#include "core/shape.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>

namespace regrasp::planner {
namespace detail {

// ---- the task ----------------------------------------------------------------------------------

Task parse_plan_task(const Plan& plan) {
  if (plan.dimension != 2) throw PhysicsError("physics replay supports planar plans only");
  try {
    return io::parse_task(plan.task);
  } catch (const io::InputError& e) {
    const std::string path = e.path.empty() ? std::string("(root)") : e.path;
    throw io::InputError(e.path.empty() ? "task" : "task." + e.path,
                         std::string(e.what()).substr(path.size() + 2));
  }
}

}  // namespace detail

namespace {

using namespace detail;

// ---- MuJoCo warnings ---------------------------------------------------------------------------

const char* warning_name(int i) {
  switch (i) {
    case mjWARN_INERTIA: return "INERTIA";
    case mjWARN_CONTACTFULL: return "CONTACTFULL";
    case mjWARN_CNSTRFULL: return "CNSTRFULL";
    case mjWARN_VGEOMFULL: return "VGEOMFULL";
    case mjWARN_BADQPOS: return "BADQPOS";
    case mjWARN_BADQVEL: return "BADQVEL";
    case mjWARN_BADQACC: return "BADQACC";
    case mjWARN_BADCTRL: return "BADCTRL";
    default: return "UNKNOWN";
  }
}
// Every warning but the visual-geometry buffer means the integration cannot be trusted.
bool warning_fatal(int i) { return i != mjWARN_VGEOMFULL; }

// ---- plan lookups ------------------------------------------------------------------------------

struct HoldingPeriod {
  int finger = -1;
  double t_start = 0.0, t_end = 0.0;
  Vec2 contact = Vec2::Zero();
  Vec2 tangent = Vec2::Zero();  // CCW tangent of the boundary at `contact`, O frame
  // Run state.
  bool started = false;
  Vec2 onset = Vec2::Zero();  // fingertip in O at the first step
  double theta0 = 0.0;        // last link's angle relative to the object at the first step
  // Contact losses are counted in [loss_from, loss_until): the whole period, less the half of a
  // handover window in which the finger carries the smaller share of the force (planner/
  // physics_handover.hpp).
  double loss_from = 0.0, loss_until = 0.0;
  double absence = 0.0;
  bool absence_counted = false;
  bool touched = false;  // MuJoCo's contact has appeared (touch_offset is set)
  double force_sq = 0.0, plan_force_sq = 0.0;
};

// t lies in [t_start, t_end), or in [t_start, t_end] for the period that ends the plan.
bool covers(const HoldingPeriod& hp, double t, double t_final) {
  const bool last = hp.t_end >= t_final - kTimeEps;
  return !(t + kTimeEps < hp.t_start || (last ? t > hp.t_end + kTimeEps : t + kTimeEps >= hp.t_end));
}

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

// The noise of joint a over sample interval k, in [-1, 1): a hash of (seed, k, a).
double torque_noise_unit(std::uint64_t seed, int k, int a) {
  return symmetric_unit(splitmix64(splitmix64(seed ^ splitmix64(static_cast<std::uint64_t>(k))) + static_cast<std::uint64_t>(a)));
}

}  // namespace

bool PhysicsPerturbation::none() const {
  return friction == 0.0 && mass == 0.0 && inertia == 0.0 && start.isZero(0.0) && torque_noise == 0.0 &&
         std::none_of(contact_offset.begin(), contact_offset.end(), [](double v) { return v != 0.0; });
}

PhysicsReport simulate_plan(const Plan& plan, const PhysicsOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto wall0 = Clock::now();
  if (!(o.timestep > 0.0)) throw PhysicsError("physics: the timestep must be > 0");
  const ModelSpec spec = model_spec(plan, o);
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

  // Plan joint a <-> MuJoCo joint, dof, actuator; finger of each joint.
  const int nj = static_cast<int>(plan.joint_names.size());
  std::vector<int> qadr(nj), dadr(nj), act(nj), finger_of(nj, -1);
  std::vector<std::array<int, 2>> finger_joints(nf);  // plan joints of each finger's q1, q2
  std::vector<double> tlim(nj, std::numeric_limits<double>::infinity());
  for (int j = 0; j < nf; ++j) {
    const Finger& f = scene.fingers[j];
    for (int i = 0; i < 2; ++i) {
      const std::string jn = f.name + "/q" + std::to_string(i + 1);
      const auto it = std::find(plan.joint_names.begin(), plan.joint_names.end(), jn);
      if (it == plan.joint_names.end()) throw PhysicsError("physics: the plan has no joint " + jn);
      const int a = static_cast<int>(it - plan.joint_names.begin());
      const int mj = id(mjOBJ_JOINT, jn);
      qadr[a] = m->jnt_qposadr[mj];
      dadr[a] = m->jnt_dofadr[mj];
      act[a] = id(mjOBJ_ACTUATOR, jn);
      finger_of[a] = j;
      finger_joints[j][i] = a;
      if (static_cast<int>(f.torque_limits.size()) > i) tlim[a] = f.torque_limits[i];
    }
  }
  for (int a = 0; a < nj; ++a)
    if (finger_of[a] < 0) throw PhysicsError("physics: plan joint " + plan.joint_names[a] + " is not in the task's hand");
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

  // Holding state of each finger at each sample, the plan's contact force, and phase membership.
  std::vector<std::vector<int>> sample_holds(ns, std::vector<int>(nf, 0));
  std::vector<std::vector<Vec2>> sample_force(ns, std::vector<Vec2>(nf, Vec2::Zero()));
  for (int k = 0; k < ns; ++k)
    for (const PlanContactForce& c : plan.samples[k].contact_forces) {
      const int j = scene.finger_index(c.finger);
      if (j < 0) throw PhysicsError("physics: unknown finger " + c.finger + " in samples");
      sample_holds[k][j] = 1;
      sample_force[k][j] = c.force.head<2>();
    }
  const int np = static_cast<int>(plan.phases.size());
  std::vector<std::vector<int>> phase_holds(np, std::vector<int>(nf, 0));
  std::vector<std::vector<Vec2>> phase_contact(np, std::vector<Vec2>(nf, Vec2::Zero()));
  for (int p = 0; p < np; ++p)
    for (std::size_t i = 0; i < plan.phases[p].fingers.size(); ++i) {
      const int j = scene.finger_index(plan.phases[p].fingers[i]);
      if (j < 0) throw PhysicsError("physics: unknown finger " + plan.phases[p].fingers[i] + " in phases");
      phase_holds[p][j] = 1;
      phase_contact[p][j] = plan.phases[p].contacts[i].head<2>();
    }

  // Holding periods: consecutive phases that keep a finger at the same body point, from the
  // regrasp window's t_contact to the release window's t_release where the events have windows.
  const HandoverTimeline timeline(plan, scene);
  const PlanarShape shape(scene.object.shape);
  std::vector<HoldingPeriod> periods;
  for (int j = 0; j < nf; ++j) {
    int open = -1;
    for (int p = 0; p < np; ++p) {
      if (!phase_holds[p][j]) {
        open = -1;
        continue;
      }
      const Vec2 c = phase_contact[p][j];
      if (open >= 0 && (periods[open].contact - c).norm() <= 1e-9 * spec.length) {
        periods[open].t_end = timeline.period_end(j, p);
        periods[open].loss_until = timeline.loss_end(j, p);
        continue;
      }
      HoldingPeriod h;
      h.finger = j;
      h.t_start = timeline.period_start(j, p);
      h.t_end = timeline.period_end(j, p);
      h.loss_from = timeline.loss_start(j, p);
      h.loss_until = timeline.loss_end(j, p);
      h.contact = c;
      const Vec2 n = shape.normal_at(c);
      h.tangent = Vec2(-n.y(), n.x());
      periods.push_back(h);
      open = static_cast<int>(periods.size()) - 1;
    }
  }
  std::sort(periods.begin(), periods.end(), [](const HoldingPeriod& a, const HoldingPeriod& b) {
    return a.t_start != b.t_start ? a.t_start < b.t_start : a.finger < b.finger;
  });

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
  for (int a = 0; a < nj; ++a) {
    d->qpos[qadr[a]] = s0.q[a];
    d->qvel[dadr[a]] = s0.qd[a];
  }
  d->time = s0.t;
  mj_forward(m, d);

  PhysicsReport r;
  r.mujoco_version = mj_versionString();
  r.timestep = o.timestep;
  r.object_length = spec.length;
  r.tip_radius = spec.rho;
  r.position_tolerance = o.position_tolerance * spec.length;
  r.angle_tolerance = o.angle_tolerance_deg * kPi / 180.0;
  r.slip_tolerance = o.slip_tolerance * spec.length;
  r.contact_loss_time = o.contact_loss_time;
  r.joint_names = plan.joint_names;
  // The servos: the options' frequency, else the one the plan was planned for, else the default.
  r.tracking_frequency = o.tracking_frequency > 0.0                   ? o.tracking_frequency
                         : spec.task.planner.servo_frequency > 0.0 ? spec.task.planner.servo_frequency
                                                                     : kDefaultTrackingFrequency;
  // The object controller's PD only drives fingers that touch nothing (physics_controller.hpp).
  if (o.controller == PhysicsController::Object && !(o.tracking_frequency > 0.0))
    r.tracking_frequency = o.object_control.free_frequency;
  for (const HoldingPeriod& hp : periods) {  // r.contacts[i] reports periods[i]
    PhysicsContact c;
    c.finger = scene.fingers[hp.finger].name;
    c.t_start = hp.t_start;
    c.t_end = hp.t_end;
    c.contact = hp.contact;
    r.contacts.push_back(c);
  }

  // The plan's cone margins and force sizes per period.
  {
    ConeParams cone;
    cone.mu = scene.object.friction;
    for (std::size_t pi = 0; pi < periods.size(); ++pi) {
      const HoldingPeriod& hp = periods[pi];
      PhysicsContact& pc = r.contacts[pi];
      bool any = false;
      for (int k = 0; k < ns; ++k) {
        const PlanSample& ps = plan.samples[k];
        if (!covers(hp, ps.t, plan.samples.back().t)) continue;
        for (const PlanContactForce& c : ps.contact_forces) {
          if (scene.finger_index(c.finger) != hp.finger || !c.normal) continue;
          const Eigen::Vector2d f = c.force.head<2>(), n = c.normal->head<2>();
          const double m = cone_margin(f, n.normalized(), cone);
          pc.plan_min_margin = any ? std::min(pc.plan_min_margin, m) : m;
          pc.plan_max_force = std::max(pc.plan_max_force, f.norm());
          any = true;
        }
      }
    }
  }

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

  // Whether MuJoCo's contact is between finger j's fingertip and the object.
  const auto tip_contact = [&](const mjContact& con, int j) {
    return (con.geom1 == tip_geom[j] && con.geom2 == object_geom_id) ||
           (con.geom2 == tip_geom[j] && con.geom1 == object_geom_id);
  };
  // MuJoCo's contact force of each fingertip on the object (hand order), after mj_step2.
  auto tip_forces = [&]() {
    std::vector<Vec2> force(nf, Vec2::Zero());
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& con = d->contact[i];
      for (int j = 0; j < nf; ++j) {
        if (!tip_contact(con, j)) continue;
        const bool tip_first = con.geom1 == tip_geom[j];
        mjtNum local[6];
        mj_contactForce(m, d, i, local);
        Vec2 world = Vec2::Zero();
        for (int row = 0; row < 3; ++row) world += local[row] * Vec2(con.frame[3 * row], con.frame[3 * row + 1]);
        // The force acts on geom2 along the frame's normal (geom1 -> geom2), on geom1 opposite.
        force[j] += tip_first ? world : Vec2(-world);
      }
    }
    return force;
  };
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
    const double pos_err = (sim_pose.head<2>() - plan_pose.head<2>()).norm();
    const double ang_err = std::abs(sim_pose.z() - plan_pose.z());
    if (pos_err > r.max_position_error) {
      r.max_position_error = pos_err;
      r.max_position_error_t = t;
    }
    if (ang_err > r.max_angle_error) {
      r.max_angle_error = ang_err;
      r.max_angle_error_t = t;
    }
    r.final_position_error = pos_err;
    r.final_angle_error = ang_err;
    r.final_pose = sim_pose;
    r.final_plan_pose = plan_pose;

    // Contacts of the holding periods that cover t.
    const double c = std::cos(sim_pose.z()), s = std::sin(sim_pose.z());
    for (std::size_t pi = 0; pi < periods.size(); ++pi) {
      HoldingPeriod& hp = periods[pi];
      PhysicsContact& pc = r.contacts[pi];
      if (!covers(hp, t, t_final)) continue;
      const int j = hp.finger;
      const mjtNum* tip = d->geom_xpos + 3 * tip_geom[j];  // the sphere's centre: what touches
      const Vec2 rel(tip[0] - sim_pose.x(), tip[1] - sim_pose.y());
      const Vec2 in_o(c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y());
      const mjtNum* xm = d->xmat + 9 * last_body[j];
      const double theta = std::atan2(xm[3], xm[0]) - sim_pose.z();
      if (!hp.started) {
        hp.started = true;
        hp.onset = in_o;
        hp.theta0 = theta;
      }
      const double slip = (in_o - hp.onset).dot(hp.tangent);
      pc.max_slip = std::max(pc.max_slip, std::abs(slip));
      pc.final_slip = slip;
      pc.max_offset = std::max(pc.max_offset, std::abs((in_o - hp.contact).dot(hp.tangent)));
      const double dtheta = std::remainder(theta - hp.theta0, 2.0 * kPi);
      pc.rolling_bound = std::max(pc.rolling_bound, spec.rho * std::abs(dtheta));
      // MuJoCo contacts between this fingertip and the object.
      bool present = false;
      for (int i = 0; i < d->ncon; ++i) {
        const mjContact& con = d->contact[i];
        if (tip_contact(con, j)) {
          if (!present && !hp.touched) {
            hp.touched = true;
            const Vec2 at(c * (con.pos[0] - sim_pose.x()) + s * (con.pos[1] - sim_pose.y()),
                          -s * (con.pos[0] - sim_pose.x()) + c * (con.pos[1] - sim_pose.y()));
            pc.touch_offset = (at - hp.contact).dot(hp.tangent);
          }
          present = true;
          if (-con.dist > pc.max_penetration) {
            pc.max_penetration = -con.dist;
            pc.max_penetration_t = t;
          }
        }
      }
      if (present) {
        hp.absence = 0.0;
        hp.absence_counted = false;
      } else if (t > hp.loss_from + kTimeEps && t + kTimeEps < hp.loss_until &&
                 (hp.touched || hp.t_start > t_begin + kTimeEps || t > t_begin + o.start_grace + kTimeEps)) {
        hp.absence += o.timestep;
        pc.longest_absence = std::max(pc.longest_absence, hp.absence);
        if (hp.absence > o.contact_loss_time + 0.5 * o.timestep && !hp.absence_counted) {
          hp.absence_counted = true;
          ++pc.losses;
          if (pc.first_loss_t < 0.0) pc.first_loss_t = t - hp.absence;
        }
      }
    }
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
          if (tip_contact(d->contact[i], j)) cs.touching[j] = 1;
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
    if (object_hook) control_step.f_meas = tip_forces();  // the fingertip force sensors

    // Contact forces against the plan's at the sample times (efc_force now solves the state of t).
    if (std::abs(t - sa.t) < 0.5 * o.timestep) {
      PhysicsTraceSample ts;
      ts.t = t;
      ts.pose = sim_pose;
      ts.plan_pose = pose3(k);
      ts.force = object_hook ? control_step.f_meas : tip_forces();
      ts.plan_force = sample_force[k];
      for (std::size_t pi = 0; pi < periods.size(); ++pi) {
        HoldingPeriod& hp = periods[pi];
        const int j = hp.finger;
        if (!sample_holds[k][j] || t + kTimeEps < hp.t_start || t + kTimeEps >= hp.t_end) continue;
        if (t < hp.t_start + kForceSettleTimeconsts * o.contact_timeconst) continue;
        const double e = (ts.force[j] - sample_force[k][j]).norm();
        PhysicsContact& pc = r.contacts[pi];
        pc.force_max_error = std::max(pc.force_max_error, e);
        ++pc.force_samples;
        hp.force_sq += e * e;
        hp.plan_force_sq += sample_force[k][j].squaredNorm();
      }
      r.trace.push_back(std::move(ts));
    }

    // Warnings: a bad acceleration resets mjData, so the run stops at the first fatal one.
    for (int i = 0; i < mjNWARNING; ++i)
      if (warning_fatal(i) && d->warning[i].number > 0 && r.stopped.empty())
        r.stopped = std::string("MuJoCo warning ") + warning_name(i) + " at t = " + fmt("%.4g", t) + " s" +
                    (first_warning.empty() ? "" : " (" + first_warning + ")");
    if (!r.stopped.empty()) break;
  }

  for (int i = 0; i < mjNWARNING; ++i)
    if (d->warning[i].number > 0) r.warnings.push_back({warning_name(i), d->warning[i].number, warning_fatal(i)});
  const double total_steps = static_cast<double>(std::max<long>(steps, 1));
  r.torque_rms = (torque_sq / total_steps).cwiseSqrt();
  r.torque_rms_all = std::sqrt(torque_sq.sum() / (total_steps * std::max(nj, 1)));
  for (std::size_t pi = 0; pi < periods.size(); ++pi) {
    PhysicsContact& x = r.contacts[pi];
    if (x.force_samples == 0) continue;
    x.force_rms_error = std::sqrt(periods[pi].force_sq / x.force_samples);
    x.plan_force_rms = std::sqrt(periods[pi].plan_force_sq / x.force_samples);
  }

  if (object_hook) r.object_control = object_hook->report;

  // Verdict.
  if (!r.stopped.empty()) r.failures.push_back("run stopped: " + r.stopped);
  if (r.final_position_error > r.position_tolerance)
    r.failures.push_back("final position error " + mm(r.final_position_error) + " > tolerance " + mm(r.position_tolerance));
  if (r.final_angle_error > r.angle_tolerance)
    r.failures.push_back("final angle error " + deg(r.final_angle_error) + " > tolerance " + deg(r.angle_tolerance));
  for (PhysicsContact& x : r.contacts) {
    const std::string span = " (" + fmt("%.3g", x.t_start) + "-" + fmt("%.3g", x.t_end) + " s)";
    x.slip_ok = x.max_slip <= r.slip_tolerance;
    x.contact_ok = x.losses == 0;
    if (!x.slip_ok)
      r.failures.push_back(x.finger + " slips " + mm(x.max_slip) + span + " > threshold " + mm(r.slip_tolerance));
    if (x.losses > 0)
      r.failures.push_back(x.finger + " loses contact " + std::to_string(x.losses) + "x" + span + ", first at t = " +
                           fmt("%.4g", x.first_loss_t) + " s, longest " + fmt("%.3g", x.longest_absence) + " s");
  }
  for (const PhysicsWarning& w : r.warnings)
    if (w.fatal && r.stopped.find(w.name) == std::string::npos)
      r.failures.push_back("MuJoCo warning " + w.name + " (" + std::to_string(w.count) + "x)");
  r.wall_seconds = std::chrono::duration<double>(Clock::now() - wall0).count();
  return r;
}

}  // namespace regrasp::planner
