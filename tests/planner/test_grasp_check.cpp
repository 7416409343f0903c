// check_grasp (planner/grasp_check.hpp) on the peg-in-hole pinch of MODEL.md's reference, and its servo
// stability check on the baton.
#include "planner/grasp_check.hpp"
#include "core/holding.hpp"
#include "core/io/scene_io.hpp"
#include "fixtures.hpp"
#include "planner/map_sweep.hpp"
#include "planner/optimizer_io.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <set>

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

// The check's forces are the ones a plan uses (core/holding.hpp): the smallest multiple s of the
// LP's best internal force whose worst margin reaches the squeeze margin. s is compared with a
// dense grid over [0, 1] (an independent search of the margin along the ray).
TEST(GraspCheck, ForcesAreTheSmallestSqueezeReachingTheMargin) {
  const OptimizeFile f = peg();
  std::vector<Contact> contacts;
  Pose pose;
  pinch_grasp(f.scene, f.map, f.request.pose, 1.5, 0.5, contacts, pose);
  for (const double target : {0.5, 2.0, 5.0}) {
    FeasibilityOptions o;
    o.squeeze_margin = target;
    GraspChecker checker(f.scene);
    const GraspCheck r = checker.check(pose, contacts, f.scene.weights, o);
    ASSERT_TRUE(r.ok()) << r.message();
    const Workspace& sys = checker.measure().sys;
    Eigen::MatrixXd normals(2, 2);
    for (int i = 0; i < 2; ++i) normals.col(i) = (pose.R * checker.normal_at(contacts[static_cast<std::size_t>(i)].p_OC)).head<2>();
    const HoldingForces h = holding_forces(sys, Eigen::VectorXd(), normals, f.scene.object.friction, o.force_margins());
    ASSERT_TRUE(h.finite());
    EXPECT_LT((r.contact_forces - h.f_C).norm(), 1e-12);
    EXPECT_LT((r.lambda - h.lambda).norm(), 1e-12);
    ConeParams cone;
    cone.mu = f.scene.object.friction;
    const double reach = std::min(target, h.best.margin);
    double s_grid = 1.0;
    for (int j = 0; j <= 4000; ++j) {
      const double s = j / 4000.0;
      const Eigen::VectorXd fc = h.loads.col(0) + sys.E * (s * h.best.lambda);
      if (grasp_margin(fc, normals, cone).margin >= reach - 1e-12) {
        s_grid = s;
        break;
      }
    }
    EXPECT_NEAR(h.squeeze, s_grid, 1.0 / 4000 + 1e-12) << "target " << target;
    EXPECT_NEAR(grasp_margin(h.f_C, normals, cone).margin, reach, 1e-9) << "target " << target;
    EXPECT_LT(h.squeeze, 1.0);  // the LP's own force squeezes harder than any of these targets need
  }
}

