#include "core/verify.hpp"

#include "core/collision.hpp"
#include "core/constants.hpp"
#include "core/contact.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "core/measure.hpp"
#include "core/plan_continuity.hpp"
#include "core/shape.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <sstream>

namespace regrasp {
namespace {


std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

Mat3 skew(const Vec3& v) {
  Mat3 s;
  s << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return s;
}

// Rotation vector of R (log map), for spatial finite differences.
Vec3 log_rotation(const Mat3& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// Indices into VerifyReport::checks.
enum Check {
  kTime, kSchedule, kContactSet, kFingertip, kIkBranch, kBoundary, kNormal, kCone, kClosure,
  kMotion, kObjectDynamics, kFingerDynamics, kJointLimits, kTorqueLimits, kCollision, kMuT,
  kEventMuT, kSummary, kContinuity, kCheckCount
};

class Recorder {
 public:
  Recorder(VerifyReport& report, int max_listed) : report_(report), max_listed_(max_listed) {}

  void add(Check c, const char* name, const char* description, const char* unit, bool margin,
           double tolerance) {
    CheckResult r;
    r.name = name;
    r.description = description;
    r.unit = unit;
    r.margin = margin;
    r.tolerance = tolerance;
    report_.checks[c] = r;
  }

  // A residual (violated when value > limit) or a margin (violated when value < -limit).
  void value(Check c, int sample, double t, double v, double limit, const std::string& what) {
    CheckResult& r = report_.checks[c];
    ++r.evaluated;
    const double inf = std::numeric_limits<double>::infinity();
    if (std::isnan(v) || v == (r.margin ? -inf : inf)) {
      // A residual that overflowed or is undefined (e.g. from a force of 1e308) is not within any
      // tolerance. Recorded as the largest finite value so that the report stays finite.
      const double worst = r.margin ? -std::numeric_limits<double>::max() : std::numeric_limits<double>::max();
      r.worst = worst;
      r.worst_sample = sample;
      r.worst_t = t;
      violation(c, sample, t, worst, what + " is not a finite number");
      return;
    }
    if (!std::isfinite(v)) return;  // an infinite margin (e.g. no limits): nothing to check
    const bool worse = !r.worst || (r.margin ? v < *r.worst : v > *r.worst);
    if (worse) {
      r.worst = v;
      r.worst_sample = sample;
      r.worst_t = t;
    }
    const bool bad = r.margin ? v < -limit : v > limit;
    if (bad) violation(c, sample, t, v, what + (r.margin ? " = " + num(v) + " < -" : " = " + num(v) + " > ") +
                                           num(limit) + (r.unit.empty() ? "" : " " + r.unit));
  }

  // A discrete check that holds or not.
  void condition(Check c, int sample, double t, bool ok, const std::string& what) {
    CheckResult& r = report_.checks[c];
    ++r.evaluated;
    if (!r.worst) r.worst = 0.0;
    if (!ok) {
      r.worst = 1.0;
      violation(c, sample, t, 1.0, what);
    }
  }

 private:
  void violation(Check c, int sample, double t, double v, const std::string& message) {
    CheckResult& r = report_.checks[c];
    ++r.violations;
    if (static_cast<int>(r.listed.size()) < max_listed_) r.listed.push_back({r.name, sample, t, v, message});
  }

  VerifyReport& report_;
  int max_listed_;
};

Pose pose_of(const PlanPose& p, int dimension) {
  if (dimension == 2) return Pose::planar(p.position.x(), p.position.y(), p.phi);
  return Pose::spatial(p.position, Quat(p.quaternion[0], p.quaternion[1], p.quaternion[2], p.quaternion[3]));
}

// Largest |v_i| over the first d entries (a loop: GCC warns on head(d) of fixed 3-vectors).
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

// Boundary geometry of the object, for either dimension.
struct ShapeView {
  int dimension = 2;
  std::unique_ptr<PlanarShape> planar;
  std::unique_ptr<SpatialShape> spatial;

  ShapeView(const ShapeSpec& spec, int dim) : dimension(dim) {
    if (dim == 2) planar = std::make_unique<PlanarShape>(spec);
    else spatial = std::make_unique<SpatialShape>(spec);
  }
  double distance(const Vec3& p_O) const {
    return planar ? planar->boundary_distance(p_O.head<2>()) : spatial->boundary_distance(p_O);
  }
  Vec3 normal_O(const Vec3& p_O) const {
    if (planar) {
      const Vec2 n = planar->normal_at(p_O.head<2>());
      return Vec3(n.x(), n.y(), 0.0);
    }
    return spatial->normal_at(p_O);
  }
};

// The pose at signed rotation `angle` from the task's start (rotation about the mass centre).
Pose motion_pose(const Task& task, double angle) {
  const Pose& s = task.motion.start;
  if (task.scene.dimension == 2) return Pose::planar(s.position.x(), s.position.y(), s.phi + angle);
  Pose p = s;
  p.R = Eigen::AngleAxisd(angle, task.motion.axis).toRotationMatrix() * s.R;
  return p;
}

// Signed rotation of `pose` from the task's start, about the motion's axis (and the part of the
// rotation off that axis, which must be zero).
double motion_angle(const Task& task, const Pose& pose, double& off_axis) {
  if (task.scene.dimension == 2) {
    off_axis = 0.0;
    return pose.phi - task.motion.start.phi;
  }
  const Vec3 w = log_rotation(pose.R * task.motion.start.R.transpose());
  const double along = w.dot(task.motion.axis);
  off_axis = (w - along * task.motion.axis).norm();
  return along;
}

// Wrench of contact forces on the object: sum_k [f_k; a_k x f_k] (planar torque a_x f_y - a_y f_x).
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

// Angular velocity vector (3D) from the pose-rate vector x' (planar [vx, vy, w]).
Vec3 omega_of(int dimension, const Eigen::VectorXd& xd) {
  return dimension == 2 ? Vec3(0.0, 0.0, xd[2]) : Vec3(xd.tail<3>());
}

// Per-sample results the neighbours need (central differences).
struct SampleMotion {
  bool valid = false;
  Eigen::VectorXd xd, xdd;  // from the closure
  Pose pose;
};

}  // namespace

long VerifyReport::violations() const {
  long n = 0;
  for (const auto& c : checks) n += c.violations;
  return n;
}

VerifyReport verify_plan(const Plan& plan, const VerifyOptions& options) {
  Task task;
  try {
    task = io::parse_task(plan.task);
  } catch (const io::InputError& e) {
    throw io::InputError(e.path.empty() ? "task" : "task." + e.path, std::string(e.what()).substr(
        (e.path.empty() ? std::string("(root)") : e.path).size() + 2));
  }
  const Scene& scene = task.scene;
  const VerifyTolerances& tol = options.tol;
  const int dim = scene.dimension;
  const int n = scene.pose_dim();
  const int nf = static_cast<int>(scene.fingers.size());

  VerifyReport report;
  report.samples = static_cast<int>(plan.samples.size());
  report.phases = static_cast<int>(plan.phases.size());
  report.events = static_cast<int>(plan.events.size());
  report.checks.resize(kCheckCount);
  Recorder rec(report, options.max_listed);
  rec.add(kTime, "time", "sample times strictly increase from 0", "s", false, tol.time);
  rec.add(kSchedule, "schedule", "phases and events agree with each other and with the task", "s", false, tol.phase_time);
  rec.add(kContactSet, "contact_set", "contact_forces name the phase's fingers; transit fingers are free", "", false, 0.0);
  rec.add(kFingertip, "fingertip", "FK(q) = p_O + R p_OC for contacting fingers", "m", false, tol.position);
  rec.add(kIkBranch, "ik_branch", "q of a contacting finger = its IK solution (the measure's branch)", "rad", false, tol.joint);
  rec.add(kBoundary, "boundary", "contact points (and fingertips in O) lie on the boundary", "m", false, tol.boundary);
  rec.add(kNormal, "normal", "listed normals = inward surface normal at the contact", "", false, tol.normal);
  rec.add(kCone, "friction_cone", "contact forces inside the friction cones (margin, f_min = 0)", "N", true, tol.cone);
  rec.add(kClosure, "closure", "contacting fingers' qd, qdd move with the object as one rigid body, eq. (1), (5) (relative)", "", false, tol.closure);
  rec.add(kMotion, "motion", "poses on the task's motion; x_O', x_O'' agree with central differences", "", false, tol.fd_floor);
  rec.add(kObjectDynamics, "object_dynamics", "eq. (3): M_O x_O'' + h_O + g_O = W f_C", "N", false, tol.dynamics);
  rec.add(kFingerDynamics, "finger_dynamics", "eq. (2): tau = M_H qdd + h_H + g_H (+ J^T f_C in contact)", "N m", false, tol.dynamics);
  rec.add(kJointLimits, "joint_limits", "joint positions within limits (margin)", "rad", true, tol.limit);
  rec.add(kTorqueLimits, "torque_limits", "listed torques within limits (margin)", "N m", true, tol.limit);
  rec.add(kCollision, "collision", "links clear of the object and of each other (clearance)", "m", true, tol.clearance);
  rec.add(kMuT, "mu_T", "mu_T = recomputation, eq. (19), under the phase's weights", "", false, tol.mu_T);
  rec.add(kEventMuT, "event_mu_T", "events' mu_T_before / mu_T_after = recomputation", "", false, tol.mu_T);
  rec.add(kSummary, "summary", "summary min_mu_T / mean_mu_T = the samples'", "", false, tol.mu_T);
  rec.add(kContinuity, "continuity",
          "torque and contact-force steps at a windowed regrasp within 4x the neighbouring steps (core/plan_continuity.hpp; ratio)",
          "", false, 1.0);

  const ShapeView shape(scene.object.shape, dim);
  std::map<std::string, int> finger_of;
  for (int i = 0; i < nf; ++i) finger_of[scene.fingers[i].name] = i;
  std::vector<int> offset(static_cast<std::size_t>(nf) + 1, 0);
  for (int i = 0; i < nf; ++i) offset[i + 1] = offset[i] + scene.fingers[i].dofs();
  const bool joints_match = static_cast<int>(plan.joint_names.size()) == offset[nf];
  rec.condition(kSchedule, -1, 0.0, joints_match,
                "joint_names has " + std::to_string(plan.joint_names.size()) + " entries, the task's hand " +
                    std::to_string(offset[nf]) + " joints");
  if (!joints_match) return report;
  for (int i = 0; i < nf; ++i)
    for (int j = 0; j < scene.fingers[i].dofs(); ++j) {
      const std::string expect = scene.fingers[i].name + "/q" + std::to_string(j + 1);
      const std::string& got = plan.joint_names[offset[i] + j];
      rec.condition(kSchedule, -1, 0.0, got == expect, "joint_names[" + std::to_string(offset[i] + j) + "] is \"" +
                                                          got + "\", expected \"" + expect + "\"");
    }

  // ---- phases and events ---------------------------------------------------------------------
  const double rot_sign = task.motion.rotate >= 0.0 ? 1.0 : -1.0;
  const double t_first = plan.samples.empty() ? 0.0 : plan.samples.front().t;
  const double t_last = plan.samples.empty() ? 0.0 : plan.samples.back().t;
  // Resolved phases: finger indices and body-fixed contacts; empty fingers list when unusable.
  struct ResolvedPhase {
    bool ok = true;
    std::vector<Contact> contacts;
  };
  std::vector<ResolvedPhase> phases(plan.phases.size());
  const auto ph_label = [](std::size_t i) { return "phases[" + std::to_string(i) + "]"; };
  // Plan phases to task phases, by angle: an event at one of the task's switches starts the next
  // task phase, an inserted one (events[].inserted) stays in the task phase it lies in.
  std::vector<std::size_t> task_of(plan.phases.size(), 0);
  {
    std::size_t j = 0;
    for (std::size_t i = 1; i < plan.phases.size(); ++i) {
      const bool inserted = i - 1 < plan.events.size() && plan.events[i - 1].inserted.value_or(false);
      if (!inserted) ++j;
      task_of[i] = j;
    }
    const std::size_t task_phases = plan.phases.empty() ? 0 : task_of.back() + 1;
    rec.condition(kSchedule, -1, 0.0, task_phases == task.phases.size(),
                  std::to_string(plan.phases.size()) + " phases cover " + std::to_string(task_phases) +
                      " task phases (the regrasps not marked inserted), the task has " +
                      std::to_string(task.phases.size()));
  }
  const auto task_phase = [&](std::size_t i) -> const Phase* {
    return i < task_of.size() && task_of[i] < task.phases.size() ? &task.phases[task_of[i]] : nullptr;
  };
  for (std::size_t i = 0; i < plan.phases.size(); ++i) {
    const PlanPhase& ph = plan.phases[i];
    const std::string L = ph_label(i);
    std::set<int> seen;
    for (std::size_t k = 0; k < ph.fingers.size(); ++k) {
      const auto it = finger_of.find(ph.fingers[k]);
      const bool known = it != finger_of.end() && k < ph.contacts.size();
      rec.condition(kSchedule, -1, ph.t_start, known, L + ".fingers[" + std::to_string(k) + "]: unknown finger \"" +
                                                          ph.fingers[k] + "\"");
      if (!known) {
        phases[i].ok = false;
        continue;
      }
      rec.condition(kSchedule, -1, ph.t_start, seen.insert(it->second).second,
                    L + ": finger \"" + ph.fingers[k] + "\" listed twice");
      Contact c;
      c.finger = it->second;
      c.p_OC = point3(ph.contacts[k]);
      phases[i].contacts.push_back(c);
      rec.value(kBoundary, -1, ph.t_start, shape.distance(c.p_OC), tol.boundary,
                L + ".contacts[" + std::to_string(k) + "] distance to the boundary");
    }
    rec.condition(kSchedule, -1, ph.t_start, static_cast<int>(ph.fingers.size()) == task.grasp_size,
                  L + ": " + std::to_string(ph.fingers.size()) + " fingers, grasp_size is " +
                      std::to_string(task.grasp_size));
    rec.condition(kSchedule, -1, ph.t_start, ph.t_start < ph.t_end,
                  L + ": t_start " + num(ph.t_start) + " is not before t_end " + num(ph.t_end));
    if (i == 0)
      rec.value(kSchedule, -1, ph.t_start, std::abs(ph.t_start - t_first), tol.phase_time,
                L + ".t_start - first sample t");
    else
      rec.value(kSchedule, -1, ph.t_start, std::abs(ph.t_start - plan.phases[i - 1].t_end), tol.phase_time,
                L + ".t_start - " + ph_label(i - 1) + ".t_end");
    if (i + 1 == plan.phases.size())
      rec.value(kSchedule, -1, ph.t_end, std::abs(ph.t_end - t_last), tol.phase_time, L + ".t_end - last sample t");
    if (const Phase* tp = task_phase(i)) {
      const bool same = ph.weights.size() == tp->weights.size() &&
                        (ph.weights - tp->weights).cwiseAbs().maxCoeff() <= 0.0;
      rec.condition(kSchedule, -1, ph.t_start, same, L + ".weights differ from the task's phases[" +
                                                         std::to_string(task_of[i]) + "].weights");
    }
  }
  rec.condition(kSchedule, -1, 0.0, plan.events.size() + 1 == plan.phases.size(),
                std::to_string(plan.events.size()) + " events for " + std::to_string(plan.phases.size()) +
                    " phases (one regrasp per switch)");

  // Sample angles about the motion axis, for the event brackets and the motion check.
  std::vector<double> sample_angle(plan.samples.size(), 0.0);
  std::vector<double> off_axis(plan.samples.size(), 0.0);
  for (std::size_t s = 0; s < plan.samples.size(); ++s)
    sample_angle[s] = motion_angle(task, pose_of(plan.samples[s].pose, dim), off_axis[s]);

  MeasureWorkspace mws;
  const auto recompute_mu = [&](const Pose& pose, const std::vector<Contact>& contacts,
                                const Eigen::VectorXd& weights, double& mu, std::string& why) {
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
  };
  const auto mu_residual = [&](double listed, double recomputed) {
    return std::abs(listed - recomputed) / std::max(std::abs(recomputed), 1e-6);
  };

  for (std::size_t e = 0; e < plan.events.size() && e + 1 < plan.phases.size(); ++e) {
    const PlanEvent& ev = plan.events[e];
    const std::string L = "events[" + std::to_string(e) + "]";
    const PlanPhase& before = plan.phases[e];
    const PlanPhase& after = plan.phases[e + 1];
    rec.value(kSchedule, -1, ev.t, std::abs(ev.t - after.t_start), tol.phase_time,
              L + ".t - " + ph_label(e + 1) + ".t_start");
    // The switch angle: within the task's from_deg (a range when movable) of the phase the event
    // starts; an inserted regrasp strictly inside the task phase it lies in (between the events
    // around it, or the motion's ends).
    const double tol_deg = tol.angle * 180.0 / kPi;
    if (ev.inserted.value_or(false)) {
      const double lo = e == 0 ? 0.0 : plan.events[e - 1].phi_deg;
      const double hi = e + 1 < plan.events.size() ? plan.events[e + 1].phi_deg
                                                   : std::abs(task.motion.rotate) * 180.0 / kPi;
      rec.condition(kSchedule, -1, ev.t, ev.phi_deg > lo + tol_deg && ev.phi_deg < hi - tol_deg,
                    L + ".phi_deg " + num(ev.phi_deg) + " of an inserted regrasp is not strictly inside its task phase (" +
                        num(lo) + ", " + num(hi) + " deg)");
    } else if (const Phase* tp = task_phase(e + 1)) {
      const double lo = tp->from_lo * 180.0 / kPi, hi = tp->from_hi * 180.0 / kPi;
      const double off = std::max({0.0, lo - ev.phi_deg, ev.phi_deg - hi});
      rec.value(kSchedule, -1, ev.t, off, tol_deg,
                L + ".phi_deg " + num(ev.phi_deg) + " outside the task's switch angle" +
                    (tp->movable() ? " range [" + num(lo) + ", " + num(hi) + "]" : " " + num(lo)) + " (deg) by");
    }
    // The handover window: the regrasping finger touches before the releasing one leaves, inside
    // the two phases it joins.
    if (ev.t_contact && ev.t_release)
      rec.condition(kSchedule, -1, ev.t, *ev.t_contact >= before.t_start - tol.phase_time &&
                                             *ev.t_release <= after.t_end + tol.phase_time,
                    L + ": window [" + num(*ev.t_contact) + ", " + num(*ev.t_release) + "] s reaches beyond " +
                        ph_label(e) + " and " + ph_label(e + 1));
    const auto has = [](const PlanPhase& p, const std::string& f) {
      return std::find(p.fingers.begin(), p.fingers.end(), f) != p.fingers.end();
    };
    rec.condition(kSchedule, -1, ev.t, has(before, ev.release) && !has(after, ev.release),
                  L + ".release \"" + ev.release + "\" must hold in " + ph_label(e) + " and not in " + ph_label(e + 1));
    rec.condition(kSchedule, -1, ev.t, !has(before, ev.regrasp) && has(after, ev.regrasp),
                  L + ".regrasp \"" + ev.regrasp + "\" must be free in " + ph_label(e) + " and hold in " +
                      ph_label(e + 1));
    // The fingers that keep holding keep their body-fixed contacts (no slip, no rolling).
    for (std::size_t k = 0; k < after.fingers.size() && k < after.contacts.size(); ++k) {
      const std::string& f = after.fingers[k];
      if (f == ev.regrasp) {
        const bool same = ev.contact.size() == after.contacts[k].size() &&
                          (ev.contact - after.contacts[k]).norm() <= tol.position;
        rec.condition(kSchedule, -1, ev.t, same,
                      L + ".contact differs from " + ph_label(e + 1) + ".contacts[" + std::to_string(k) + "]");
        continue;
      }
      const auto it = std::find(before.fingers.begin(), before.fingers.end(), f);
      if (it == before.fingers.end()) {
        rec.condition(kSchedule, -1, ev.t, false, L + ": finger \"" + f + "\" joins " + ph_label(e + 1) +
                                                      " without being the event's regrasp");
        continue;
      }
      const auto kb = static_cast<std::size_t>(it - before.fingers.begin());
      const bool same = kb < before.contacts.size() && (before.contacts[kb] - after.contacts[k]).norm() <= tol.position;
      rec.condition(kSchedule, -1, ev.t, same, L + ": finger \"" + f + "\" changes its contact point across the switch");
    }
    if (ev.contact.size() == dim)
      rec.value(kBoundary, -1, ev.t, shape.distance(point3(ev.contact)), tol.boundary,
                L + ".contact distance to the boundary");
    // Bracket: the event angle lies between the sample angles either side of its time.
    const double phi = rot_sign * ev.phi_deg * kPi / 180.0;
    for (std::size_t s = 0; s + 1 < plan.samples.size(); ++s) {
      if (!(plan.samples[s].t <= ev.t && ev.t <= plan.samples[s + 1].t)) continue;
      const double lo = std::min(sample_angle[s], sample_angle[s + 1]) - tol.angle;
      const double hi = std::max(sample_angle[s], sample_angle[s + 1]) + tol.angle;
      rec.condition(kSchedule, static_cast<int>(s), ev.t, lo <= phi && phi <= hi,
                    L + ".phi_deg " + num(ev.phi_deg) + " is not between the sample angles around its time (" +
                        num(sample_angle[s] * 180.0 / kPi) + ", " + num(sample_angle[s + 1] * 180.0 / kPi) + " deg)");
      break;
    }
    if (phases[e].ok && phases[e + 1].ok && task_phase(e) && task_phase(e + 1)) {
      const Pose pose = motion_pose(task, phi);
      double mu_b = 0.0, mu_a = 0.0;
      std::string why;
      if (recompute_mu(pose, phases[e].contacts, task_phase(e)->weights, mu_b, why))
        rec.value(kEventMuT, -1, ev.t, mu_residual(ev.mu_T_before, mu_b), tol.mu_T,
                  L + ".mu_T_before " + num(ev.mu_T_before) + " vs recomputed " + num(mu_b) + ": relative error");
      else
        rec.condition(kEventMuT, -1, ev.t, false, L + ": grasp before the switch cannot be evaluated: " + why);
      if (recompute_mu(pose, phases[e + 1].contacts, task_phase(e + 1)->weights, mu_a, why))
        rec.value(kEventMuT, -1, ev.t, mu_residual(ev.mu_T_after, mu_a), tol.mu_T,
                  L + ".mu_T_after " + num(ev.mu_T_after) + " vs recomputed " + num(mu_a) + ": relative error");
      else
        rec.condition(kEventMuT, -1, ev.t, false, L + ": grasp after the switch cannot be evaluated: " + why);
    }
  }

  // ---- samples --------------------------------------------------------------------------------
  const ConeParams cone{scene.object.friction, 0.0, ConeModel::SecondOrder, kDefaultPyramidSides};
  std::vector<SampleMotion> motion(plan.samples.size());
  double mu_min = 0.0, mu_sum = 0.0;

  for (std::size_t si = 0; si < plan.samples.size(); ++si) {
    const PlanSample& s = plan.samples[si];
    const int S = static_cast<int>(si);
    const double t = s.t;
    const std::string at = "";
    if (si == 0) {
      rec.condition(kTime, S, t, t >= 0.0, "first sample at t = " + num(t) + " < 0");
    } else {
      const double dt = t - plan.samples[si - 1].t;
      rec.condition(kTime, S, t, dt > tol.time,
                    "t = " + num(t) + " does not increase after samples[" + std::to_string(si - 1) + "].t = " +
                        num(plan.samples[si - 1].t));
    }
    mu_min = si == 0 ? s.mu_T : std::min(mu_min, s.mu_T);
    mu_sum += s.mu_T;
    const Pose pose = pose_of(s.pose, dim);
    motion[si].pose = pose;

    // Motion path: rotation about the mass centre from the start.
    const double pos_err = (pose.position - task.motion.start.position).head(dim).norm();
    rec.value(kMotion, S, t, pos_err, tol.position, "mass centre moved from the motion's start by");
    if (dim == 3) rec.value(kMotion, S, t, off_axis[si], tol.angle, "rotation off the motion's axis (rad)");
    const double ang = sample_angle[si] * rot_sign;
    const double total = std::abs(task.motion.rotate);
    rec.value(kMotion, S, t, std::max({0.0, -ang, ang - total}), tol.angle,
              "angle outside [0, rotate] by (rad)");
    if (si + 1 == plan.samples.size())
      rec.value(kMotion, S, t, std::abs(ang - total), tol.angle, "last sample short of the full rotation by (rad)");
    if (si == 0) rec.value(kMotion, S, t, std::abs(ang), tol.angle, "first sample away from the start angle by (rad)");

    const int p = phase_at(plan.phases, t, tol.phase_time);
    rec.condition(kContactSet, S, t, p >= 0, "t = " + num(t) + " lies in no phase");
    if (p < 0 || !phases[p].ok) continue;
    const PlanPhase& phase = plan.phases[p];
    // The fingers holding at t: the phase's, and inside an event's handover window the one that
    // the other side of the switch adds (the regrasping finger in [t_contact, t), the releasing
    // one in [t, t_release]) at its contact.
    std::vector<Contact> contacts = phases[p].contacts;
    std::vector<std::string> holding = phase.fingers;
    std::vector<std::string> held_in(contacts.size(), ph_label(static_cast<std::size_t>(p)));
    for (std::size_t e = 0; e < plan.events.size() && e + 1 < plan.phases.size(); ++e) {
      const PlanEvent& ev = plan.events[e];
      if (!ev.t_contact || !ev.t_release) continue;
      const bool regrasping = t >= *ev.t_contact - tol.phase_time && t < ev.t - tol.phase_time;
      const bool releasing = t >= ev.t - tol.phase_time && t <= *ev.t_release + tol.phase_time;
      if (!regrasping && !releasing) continue;
      const std::string& name = regrasping ? ev.regrasp : ev.release;
      const auto it = finger_of.find(name);
      if (it == finger_of.end() || std::find(holding.begin(), holding.end(), name) != holding.end()) continue;
      Contact c;
      c.finger = it->second;
      bool found = regrasping && ev.contact.size() == dim;
      if (found) c.p_OC = point3(ev.contact);
      if (releasing && phases[e].ok)
        for (const Contact& b : phases[e].contacts)
          if (b.finger == c.finger) {
            c.p_OC = b.p_OC;
            found = true;
          }
      if (!found) continue;
      contacts.push_back(c);
      holding.push_back(name);
      held_in.push_back("the handover window of events[" + std::to_string(e) + "]");
    }
    const int K = static_cast<int>(contacts.size());

    // Which finger holds, with which force.
    std::vector<const PlanContactForce*> force_of(static_cast<std::size_t>(nf), nullptr);
    for (const auto& cf : s.contact_forces) {
      const auto it = finger_of.find(cf.finger);
      if (it == finger_of.end()) {
        rec.condition(kContactSet, S, t, false, "contact force of unknown finger \"" + cf.finger + "\"");
        continue;
      }
      rec.condition(kContactSet, S, t, force_of[it->second] == nullptr, "finger \"" + cf.finger + "\" has two contact forces");
      force_of[it->second] = &cf;
      const bool holds = std::find(holding.begin(), holding.end(), cf.finger) != holding.end();
      rec.condition(kContactSet, S, t, holds, "finger \"" + cf.finger + "\" has a contact force but does not hold in " +
                                                  ph_label(static_cast<std::size_t>(p)) + " at t = " + num(t));
    }
    bool forces_complete = true;
    for (std::size_t k = 0; k < contacts.size(); ++k) {
      const Contact& c = contacts[k];
      const bool listed = force_of[c.finger] != nullptr;
      forces_complete = forces_complete && listed;
      rec.condition(kContactSet, S, t, listed, "finger \"" + scene.fingers[c.finger].name + "\" holds in " +
                                                   held_in[k] + " but has no contact force");
    }
    if (s.transit)
      for (const auto& name : *s.transit) {
        const bool free = std::find(holding.begin(), holding.end(), name) == holding.end();
        rec.condition(kContactSet, S, t, free, "finger \"" + name + "\" is in transit and in contact");
      }

    // Joint states.
    std::vector<FingerVec> q(nf, FingerVec::Zero()), qd(nf, FingerVec::Zero()), qdd(nf, FingerVec::Zero()),
        tau(nf, FingerVec::Zero());
    std::vector<FingerKinematics> fk(static_cast<std::size_t>(nf));
    for (int i = 0; i < nf; ++i) {
      const int d = scene.fingers[i].dofs();
      q[i].head(d) = s.q.segment(offset[i], d);
      qd[i].head(d) = s.qd.segment(offset[i], d);
      qdd[i].head(d) = s.qdd.segment(offset[i], d);
      tau[i].head(d) = s.tau.segment(offset[i], d);
      forward_kinematics(scene.fingers[i], q[i], fk[i]);
    }

    // Contacts: kinematics, boundary, normals, cones.
    std::vector<bool> in_contact(static_cast<std::size_t>(nf), false);
    std::vector<Vec3> a(static_cast<std::size_t>(K)), force(static_cast<std::size_t>(K), Vec3::Zero());
    for (int k = 0; k < K; ++k) {
      const Contact& c = contacts[k];
      const Finger& f = scene.fingers[c.finger];
      in_contact[c.finger] = true;
      a[k] = pose.R * c.p_OC;
      const Vec3 target = pose.position + a[k];
      rec.value(kFingertip, S, t, (fk[c.finger].tip - target).norm(), tol.position,
                "finger \"" + f.name + "\": |FK(q) - contact point|");
      FingerVec q_ik = q[c.finger];
      if (inverse_kinematics(f, dim, target, q_ik, /*warm=*/false) == IkStatus::Ok)
        rec.value(kIkBranch, S, t, max_abs(q_ik - q[c.finger], f.dofs()), tol.joint,
                  "finger \"" + f.name + "\": |q - IK(contact point)|");
      else
        rec.condition(kIkBranch, S, t, false, "finger \"" + f.name + "\": contact point unreachable by IK");
      const Vec3 tip_O = pose.R.transpose() * (fk[c.finger].tip - pose.position);
      rec.value(kBoundary, S, t, shape.distance(tip_O), tol.boundary,
                "finger \"" + f.name + "\": fingertip distance to the boundary");
      const Vec3 n_U = pose.R * shape.normal_O(c.p_OC);
      const PlanContactForce* cf = force_of[c.finger];
      if (!cf) continue;
      force[k] = point3(cf->force);
      if (cf->normal)
        rec.value(kNormal, S, t, (point3(*cf->normal) - n_U).norm(), tol.normal,
                  "finger \"" + f.name + "\": |listed normal - surface normal|");
      rec.value(kCone, S, t, cone_margin(cf->force, n_U.head(dim), cone), tol.cone,
                "finger \"" + f.name + "\": friction cone margin of force [" + num(cf->force[0]) + ", " +
                    num(cf->force[1]) + (dim == 3 ? ", " + num(cf->force[2]) : std::string()) + "]");
    }

    // Closure (1), (5): x_O', x_O'' from the contacting fingers' qd, qdd.
    if (K > 0) {
      const int c = dim;
      Eigen::MatrixXd A(c * K, n);
      Eigen::VectorXd v(c * K), acc(c * K);
      std::vector<Vec3> tip_acc(static_cast<std::size_t>(K));
      double scale = 1.0;
      for (int k = 0; k < K; ++k) {
        const Contact& ct = contacts[k];
        A.middleRows(c * k, c) = closure_block(dim, a[k]);
        const Vec3 vk = fk[ct.finger].J * qd[ct.finger];
        tip_acc[k] = fk[ct.finger].J * qdd[ct.finger] + fingertip_bias_acceleration(scene.fingers[ct.finger], q[ct.finger], qd[ct.finger]);
        v.segment(c * k, c) = vk.head(c);
        scale = std::max({scale, vk.norm(), tip_acc[k].norm()});
      }
      const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
      if (qr.rank() < n) {
        rec.condition(kClosure, S, t, false, "contacts do not fix the object's motion (W has rank " +
                                                 std::to_string(qr.rank()) + " < " + std::to_string(n) + ")");
      } else {
        const Eigen::VectorXd xd = qr.solve(v);
        const Vec3 w = omega_of(dim, xd);
        for (int k = 0; k < K; ++k) acc.segment(c * k, c) = (tip_acc[k] - w.cross(w.cross(a[k]))).head(c);
        const Eigen::VectorXd xdd = qr.solve(acc);
        const double res_v = (A * xd - v).cwiseAbs().maxCoeff();
        const double res_a = (A * xdd - acc).cwiseAbs().maxCoeff();
        rec.value(kClosure, S, t, std::max(res_v, res_a) / scale, tol.closure,
                  "fingertip velocities / accelerations off a rigid motion with the object (relative)");
        motion[si].valid = true;
        motion[si].xd = xd;
        motion[si].xdd = xdd;

        // Object dynamics (3).
        if (forces_complete) {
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
          const Eigen::VectorXd r = M_O * xdd + h_O + g_O - contact_wrench(dim, a, force);
          double fscale = m * scene.gravity.norm();
          for (const Vec3& f : force) fscale = std::max(fscale, f.norm());
          rec.value(kObjectDynamics, S, t, r.cwiseAbs().maxCoeff(), tol.dynamics * (1.0 + fscale),
                    "|M_O x_O'' + h_O + g_O - W f_C|");
        }
      }
    }

    // Finger dynamics (2), limits.
    for (int i = 0; i < nf; ++i) {
      const Finger& f = scene.fingers[i];
      const int d = f.dofs();
      FingerVec expect = finger_inertia(f, fk[i]) * qdd[i] + finger_coriolis(f, q[i], qd[i]) +
                         finger_gravity(f, fk[i], scene.gravity);
      double fscale = 1.0 + max_abs(expect, d);
      if (in_contact[i] && force_of[i]) {
        const Vec3 fc = point3(force_of[i]->force);
        expect += fk[i].J.transpose() * fc;
        fscale = std::max(fscale, 1.0 + max_abs(expect, d));
      }
      if (!in_contact[i] || force_of[i])
        rec.value(kFingerDynamics, S, t, max_abs(tau[i] - expect, d), tol.dynamics * fscale,
                  "finger \"" + f.name + "\"" + (in_contact[i] ? " (in contact)" : " (free)") +
                      ": |tau - inverse dynamics|");
      if (!f.joint_limits.empty())
        rec.value(kJointLimits, S, t, joint_limit_margin(f, q[i]), tol.limit, "finger \"" + f.name + "\": joint limit margin");
      if (!f.torque_limits.empty())
        rec.value(kTorqueLimits, S, t, torque_limit_margin(f, tau[i]), tol.limit,
                  "finger \"" + f.name + "\": torque limit margin");
    }

    // Collisions: a finger released at this very sample (the end of its window) still touches at
    // its tip.
    std::vector<FingerState> states;
    for (int i = 0; i < nf; ++i) {
      bool touching = in_contact[i];
      for (const PlanEvent& ev : plan.events)
        if (std::abs(ev.window_end() - t) <= tol.phase_time && ev.release == scene.fingers[i].name) touching = true;
      states.push_back({i, q[i], touching});
    }
    const ClearanceResult cr = clearance(scene, pose, states);
    if (std::isfinite(cr.clearance)) {
      std::string who = cr.state_a >= 0 ? "finger \"" + scene.fingers[states[cr.state_a].finger].name + "\" link " +
                                              std::to_string(cr.link_a + 1)
                                        : std::string("?");
      who += cr.state_b < 0 ? " vs the object"
                            : " vs finger \"" + scene.fingers[states[cr.state_b].finger].name + "\" link " +
                                  std::to_string(cr.link_b + 1);
      rec.value(kCollision, S, t, cr.clearance, tol.clearance, who + ": clearance");
    }

    // mu_T (19) of the phase's grasp (inside a window too) under its task phase's weights.
    const Phase* tp = task_phase(static_cast<std::size_t>(p));
    const Eigen::VectorXd& weights = tp ? tp->weights : phase.weights;
    double mu = 0.0;
    std::string why;
    if (recompute_mu(pose, phases[p].contacts, weights, mu, why))  // the phase's k-contact grasp
      rec.value(kMuT, S, t, mu_residual(s.mu_T, mu), tol.mu_T,
                "mu_T " + num(s.mu_T) + " vs recomputed " + num(mu) + ": relative error");
    else
      rec.condition(kMuT, S, t, false, "grasp cannot be evaluated: " + why);
  }

  // Motion: closure derivatives vs central differences of the poses.
  for (std::size_t si = 1; si + 1 < plan.samples.size(); ++si) {
    const SampleMotion& m0 = motion[si - 1];
    const SampleMotion& m1 = motion[si];
    const SampleMotion& m2 = motion[si + 1];
    if (!(m0.valid && m1.valid && m2.valid)) continue;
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
    const Eigen::VectorXd jerk = (m2.xdd - m0.xdd) / (hm + hp);
    const Eigen::VectorXd snap = ((m2.xdd - m1.xdd) / hp - (m1.xdd - m0.xdd) / hm) / h;
    const int S = static_cast<int>(si);
    const double tv = tol.fd_floor + tol.fd_safety * h * h / 6.0 * jerk.cwiseAbs().maxCoeff();
    const double ta = tol.fd_floor + tol.fd_safety * h * h / 12.0 * snap.cwiseAbs().maxCoeff();
    rec.value(kMotion, S, t, (v_fd - m1.xd).cwiseAbs().maxCoeff(), tv,
              "x_O' from the fingers vs central difference of the poses");
    rec.value(kMotion, S, t, (a_fd - m1.xdd).cwiseAbs().maxCoeff(), ta,
              "x_O'' from the fingers vs central difference of the poses");
  }

  // Continuity at the windowed regrasps: value = step / bound.
  for (const SwitchStep& st : switch_steps(plan, tol.dynamics))
    rec.value(kContinuity, st.sample, st.t, st.bound > 0.0 ? st.step / st.bound : 0.0, 1.0,
              "events[" + std::to_string(st.event) + "]: " + st.what + " step " + num(st.step) + " at the switch vs bound " +
                  num(st.bound) + " from the neighbouring steps; ratio");

  if (!plan.samples.empty()) {
    const double mean = mu_sum / static_cast<double>(plan.samples.size());
    rec.value(kSummary, -1, 0.0, mu_residual(plan.summary.min_mu_T, mu_min), tol.mu_T,
              "summary.min_mu_T " + num(plan.summary.min_mu_T) + " vs the samples' " + num(mu_min) + ": relative error");
    rec.value(kSummary, -1, 0.0, mu_residual(plan.summary.mean_mu_T, mean), tol.mu_T,
              "summary.mean_mu_T " + num(plan.summary.mean_mu_T) + " vs the samples' " + num(mean) + ": relative error");
  }
  return report;
}

nlohmann::json report_to_json(const VerifyReport& report) {
  nlohmann::json checks = nlohmann::json::array();
  for (const CheckResult& c : report.checks) {
    nlohmann::json j = {{"name", c.name},
                        {"description", c.description},
                        {"unit", c.unit},
                        {"kind", c.margin ? "margin" : "residual"},
                        {"tolerance", c.tolerance},
                        {"evaluated", c.evaluated},
                        {"violations", c.violations}};
    j["worst"] = c.worst ? nlohmann::json(*c.worst) : nlohmann::json(nullptr);
    if (c.worst && c.worst_sample >= 0) {
      j["worst_sample"] = c.worst_sample;
      j["worst_t"] = c.worst_t;
    }
    nlohmann::json listed = nlohmann::json::array();
    for (const Violation& v : c.listed) {
      nlohmann::json lv = {{"check", v.check}, {"value", v.value}, {"message", v.message}};
      if (v.sample >= 0) {
        lv["sample"] = v.sample;
        lv["t"] = v.t;
      }
      listed.push_back(lv);
    }
    j["listed"] = listed;
    checks.push_back(j);
  }
  return {{"ok", report.ok()},
          {"samples", report.samples},
          {"phases", report.phases},
          {"events", report.events},
          {"violations", report.violations()},
          {"checks", checks}};
}

std::string format_report(const VerifyReport& report) {
  std::ostringstream out;
  char line[256];
  out << "verify: " << report.samples << " samples, " << report.phases << " phases, " << report.events
      << (report.events == 1 ? " event\n" : " events\n");
  std::snprintf(line, sizeof line, "  %-16s %9s %10s  %-14s %s\n", "check", "evaluated", "violations",
                "worst", "tolerance");
  out << line;
  for (const CheckResult& c : report.checks) {
    const std::string worst = c.worst ? (c.margin ? "min " : "max ") + num(*c.worst) : "-";
    std::string tol = (c.margin ? ">= -" : "<= ") + num(c.tolerance) + (c.unit.empty() ? "" : " " + c.unit);
    if (c.name == "motion") tol += " + truncation estimate";
    if (c.name == "object_dynamics" || c.name == "finger_dynamics") tol += " x (1 + force scale)";
    std::snprintf(line, sizeof line, "  %-16s %9ld %10ld  %-14s %s\n", c.name.c_str(), c.evaluated, c.violations,
                  worst.c_str(), c.tolerance > 0.0 || c.margin ? tol.c_str() : "exact");
    out << line;
  }
  for (const CheckResult& c : report.checks) {
    for (const Violation& v : c.listed) {
      out << "violation [" << v.check << "]";
      if (v.sample >= 0) out << " sample " << v.sample << " (t = " << num(v.t) << " s)";
      out << ": " << v.message << "\n";
    }
    if (c.violations > static_cast<long>(c.listed.size()))
      out << "  ... and " << c.violations - static_cast<long>(c.listed.size()) << " more [" << c.name
          << "] violations\n";
  }
  if (report.ok()) {
    out << "verify: passed, every check within tolerance\n";
  } else {
    out << "verify: FAILED, " << report.violations() << " violations:";
    for (const CheckResult& c : report.checks)
      if (c.violations > 0) out << " " << c.name << " (" << c.violations << ")";
    out << "\n";
  }
  return out.str();
}

}  // namespace regrasp
