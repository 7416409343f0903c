// The continuity rule at windowed regrasps (core/plan_continuity.hpp) on a plan built by hand:
// it judges the fingers that touch the object around the switch, not a free finger in transit.
#include "core/plan_continuity.hpp"
#include "core/verify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

namespace regrasp {
namespace {

// Three fingers of one joint each, 100 Hz, one windowed event at t = 0.05 (sample 5). f1 holds
// throughout with a slowly ramping force and torque; f2 and f3 are free, and their torques have
// the given shapes.
Plan plan_with(const std::vector<double>& tau_f2, bool f2_touches) {
  Plan p;
  p.dimension = 2;
  p.joint_names = {"f1/q1", "f2/q1", "f3/q1"};
  PlanEvent e;
  e.t = 0.05;
  e.t_contact = 0.03;
  e.t_release = 0.07;
  e.release = "f3";
  e.regrasp = "f2";
  e.contact = Eigen::Vector2d(0.1, 0.0);
  p.events.push_back(e);
  for (int i = 0; i < 10; ++i) {
    PlanSample s;
    s.t = 0.01 * i;
    s.tau = Eigen::Vector3d(1.0 + 0.1 * i, tau_f2[static_cast<std::size_t>(i)], 2.0 + 0.05 * i * i);
    PlanContactForce c;
    c.finger = "f1";
    c.force = Eigen::Vector2d(5.0 + 0.2 * i, 1.0);
    s.contact_forces.push_back(c);
    if (f2_touches && i == 4) {
      PlanContactForce c2;
      c2.finger = "f2";
      c2.force = Eigen::Vector2d(0.0, 0.0);
      s.contact_forces.push_back(c2);
    }
    p.samples.push_back(s);
  }
  return p;
}

// With the verifier's own round-off floor (the steps here are 0.1 and more).
bool steps_beyond(const Plan& p, const std::string& what) {
  for (const SwitchStep& st : switch_steps(p, VerifyTolerances().dynamics))
    if (st.what == what && st.step > st.bound) return true;
  return false;
}

bool listed(const Plan& p, const std::string& what) {
  for (const SwitchStep& st : switch_steps(p, VerifyTolerances().dynamics))
    if (st.what == what) return true;
  return false;
}

// A torque pulse at the switch sample: a step of 10 between samples 4 and 5, 1 on either side.
const std::vector<double> kPulse{0, 0, 0, 0, 1, 11, 12, 12, 12, 12};

TEST(PlanContinuity, AFreeFingersTorqueIsNotJudgedAtTheSwitch) {
  const Plan p = plan_with(kPulse, false);
  EXPECT_FALSE(listed(p, "joint \"f2/q1\" torque")) << "f2 is free at all four samples";
  EXPECT_FALSE(listed(p, "joint \"f3/q1\" torque"));
  EXPECT_TRUE(listed(p, "joint \"f1/q1\" torque")) << "f1 holds";
  EXPECT_FALSE(steps_beyond(p, "joint \"f1/q1\" torque"));
  EXPECT_FALSE(steps_beyond(p, "finger \"f1\" contact force"));
}

TEST(PlanContinuity, AHoldingFingersTorqueStepIsCaught) {
  // The same pulse on a finger that touches the object at one of the four samples.
  const Plan p = plan_with(kPulse, true);
  EXPECT_TRUE(steps_beyond(p, "joint \"f2/q1\" torque"));
  // And a step in the holding finger's own torque.
  Plan q = plan_with(kPulse, false);
  for (std::size_t i = 5; i < q.samples.size(); ++i) q.samples[i].tau[0] += 3.0;
  EXPECT_TRUE(steps_beyond(q, "joint \"f1/q1\" torque"));
  // Its contact force stepping is caught whatever the torques do.
  Plan r = plan_with(kPulse, false);
  for (std::size_t i = 5; i < r.samples.size(); ++i) r.samples[i].contact_forces[0].force[0] += 4.0;
  EXPECT_TRUE(steps_beyond(r, "finger \"f1\" contact force"));
}

}  // namespace
}  // namespace regrasp