// Torque limits are checked on the plan's forces, not on the LP's harder squeeze: limits between
// the two torques pass; limits just below the plan's fail.
TEST(GraspCheck, TorqueLimitsAreCheckedOnThePlansForces) {
  OptimizeFile f = peg();
  std::vector<Contact> contacts;
  Pose pose;
  pinch_grasp(f.scene, f.map, f.request.pose, 1.5, 0.5, contacts, pose);
  GraspChecker checker(f.scene);
  const GraspCheck r = checker.check(pose, contacts, f.scene.weights, {});
  ASSERT_TRUE(r.ok()) << r.message();
  const Workspace& sys = checker.measure().sys;
  Eigen::MatrixXd normals(2, 2);
  for (int i = 0; i < 2; ++i) normals.col(i) = (pose.R * checker.normal_at(contacts[static_cast<std::size_t>(i)].p_OC)).head<2>();
  const HoldingForces h = holding_forces(sys, Eigen::VectorXd(), normals, f.scene.object.friction, FeasibilityOptions().force_margins());
  Eigen::VectorXd state = Eigen::VectorXd::Zero(sys.nj);
  state.tail(sys.nj - sys.n) = h.best.lambda;
  const Eigen::VectorXd tau_lp = sys.M_sys * state + sys.g_sys;
  bool harder = false;
  for (int i = 0; i < 2; ++i) {
    Finger& finger = f.scene.fingers[static_cast<std::size_t>(contacts[static_cast<std::size_t>(i)].finger)];
    finger.torque_limits.assign(2, 0.0);
    for (int j = 0; j < 2; ++j) {
      const double plan = std::abs(r.tau[2 * i + j]), lp = std::abs(tau_lp[2 * i + j]);
      harder = harder || lp > 1.1 * plan;
      finger.torque_limits[static_cast<std::size_t>(j)] = lp > 1.1 * plan ? 0.5 * (plan + lp) : 1.05 * plan + 1e-9;
    }
  }
  ASSERT_TRUE(harder) << "the LP's force does not load any joint harder than the plan's";
  const GraspCheck between = check_grasp(f.scene, pose, contacts, f.scene.weights, {});
  EXPECT_TRUE(between.ok()) << between.message();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      f.scene.fingers[static_cast<std::size_t>(contacts[static_cast<std::size_t>(i)].finger)]
          .torque_limits[static_cast<std::size_t>(j)] = 0.9 * std::abs(r.tau[2 * i + j]);
  EXPECT_EQ(check_grasp(f.scene, pose, contacts, f.scene.weights, {}).failure, GraspFailure::TorqueLimit);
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

// Stopping at the first failure (the sequence search's validity checks) reports the same
// failure, contact and message as the full check, over a sweep of pinches that fails in
// several ways (unreachable, singular, not holding, not force closure, collision).
TEST(GraspCheck, StoppingAtTheFirstFailureReportsTheSameFailure) {
  OptimizeFile f = peg();
  GraspChecker checker(f.scene);
  std::vector<Contact> contacts;
  Pose pose;
  FeasibilityOptions full, quick;
  full.min_clearance = quick.min_clearance = 0.05;
  quick.stop_at_first_failure = true;
  std::set<GraspFailure> seen;
  int compared = 0;
  for (const double mu : {0.02, 0.5}) {
    f.scene.object.friction = mu;
    for (double y_t = -0.5; y_t <= 3.0; y_t += 0.25)
      for (double y_c = -1.0; y_c <= 2.0; y_c += 0.25) {
        pinch_grasp(f.scene, f.map, f.request.pose, y_t, y_c, contacts, pose);
        const GraspCheck a = checker.check(pose, contacts, f.scene.weights, full);
        const GraspCheck b = checker.check(pose, contacts, f.scene.weights, quick);
        ASSERT_EQ(a.failure, b.failure) << "y_t " << y_t << ", y_c " << y_c << ", mu " << mu;
        EXPECT_EQ(a.contact, b.contact);
        EXPECT_EQ(a.message(), b.message());
        if (a.ok()) EXPECT_DOUBLE_EQ(a.mu_T, b.mu_T);
        seen.insert(a.failure);
        ++compared;
      }
  }
  EXPECT_GE(seen.size(), 4u) << compared << " grasps compared";
}

}  // namespace
}  // namespace regrasp::planner

// The servo stability check (FeasibilityOptions::servo_frequency): the baton grasp that holds the
// baton by two contacts near one end (the last grasp of the twirl planned with the 5 N margin,
// whose MuJoCo replay diverged under 20 rad/s servos) is unstable at 20 rad/s and stable at
// 100 rad/s; the forces it is judged with are the plan's (smallest squeeze reaching the margin).
TEST(GraspCheckServo, SqueezedEndGraspNeedsStiffServos) {
  const regrasp::Task task = regrasp::io::read_task_file(regrasp::test::source_path("tests/data/tasks/baton_stiff_servos.json"));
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
