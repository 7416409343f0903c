// Joint angles up to whole turns (nearest_turn, core/kinematics.hpp): the planar IK's q1 jumps by
// 2 pi where the tip crosses the base frame's -x axis, and a plan must not. The suite task
// box_ring5_grasp3_cw_60_ik_cut holds a box with a finger whose contact crosses that axis: its
// plan keeps every joint continuous (q follows the integral of qd from sample to sample), the IK
// of that finger really does jump there (so the test sees the case it is about), and the verifier
// accepts the plan (its ik_branch check compares angles up to whole turns).
#include "core/kinematics.hpp"
#include "core/constants.hpp"
#include "core/verify.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <string>

namespace regrasp::planner {
namespace {

TEST(NearestTurn, IsTheWholeTurnWithinPiOfTheReference) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  for (int i = 0; i < 10000; ++i) {
    const double a = u(rng), ref = u(rng);
    const double b = nearest_turn(a, ref);
    const double turns = (b - a) / (2.0 * kPi);
    EXPECT_NEAR(turns, std::round(turns), 1e-12) << a << " " << ref;
    EXPECT_LE(std::abs(b - ref), kPi + 1e-12) << a << " " << ref;
  }
  EXPECT_DOUBLE_EQ(nearest_turn(0.3, 0.0), 0.3);
  EXPECT_NEAR(nearest_turn(-4.096, 2.159), -4.096 + 2.0 * kPi, 1e-15);
  EXPECT_NEAR(nearest_turn(3.0, -3.0), 3.0 - 2.0 * kPi, 1e-15);
}

TEST(JointTurns, PlanKeepsEveryJointContinuousWhereTheIkJumps) {
  const std::string file = std::string(REGRASP_SOURCE_DIR) + "/tasks/suite/box_ring5_grasp3_cw_60_ik_cut.json";
  std::ifstream in(file);
  ASSERT_TRUE(in) << file;
  const nlohmann::json doc = nlohmann::json::parse(in);
  const Task task = io::parse_task(doc);
  (void)seed_ompl(task.planner.seed);
  const PlanTaskResult r = plan_task(task, doc);
  ASSERT_TRUE(r.ok) << r.error;
  const Plan& plan = r.plan;
  ASSERT_GT(plan.samples.size(), 10u);

  // Continuity: from each sample to the next, q moves by the trapezoid of qd up to the
  // trapezoid's error (dt^3 / 12 |qddd|, here well below 0.01 rad); a whole turn is 6.28 rad.
  double worst = 0.0;
  for (std::size_t k = 1; k < plan.samples.size(); ++k) {
    const PlanSample& a = plan.samples[k - 1];
    const PlanSample& b = plan.samples[k];
    const double dt = b.t - a.t;
    for (Eigen::Index j = 0; j < b.q.size(); ++j)
      worst = std::max(worst, std::abs(b.q[j] - a.q[j] - 0.5 * dt * (a.qd[j] + b.qd[j])));
  }
  EXPECT_LT(worst, 0.01) << "a joint jumps between samples";

  // The case itself: somewhere the IK of a holding finger names its angles a whole turn away
  // from the plan's (without the plan's continuity, q would jump by 2 pi there).
  int turned = 0;
  for (const PlanSample& s : plan.samples)
    for (const PlanContactForce& cf : s.contact_forces) {
      int fi = -1;
      for (std::size_t i = 0; i < task.scene.fingers.size(); ++i)
        if (task.scene.fingers[i].name == cf.finger) fi = static_cast<int>(i);
      ASSERT_GE(fi, 0);
      const Finger& f = task.scene.fingers[static_cast<std::size_t>(fi)];
      FingerVec q = FingerVec::Zero();
      q.head(2) = s.q.segment(2 * fi, 2);
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      FingerVec q_ik = FingerVec::Zero();
      ASSERT_EQ(inverse_kinematics(f, 2, fk.tip, q_ik), IkStatus::Ok);
      for (int j = 0; j < 2; ++j) {
        const double d = q_ik[j] - q[j];
        EXPECT_NEAR(std::remainder(d, 2.0 * kPi), 0.0, 1e-6) << "the same configuration up to turns";
        if (std::abs(d) > kPi) ++turned;
      }
    }
  EXPECT_GT(turned, 0) << "no holding finger's IK crosses its cut: the task no longer tests it";

  const VerifyReport report = verify_plan(plan);
  EXPECT_TRUE(report.ok()) << format_report(report);
}

}  // namespace
}  // namespace regrasp::planner
