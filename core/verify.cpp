// The plan verifier's driver (core/verify.hpp): the recorder, the table of checks (one row per
// entry of the report, in its order; each check a function of core/verify_internal.hpp over the
// shared context), verify_plan for a ManipulationTask and a Plan and for a Plan alone (its embedded task
// parsed), and the report as JSON and as text. The checks and the equations of core/MODEL.md they
// recompute are listed in core/verify.hpp.
#include "core/verify.hpp"

#include "core/io/scene_io.hpp"
#include "core/verify_internal.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace regrasp {
namespace verifier {

void Recorder::add(Check c, const char* name, const char* description, const char* unit, bool margin,
                   double tolerance) {
  CheckResult r;
  r.name = name;
  r.description = description;
  r.unit = unit;
  r.margin = margin;
  r.tolerance = tolerance;
  report_.checks[c] = r;
}

void Recorder::value(Check c, int sample, double t, double v, double limit, const std::string& what) {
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

void Recorder::condition(Check c, int sample, double t, bool ok, const std::string& what) {
  CheckResult& r = report_.checks[c];
  ++r.evaluated;
  if (!r.worst) r.worst = 0.0;
  if (!ok) {
    r.worst = 1.0;
    violation(c, sample, t, 1.0, what);
  }
}

void Recorder::violation(Check c, int sample, double t, double v, const std::string& message) {
  CheckResult& r = report_.checks[c];
  ++r.violations;
  if (static_cast<int>(r.listed.size()) < max_listed_) r.listed.push_back({r.name, sample, t, v, message});
}

namespace {

// One entry of the report and the check that fills it.
struct CheckRow {
  Check id;
  const char* name;
  const char* description;
  const char* unit;
  bool margin;
  double VerifyTolerances::*tolerance;  // null: `fixed`
  double fixed;
  void (*run)(Context&);
};

using T = VerifyTolerances;

// The table, in the order of the report (and of Check).
constexpr CheckRow kChecks[] = {
    {kTime, "time", "sample times strictly increase from 0", "s", false, &T::time, 0.0, check_time},
    {kSchedule, "schedule", "phases and events agree with each other and with the task", "s", false, &T::phase_time,
     0.0, check_schedule},
    {kContactSet, "contact_set", "contact_forces name the phase's fingers; transit fingers are free", "", false, nullptr,
     0.0, check_contact_set},
    {kFingertip, "fingertip", "FK(q) = p_O + R p_OC for contacting fingers", "m", false, &T::position, 0.0,
     check_fingertip},
    {kIkBranch, "ik_branch", "q of a contacting finger = its IK solution (the measure's branch)", "rad", false,
     &T::joint, 0.0, check_ik_branch},
    {kBoundary, "boundary", "contact points (and fingertips in O) lie on the boundary", "m", false, &T::boundary, 0.0,
     check_boundary},
    {kNormal, "normal", "listed normals = inward surface normal at the contact", "", false, &T::normal, 0.0,
     check_normal},
    {kCone, "friction_cone", "contact forces inside the friction cones (margin, f_min = 0)", "N", true, &T::cone, 0.0,
     check_friction_cone},
    {kClosure, "closure",
     "contacting fingers' qd, qdd move with the object as one rigid body, eq. (1), (5) (relative)", "", false,
     &T::closure, 0.0, check_closure},
    {kMotion, "motion", "poses on the task's motion; x_O', x_O'' agree with central differences", "", false,
     &T::fd_floor, 0.0, check_motion},
    {kObjectDynamics, "object_dynamics", "eq. (3): M_O x_O'' + h_O + g_O = W f_C", "N", false, &T::dynamics, 0.0,
     check_object_dynamics},
    {kFingerDynamics, "finger_dynamics", "eq. (2): tau = M_H qdd + h_H + g_H (+ J^T f_C in contact)", "N m", false,
     &T::dynamics, 0.0, check_finger_dynamics},
    {kJointLimits, "joint_limits", "joint positions within limits (margin)", "rad", true, &T::limit, 0.0,
     check_joint_limits},
    {kTorqueLimits, "torque_limits", "listed torques within limits (margin)", "N m", true, &T::limit, 0.0,
     check_torque_limits},
    {kCollision, "collision", "links clear of the object and of each other (clearance)", "m", true, &T::clearance, 0.0,
     check_collision},
    {kMuT, "mu_T", "mu_T (and mu_T_normalised where listed) = recomputation, eq. (19), under the phase's weights",
     "", false, &T::mu_T, 0.0, check_mu_T},
    {kEventMuT, "event_mu_T", "events' mu_T_before / mu_T_after = recomputation", "", false, &T::mu_T, 0.0,
     check_event_mu_T},
    {kSummary, "summary", "summary min_mu_T / mean_mu_T = the samples'", "", false, &T::mu_T, 0.0, check_summary},
    {kContinuity, "continuity",
     "contact-force steps, and the torque steps of the fingers in contact, at a windowed regrasp within 4x the "
     "neighbouring steps "
     "(core/plan_continuity.hpp; ratio)",
     "", false, nullptr, 1.0, check_continuity},
    {kJointMotion, "joint_motion",
     "q moves from sample to sample as the listed qd, qdd say (Hermite rule: no jump, no whole turn)", "rad", false,
     &T::joint_step, 0.0, check_joint_motion},
};
static_assert(sizeof kChecks / sizeof kChecks[0] == kCheckCount, "one row per check");

constexpr bool in_report_order() {
  for (int c = 0; c < kCheckCount; ++c)
    if (kChecks[c].id != c) return false;
  return true;
}
static_assert(in_report_order(), "row c of kChecks fills report entry c");

}  // namespace
}  // namespace verifier

long VerifyReport::violations() const {
  long n = 0;
  for (const auto& c : checks) n += c.violations;
  return n;
}

VerifyReport verify_plan(const ManipulationTask& task, const Plan& plan, const VerifyOptions& options) {
  using namespace verifier;
  if (plan.dimension != task.scene.dimension)
    throw std::invalid_argument("verify_plan: the task has dimension " + std::to_string(task.scene.dimension) +
                                ", the plan " + std::to_string(plan.dimension));
  VerifyReport report;
  report.samples = static_cast<int>(plan.samples.size());
  report.phases = static_cast<int>(plan.phases.size());
  report.events = static_cast<int>(plan.events.size());
  report.checks.resize(kCheckCount);
  Recorder rec(report, options.max_listed);
  for (const CheckRow& row : kChecks)
    rec.add(row.id, row.name, row.description, row.unit, row.margin,
            row.tolerance ? options.tol.*row.tolerance : row.fixed);
  Context ctx(task, plan, options.tol, rec);
  // The plan's joints must be the task's hand's; a plan of another hand is checked no further.
  if (!check_hand(ctx)) return report;
  resolve(ctx);
  for (const CheckRow& row : kChecks) row.run(ctx);
  return report;
}

VerifyReport verify_plan(const Plan& plan, const VerifyOptions& options) {
  const ManipulationTask task = io::parse_manipulation_task_at(plan.task, "task");
  io::require_named_elbows(task.scene, "task");
  return verify_plan(task, plan, options);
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
  using verifier::num;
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
