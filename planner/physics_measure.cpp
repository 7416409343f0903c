// The physics replay's measurements (planner/physics.hpp, "Reported"): the holding periods and
// the plan's contact forces they are judged against, per step the object's pose error and each
// holding fingertip's slip, offset, rolling bound, penetration and absences (contact losses), at
// the plan's samples MuJoCo's contact forces against the plan's, and after the run the torque and
// force RMS, MuJoCo's warnings and the verdict. Conventions: core/MODEL.md's frames (poses
// [x, y, phi] in U, contact points and slips in the object frame O, tangents counter-clockwise)
// and its cone margin m_k for the plan's own view of a contact; the plan's fields as
// core/io/FORMATS.md "Plan file" gives them.
#include "planner/physics_internal.hpp"
#include "planner/physics_handover.hpp"

#include "core/constants.hpp"
#include "core/contact.hpp"
#include "core/shape.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

namespace regrasp::planner::detail {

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

// ---- the plan ----------------------------------------------------------------------------------

PlanSampleForces plan_sample_forces(const Plan& plan, const Scene& scene) {
  const int nf = static_cast<int>(scene.fingers.size());
  const int ns = static_cast<int>(plan.samples.size());
  PlanSampleForces p;
  p.holds.assign(ns, std::vector<int>(nf, 0));
  p.force.assign(ns, std::vector<Vec2>(nf, Vec2::Zero()));
  for (int k = 0; k < ns; ++k)
    for (const PlanContactForce& c : plan.samples[k].contact_forces) {
      const int j = scene.finger_index(c.finger);  // one of the hand's (check_plan_fits_task)
      p.holds[k][j] = 1;
      p.force[k][j] = c.force.head<2>();
    }
  return p;
}

std::vector<HoldingPeriod> holding_periods(const Plan& plan, const Scene& scene, const HandoverTimeline& timeline,
                                          double length) {
  const int nf = static_cast<int>(scene.fingers.size());
  const int np = static_cast<int>(plan.phases.size());
  std::vector<std::vector<int>> phase_holds(np, std::vector<int>(nf, 0));
  std::vector<std::vector<Vec2>> phase_contact(np, std::vector<Vec2>(nf, Vec2::Zero()));
  for (int p = 0; p < np; ++p)
    for (std::size_t i = 0; i < plan.phases[p].fingers.size(); ++i) {
      const int j = scene.finger_index(plan.phases[p].fingers[i]);  // one of the hand's
      phase_holds[p][j] = 1;
      phase_contact[p][j] = plan.phases[p].contacts[i].head<2>();
    }

  // Holding periods: consecutive phases that keep a finger at the same body point, from the
  // regrasp window's t_contact to the release window's t_release where the events have windows.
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
      if (open >= 0 && (periods[open].contact - c).norm() <= 1e-9 * length) {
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
  return periods;
}

// ---- the report ----------------------------------------------------------------------------------

void start_report(PhysicsReport& r, const Plan& plan, const ModelSpec& spec, const std::vector<HoldingPeriod>& periods,
                  const PhysicsOptions& o) {
  const Scene& scene = spec.task.scene;
  const int ns = static_cast<int>(plan.samples.size());
  r.mujoco_version = mj_versionString();
  r.timestep = o.timestep;
  r.object_length = spec.length;
  r.tip_radius = spec.rho;
  r.position_tolerance = o.position_tolerance * spec.length;
  r.angle_tolerance = o.angle_tolerance_deg * kPi / 180.0;
  r.slip_tolerance = o.slip_tolerance * spec.length;
  r.contact_loss_time = o.contact_loss_time;
  r.joint_names = plan.joint_names;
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
}

// ---- per step ----------------------------------------------------------------------------------

std::vector<Vec2> tip_forces(const RunContext& c, const mjModel* m, const mjData* d) {
  const int nf = static_cast<int>(c.tip_geom.size());
  std::vector<Vec2> force(nf, Vec2::Zero());
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& con = d->contact[i];
    for (int j = 0; j < nf; ++j) {
      if (!c.tip_contact(con, j)) continue;
      const bool tip_first = con.geom1 == c.tip_geom[j];
      mjtNum local[6];
      mj_contactForce(m, d, i, local);
      Vec2 world = Vec2::Zero();
      for (int row = 0; row < 3; ++row) world += local[row] * Vec2(con.frame[3 * row], con.frame[3 * row + 1]);
      // The force acts on geom2 along the frame's normal (geom1 -> geom2), on geom1 opposite.
      force[j] += tip_first ? world : Vec2(-world);
    }
  }
  return force;
}

void measure_pose(PhysicsReport& r, double t, const Eigen::Vector3d& sim_pose, const Eigen::Vector3d& plan_pose) {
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
}

void measure_contacts(PhysicsReport& r, std::vector<HoldingPeriod>& periods, const RunContext& ctx, const mjData* d,
                      const Eigen::Vector3d& sim_pose, double t) {
  const PhysicsOptions& o = ctx.options;
  const double t_begin = ctx.t_begin, t_final = ctx.t_final;
  const double c = std::cos(sim_pose.z()), s = std::sin(sim_pose.z());
  for (std::size_t pi = 0; pi < periods.size(); ++pi) {
    HoldingPeriod& hp = periods[pi];
    PhysicsContact& pc = r.contacts[pi];
    if (!covers(hp, t, t_final)) continue;
    const int j = hp.finger;
    const mjtNum* tip = d->geom_xpos + 3 * ctx.tip_geom[j];  // the sphere's centre: what touches
    const Vec2 rel(tip[0] - sim_pose.x(), tip[1] - sim_pose.y());
    const Vec2 in_o(c * rel.x() + s * rel.y(), -s * rel.x() + c * rel.y());
    const mjtNum* xm = d->xmat + 9 * ctx.last_body[j];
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
    pc.rolling_bound = std::max(pc.rolling_bound, ctx.rho * std::abs(dtheta));
    // MuJoCo contacts between this fingertip and the object.
    bool present = false;
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& con = d->contact[i];
      if (ctx.tip_contact(con, j)) {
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
}

void measure_sample(PhysicsReport& r, std::vector<HoldingPeriod>& periods, const PlanSampleForces& plan_forces, int k,
                    PhysicsTraceSample ts, const PhysicsOptions& o) {
  const double t = ts.t;
  ts.plan_force = plan_forces.force[k];
  for (std::size_t pi = 0; pi < periods.size(); ++pi) {
    HoldingPeriod& hp = periods[pi];
    const int j = hp.finger;
    if (!plan_forces.holds[k][j] || t + kTimeEps < hp.t_start || t + kTimeEps >= hp.t_end) continue;
    if (t < hp.t_start + kForceSettleTimeconsts * o.contact_timeconst) continue;
    const double e = (ts.force[j] - plan_forces.force[k][j]).norm();
    PhysicsContact& pc = r.contacts[pi];
    pc.force_max_error = std::max(pc.force_max_error, e);
    ++pc.force_samples;
    hp.force_sq += e * e;
    hp.plan_force_sq += plan_forces.force[k][j].squaredNorm();
  }
  r.trace.push_back(std::move(ts));
}

// ---- after the run -------------------------------------------------------------------------------

void finish_report(PhysicsReport& r, const mjData* d, const std::vector<HoldingPeriod>& periods,
                   const Eigen::VectorXd& torque_sq, long steps) {
  const int nj = static_cast<int>(torque_sq.size());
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
}

void judge(PhysicsReport& r) {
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
}

}  // namespace regrasp::planner::detail
