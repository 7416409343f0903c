// Handover windows (planner/handover.hpp): the window rule, and the baton twirl planned with its
// planner.handover_time (the default 0.1 s) against the same task with instantaneous regrasps
// (handover_time 0): no step in torques and contact forces at the switches with windows, the
// step without; k+1 contacts that hold in every window (the verifier passes, and fails when the
// regrasping finger's force is dropped); the verifier's continuity check catches a step; no
// finger is both in contact and in transit.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/plan_continuity.hpp"
#include "core/verify.hpp"
#include "planner/handover.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <set>

namespace regrasp::planner {
namespace {

using io::Json;

TEST(HandoverWindows, FollowTheRule) {
  // h/2 = 0.1 s, clipped to a third of the neighbouring phases; t_0 = 0, t_P = D.
  const std::vector<double> switches = {0.9, 1.0, 2.0};
  const auto w = handover_windows(switches, 3.0, 0.2);
  ASSERT_EQ(w.size(), 3u);
  EXPECT_NEAR(w[0].t_release - w[0].t_switch, 0.1 / 3.0, 1e-15);  // 1.0 - 0.9 = 0.1 after it
  EXPECT_NEAR(w[1].t_switch - w[1].t_contact, 0.1 / 3.0, 1e-15);
  EXPECT_NEAR(w[2].t_switch - w[2].t_contact, 0.1, 1e-15);
  for (std::size_t i = 0; i < w.size(); ++i) {
    EXPECT_DOUBLE_EQ(w[i].t_switch, switches[i]);
    EXPECT_NEAR(w[i].t_switch - w[i].t_contact, w[i].t_release - w[i].t_switch, 1e-15);
    if (i > 0) EXPECT_LT(w[i - 1].t_release, w[i].t_contact);  // a third of every phase is left
  }
  for (const HandoverWindow& x : handover_windows(switches, 3.0, 0.0)) {
    EXPECT_EQ(x.t_contact, x.t_switch);
    EXPECT_EQ(x.t_release, x.t_switch);
  }
}

// a(t): 0 to t_contact, 1 from t_release, monotone, and at rest at both ends (its slope from
// one-sided differences vanishes there), the centre at 1/2 with the quintic's peak slope 1.875 / L.
TEST(HandoverWindows, BlendIsRestToRest) {
  const HandoverWindow w{1.0, 0.9, 1.1};
  const double L = w.t_release - w.t_contact, h = 1e-6;
  EXPECT_EQ(handover_blend(w, 0.5), 0.0);
  EXPECT_EQ(handover_blend(w, w.t_contact), 0.0);
  EXPECT_EQ(handover_blend(w, w.t_release), 1.0);
  EXPECT_EQ(handover_blend(w, 2.0), 1.0);
  EXPECT_NEAR(handover_blend(w, w.t_switch), 0.5, 1e-12);
  // One-sided slopes: s(u) ~ 10 u^3 near the ends, so the difference quotient is ~10 h^2 / L^3.
  const double rest = 2.0 * 10.0 * h * h / (L * L * L);
  EXPECT_LT((handover_blend(w, w.t_contact + h) - handover_blend(w, w.t_contact)) / h, rest);
  EXPECT_LT((handover_blend(w, w.t_release) - handover_blend(w, w.t_release - h)) / h, rest);
  const double slope = (handover_blend(w, w.t_switch + h) - handover_blend(w, w.t_switch - h)) / (2 * h);
  EXPECT_NEAR(slope, 1.875 / L, 1e-6);
  double prev = 0.0;
  for (double t = w.t_contact; t <= w.t_release; t += L / 50) {
    const double a = handover_blend(w, t);
    EXPECT_GE(a, prev);
    prev = a;
  }
}

// ---- the baton twirl ---------------------------------------------------------------------------

Json baton_json(double handover_time) {
  std::ifstream in(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json");
  Json doc = Json::parse(in);
  if (handover_time >= 0.0) doc["planner"]["handover_time"] = handover_time;
  return doc;
}

Plan plan_baton(double handover_time) {
  (void)seed_ompl(1);
  const Json doc = baton_json(handover_time);
  const PlanTaskResult r = plan_task(io::parse_task(doc), doc);
  if (!r.ok) throw std::runtime_error("the baton twirl does not plan: " + r.error);
  return r.plan;
}

const Plan& windowed() {  // the fixture as written: planner.handover_time defaults to 0.1 s
  static const Plan p = plan_baton(-1.0);
  return p;
}
const Plan& instantaneous() {
  static const Plan p = plan_baton(0.0);
  return p;
}

// The force of `finger` at a sample, zero when it has none.
Eigen::Vector2d force_of(const PlanSample& s, const std::string& finger) {
  for (const PlanContactForce& c : s.contact_forces)
    if (c.finger == finger) return c.force.head<2>();
  return Eigen::Vector2d::Zero();
}

bool lists(const PlanSample& s, const std::string& finger) {
  return std::any_of(s.contact_forces.begin(), s.contact_forces.end(),
                     [&](const PlanContactForce& c) { return c.finger == finger; });
}

// Largest sample-to-sample change of the contact forces (every finger, a missing force counting
// as zero) and of the torques of the fingers that hold at both samples (a free finger's torque
// follows its transit's accelerations, which have nothing to do with the regrasp), split into
// the steps inside phases and those that touch a handover window or cross a switch. The windows
// are `windows_of`'s (the windowed plan's), so that both plans are split at the same times.
struct Steps {
  double tau_in = 0.0, force_in = 0.0, tau_window = 0.0, force_window = 0.0;
};
Steps steps(const Plan& plan, const Plan& windows_of) {
  Steps out;
  const auto in_window = [&](double t) {
    for (const PlanEvent& e : windows_of.events)
      if (t >= e.window_start() - 1e-9 && t <= e.window_end() + 1e-9) return true;
    return false;
  };
  const auto phase = [&](double t) {
    int k = 0;
    for (std::size_t i = 0; i < plan.phases.size(); ++i)
      if (t >= plan.phases[i].t_start - 1e-9) k = static_cast<int>(i);
    return k;
  };
  const std::vector<std::string> fingers = plan.finger_names();
  for (std::size_t i = 1; i < plan.samples.size(); ++i) {
    const PlanSample& a = plan.samples[i - 1];
    const PlanSample& b = plan.samples[i];
    double dtau = 0.0, dforce = 0.0;
    for (std::size_t j = 0; j < plan.joint_names.size(); ++j) {
      const std::string f = plan.joint_names[j].substr(0, plan.joint_names[j].find('/'));
      if (lists(a, f) && lists(b, f)) dtau = std::max(dtau, std::abs(b.tau[static_cast<Eigen::Index>(j)] - a.tau[static_cast<Eigen::Index>(j)]));
    }
    for (const std::string& f : fingers) dforce = std::max(dforce, (force_of(b, f) - force_of(a, f)).norm());
    const bool window = in_window(a.t) || in_window(b.t) || phase(a.t) != phase(b.t);
    (window ? out.tau_window : out.tau_in) = std::max(window ? out.tau_window : out.tau_in, dtau);
    (window ? out.force_window : out.force_in) = std::max(window ? out.force_window : out.force_in, dforce);
  }
  return out;
}

// The factor. Inside a phase the forces change with the pose and the object's acceleration, a
// few newtons per sample (~7.5 N on the baton). Across a window the blend moves the whole
// difference between the two grasps' forces, which an instantaneous regrasp applies in one
// step (~360 N), at the blend's rate: at most s'(1/2) dt / (t_release - t_contact) =
// 1.875 x 0.01 s / 0.1 s = 19 % of it per sample (0.1 s windows by default), ~68 N. So a
// windowed step is at most about a fifth of the instantaneous one (0.3 leaves room for the
// change of the two grasps' forces over the window), while the instantaneous plan's step is ~50
// times the in-phase rate (more than kStepFactor = 6).
constexpr double kStepFactor = 6.0;
constexpr double kWindowedShare = 0.3;

TEST(HandoverBaton, NoStepAtTheSwitches) {
  const Plan& w = windowed();
  ASSERT_EQ(w.events.size(), 3u);
  for (const PlanEvent& e : w.events) {
    ASSERT_TRUE(e.t_contact && e.t_release);
    EXPECT_GT(*e.t_release - *e.t_contact, 0.05);
  }
  const Steps s = steps(w, w);
  const Steps z = steps(instantaneous(), w);
  std::cout << "windowed:      in phases tau " << s.tau_in << " N m, force " << s.force_in << " N; across windows tau "
            << s.tau_window << " N m, force " << s.force_window << " N\n"
            << "instantaneous: in phases tau " << z.tau_in << " N m, force " << z.force_in << " N; at the switches tau "
            << z.tau_window << " N m, force " << z.force_window << " N\n";
  EXPECT_LE(s.tau_window, kWindowedShare * z.tau_window);
  EXPECT_LE(s.force_window, kWindowedShare * z.force_window);
  // The blend's own prediction: the in-phase rate plus 1.875 dt / (t_release - t_contact) of the
  // instantaneous step (with 20 % for the change of the two grasps' forces over the window).
  const double dt = w.samples[1].t - w.samples[0].t;
  double shortest = 1e9;
  for (const PlanEvent& e : w.events) shortest = std::min(shortest, *e.t_release - *e.t_contact);
  EXPECT_LE(s.force_window, 1.2 * (s.force_in + 1.875 * dt / shortest * z.force_window));
}

// The contrast, so that the test above can fail: with handover_time 0 the step is there.
TEST(HandoverBaton, InstantaneousRegraspsStep) {
  const Plan& z = instantaneous();
  for (const PlanEvent& e : z.events) EXPECT_FALSE(e.t_contact || e.t_release);
  const Steps s = steps(z, windowed());
  EXPECT_GT(s.tau_window, kStepFactor * s.tau_in);
  EXPECT_GT(s.force_window, kStepFactor * s.force_in);
}

// In every window the k+1 contacts hold: every sample lists k+1 forces, the regrasping finger's
// from t_contact and the releasing finger's to t_release, and the independent verifier (object
// dynamics, cones, closure with all of them) passes, continuity included.
TEST(HandoverBaton, WindowsHoldWithEveryContact) {
  const Plan& p = windowed();
  const int k = io::parse_task(p.task).grasp_size;
  int in_window = 0;
  for (const PlanSample& s : p.samples)
    for (const PlanEvent& e : p.events) {
      if (s.t < *e.t_contact || s.t > *e.t_release) continue;
      ++in_window;
      EXPECT_EQ(static_cast<int>(s.contact_forces.size()), k + 1) << "t = " << s.t;
      EXPECT_TRUE(lists(s, e.regrasp) && lists(s, e.release)) << "t = " << s.t;
    }
  EXPECT_GE(in_window, 3 * 9);  // 0.1 s windows at 100 Hz
  const VerifyReport r = verify_plan(p);
  std::cout << format_report(r);
  EXPECT_TRUE(r.ok());
  for (const CheckResult& c : r.checks)
    if (c.name == "continuity") EXPECT_GE(c.evaluated, 3 * 9);  // 3 events, 6 joints + 3 fingers
}

long violations_of(const VerifyReport& r, const std::string& check) {
  for (const CheckResult& c : r.checks)
    if (c.name == check) return c.violations;
  return -1;
}

// The blend needs the regrasping finger: without its force (the sample before the switch, where
// it carries about half the load) the object is not balanced.
TEST(HandoverBaton, DroppingTheRegraspingForceFails) {
  Plan p = windowed();
  const PlanEvent& e = p.events[1];
  std::size_t i = 0;
  while (p.samples[i + 1].t < e.t) ++i;  // the last sample before the switch
  PlanSample& s = p.samples[i];
  ASSERT_GE(s.t, *e.t_contact);
  const auto it = std::find_if(s.contact_forces.begin(), s.contact_forces.end(),
                               [&](const PlanContactForce& c) { return c.finger == e.regrasp; });
  ASSERT_NE(it, s.contact_forces.end());
  EXPECT_GT(it->force.norm(), 10.0);
  // Zeroed (still listed): the k kept contacts alone do not balance the object, and the finger's
  // torque no longer matches its dynamics.
  Plan zeroed = p;
  zeroed.samples[i].contact_forces[static_cast<std::size_t>(it - s.contact_forces.begin())].force.setZero();
  const VerifyReport rz = verify_plan(zeroed);
  EXPECT_FALSE(rz.ok());
  EXPECT_GT(violations_of(rz, "object_dynamics"), 0);
  EXPECT_GT(violations_of(rz, "finger_dynamics"), 0);
  // Dropped from the list: the finger holds in the window but has no contact force.
  s.contact_forces.erase(it);
  io::validate_plan(p);  // still a well-formed plan file
  const VerifyReport r = verify_plan(p);
  EXPECT_FALSE(r.ok());
  EXPECT_GT(violations_of(r, "contact_set"), 0);
}

// The continuity check fails a plan that declares windows but steps: the instantaneous plan with
// each event's window declared as its instant [t, t].
TEST(HandoverBaton, ContinuityCheckCatchesAStep) {
  Plan p = instantaneous();
  ASSERT_TRUE(verify_plan(p).ok());
  for (PlanEvent& e : p.events) e.t_contact = e.t_release = e.t;
  const VerifyReport r = verify_plan(p);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.violations(), violations_of(r, "continuity"));
  // Every switch steps, in its forces and in its torques.
  std::set<int> force_steps, torque_steps;
  for (const SwitchStep& st : switch_steps(p, VerifyTolerances().dynamics))
    if (st.step > st.bound) (st.what.find("contact force") != std::string::npos ? force_steps : torque_steps).insert(st.event);
  EXPECT_EQ(force_steps.size(), p.events.size());
  EXPECT_EQ(torque_steps.size(), p.events.size());
  // The windowed plan's steps are within the bound everywhere.
  for (const SwitchStep& st : switch_steps(windowed(), VerifyTolerances().dynamics)) EXPECT_LE(st.step, st.bound) << st.what;
}

// A finger listed in contact_forces is never listed in transit (the plan reader refuses it),
// with and without windows, including the samples at the switch instants and window ends.
TEST(HandoverBaton, NoFingerInContactAndInTransit) {
  for (const Plan* p : {&windowed(), &instantaneous()}) {
    int transit_samples = 0;
    for (const PlanSample& s : p->samples) {
      if (!s.transit) continue;
      ++transit_samples;
      for (const std::string& f : *s.transit) EXPECT_FALSE(lists(s, f)) << f << " at t = " << s.t;
    }
    EXPECT_GT(transit_samples, 50);
    EXPECT_NO_THROW(io::validate_plan(*p));
  }
}

}  // namespace
}  // namespace regrasp::planner
