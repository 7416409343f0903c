// check_grasp (planner/grasp_check.hpp) on the peg-in-hole pinch of MODEL.md's reference, and its servo
// stability check on the baton.
#include "planner/grasp_check.hpp"
#include "core/io/scene_io.hpp"
#include "fixtures.hpp"
#include "planner/map_sweep.hpp"
#include "planner/optimizer_io.hpp"

#include <gtest/gtest.h>

namespace regrasp::planner {
namespace {

OptimizeFile peg() { return read_optimize_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/peg_in_hole.json"); }

GraspCheck pinch(const OptimizeFile& f, double y_t, double y_c, const FeasibilityOptions& o = {}) {
  std::vector<Contact> contacts;
  Pose pose;
  pinch_grasp(f.scene, f.map, f.request.pose, y_t, y_c, contacts, pose);
  return check_grasp(f.scene, pose, contacts, f.scene.weights, o);
}

TEST(GraspCheck, ReferenceGraspIsFeasibleWithMeasureOfModelMd) {
  const OptimizeFile f = peg();
  const GraspCheck r = pinch(f, 1.5, 0.5);
  ASSERT_TRUE(r.ok()) << r.message();
  // MODEL.md reference value (7 digits given there).
  EXPECT_NEAR(r.mu_T, 0.0975538, 5e-7);
  // Holding (eq. 4): each finger carries half the weight tangentially, and the internal force
  // of largest margin squeezes. f_t = m g / 2 = 4.905 N up on both contacts.
  ASSERT_EQ(r.contact_forces.size(), 4);
  EXPECT_NEAR(r.contact_forces[1], 4.905, 1e-6);
  EXPECT_NEAR(r.contact_forces[3], 4.905, 1e-6);
  EXPECT_GT(r.contact_forces[0], 0.0);  // left finger pushes +x (inward)
  EXPECT_LT(r.contact_forces[2], 0.0);
  EXPECT_GT(r.holding_margin, 0.0);
  EXPECT_GT(r.epsilon, 0.0);
}

TEST(GraspCheck, HoldingFailsWithTinyFriction) {
  OptimizeFile f = peg();
  // mu = 0.01 needs f_n >= m g / (2 mu) = 490 N per finger; the internal force is bounded by
  // kLambdaBoundFactor times the load (core/contact.hpp), so no admissible lambda holds it.
  f.scene.object.friction = 0.01;
  FeasibilityOptions o;
  o.check_force_closure = false;
  const GraspCheck r = pinch(f, 1.5, 0.5, o);
  EXPECT_EQ(r.failure, GraspFailure::NotHolding) << r.message();
  EXPECT_LT(r.holding_margin, 0.0);
  EXPECT_TRUE(r.evaluable);
  // The same grasp holds with the task's friction 0.5.
  f.scene.object.friction = 0.5;
  EXPECT_TRUE(pinch(f, 1.5, 0.5, o).ok());
}

TEST(GraspCheck, HoldingMarginRequirementIsEnforced) {
  const OptimizeFile f = peg();
  const double margin = pinch(f, 1.5, 0.5).holding_margin;
  FeasibilityOptions o;
  o.holding_margin = margin * 1.01;
  EXPECT_EQ(pinch(f, 1.5, 0.5, o).failure, GraspFailure::NotHolding);
  o.holding_margin = margin * 0.99;
  EXPECT_TRUE(pinch(f, 1.5, 0.5, o).ok());
}

TEST(GraspCheck, UnreachableContact) {
  const OptimizeFile f = peg();
  // Fingertips at height 2.5 > l1 + l2 = 2 above the bases.
  const GraspCheck r = pinch(f, 2.5, 0.5);
  EXPECT_EQ(r.failure, GraspFailure::Unreachable);
  EXPECT_FALSE(r.evaluable);
  EXPECT_GE(r.contact, 0);
}

TEST(GraspCheck, StretchedFingerIsSingular) {
  const OptimizeFile f = peg();
  // y_t = l1 + l2 exactly: both fingers stretched, J singular (paper: mu_T collapses at y_t = 2).
  const GraspCheck r = pinch(f, 2.0, 0.5);
  EXPECT_EQ(r.failure, GraspFailure::Singular) << r.message();
  EXPECT_FALSE(r.evaluable);
}

TEST(GraspCheck, JointAndTorqueLimits) {
  OptimizeFile f = peg();
  const GraspCheck free = pinch(f, 1.5, 0.5);
  ASSERT_TRUE(free.ok());
  // A joint limit just below the left finger's q1.
  const double q1 = free.q(0, 0);
  f.scene.fingers[0].joint_limits = {{-3.0, q1 - 1e-3}, {-3.0, 3.0}};
  EXPECT_EQ(pinch(f, 1.5, 0.5).failure, GraspFailure::JointLimit);
  f.scene.fingers[0].joint_limits = {{-3.0, q1 + 1e-3}, {-3.0, 3.0}};
  EXPECT_TRUE(pinch(f, 1.5, 0.5).ok());
  f.scene.fingers[0].joint_limits.clear();
  // Torque limit below the holding torque |tau_1| of the left finger.
  const double tau1 = std::abs(free.tau[0]);
  f.scene.fingers[0].torque_limits = {0.5 * tau1, 1e6};
  const GraspCheck t = pinch(f, 1.5, 0.5);
  EXPECT_EQ(t.failure, GraspFailure::TorqueLimit) << t.message();
  EXPECT_EQ(t.contact, 0);
}

TEST(GraspCheck, TorquesBalanceGravityAndContactForces) {
  const OptimizeFile f = peg();
  std::vector<Contact> contacts;
  Pose pose;
  pinch_grasp(f.scene, f.map, f.request.pose, 1.5, 0.5, contacts, pose);
  const GraspCheck r = check_grasp(f.scene, pose, contacts, f.scene.weights, {});
  ASSERT_TRUE(r.ok());
  // Static equilibrium of each finger (eq. 2 at rest): tau = g_H + J^T f_C.
  for (int i = 0; i < 2; ++i) {
    const Finger& finger = f.scene.fingers[static_cast<std::size_t>(contacts[static_cast<std::size_t>(i)].finger)];
    FingerKinematics fk;
    forward_kinematics(finger, FingerVec(r.q(i, 0), r.q(i, 1), 0.0), fk);
    const FingerVec gH = finger_gravity(finger, fk, f.scene.gravity);
    const Eigen::Vector2d expected =
        gH.head<2>() + fk.J.topLeftCorner<2, 2>().transpose() * r.contact_forces.segment<2>(2 * i);
    EXPECT_NEAR((r.tau.segment<2>(2 * i) - expected).norm(), 0.0, 1e-9 * (1.0 + expected.norm()));
  }
}

TEST(GraspCheck, CachedContactConditionsGiveTheSameAnswer) {
  const OptimizeFile f = peg();
  GraspChecker checker(f.scene);
  ContactConditions cache;
  std::vector<Contact> contacts;
  Pose pose;
  for (double y_t : {1.2, 1.5, 1.9}) {
    pinch_grasp(f.scene, f.map, f.request.pose, y_t, 0.3, contacts, pose);
    const GraspCheck a = checker.check(pose, contacts, f.scene.weights, {}, &cache);
    const GraspCheck b = checker.check(pose, contacts, f.scene.weights, {});
    EXPECT_EQ(a.failure, b.failure);
    EXPECT_DOUBLE_EQ(a.mu_T, b.mu_T);
    EXPECT_NEAR(a.holding_margin, b.holding_margin, 1e-9);
    EXPECT_NEAR(a.epsilon, b.epsilon, 1e-12);
  }
}

}  // namespace
}  // namespace regrasp::planner

// The servo stability check (FeasibilityOptions::servo_frequency): the baton grasp that holds the
// baton by two contacts near one end (the last grasp of the twirl planned with the 5 N margin,
// whose MuJoCo replay diverged under 20 rad/s servos) is unstable at 20 rad/s and stable at
// 100 rad/s; the forces it is judged with are the plan's (smallest squeeze reaching the margin).
TEST(GraspCheckServo, SqueezedEndGraspNeedsStiffServos) {
  const regrasp::Task task = regrasp::io::read_task_file(regrasp::test::source_path("tasks/baton_twirl.json"));
  const std::vector<regrasp::Contact> c = {{0, regrasp::Vec3(-0.3428, 0.15, 0)}, {1, regrasp::Vec3(-0.6, -0.0918, 0)}};
  const regrasp::Pose pose = regrasp::Pose::planar(0.0, 1.5, 2.5);
  regrasp::planner::FeasibilityOptions o;
  o.squeeze_margin = 5.0;
  o.servo_frequency = 20.0;
  const auto slow = regrasp::planner::check_grasp(task.scene, pose, c, Eigen::VectorXd(), o);
  EXPECT_EQ(slow.failure, regrasp::planner::GraspFailure::Unstable) << slow.message();
  EXPECT_LT(slow.stiffness_ratio, 0.0);
  EXPECT_NE(slow.message().find("stiffness ratio"), std::string::npos);
  o.servo_frequency = 100.0;
  const auto stiff = regrasp::planner::check_grasp(task.scene, pose, c, Eigen::VectorXd(), o);
  EXPECT_TRUE(stiff.ok()) << stiff.message();
  EXPECT_GT(stiff.stiffness_ratio, 0.25);
  o.servo_frequency = 0.0;  // not asked: not checked
  EXPECT_TRUE(regrasp::planner::check_grasp(task.scene, pose, c, Eigen::VectorXd(), o).ok());
}
