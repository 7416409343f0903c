// The replay's reference for the fingers that touch nothing under the object controller
// (planner/physics_internal.hpp free_finger_reference): the quintic Hermite of the samples' q, qd,
// qdd with the finger's inverse dynamics as feedforward.
//
// - It reproduces a quintic exactly, its velocity and acceleration are the derivatives of its
//   position (central differences), and its feedforward is M_H qdd + h_H + g_H of that quintic.
// - At every sample of a planned task, for every finger free at that sample, its feedforward is
//   the plan's own torque (the planner's inverse dynamics, planner/schedule.hpp): the two agree.
// - On a task whose regrasping finger has a 30 ms approach, the replay with it passes where the
//   cubic reference with linear torques (joint PD's) fails, nominally and in most trials.
#include "core/io/plan_io.hpp"
#include "core/kinematics.hpp"
#include "planner/physics.hpp"
#include "planner/physics_internal.hpp"
#include "planner/physics_trials.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

namespace regrasp::planner {
namespace {

// A quintic per joint on [0, h] and its derivatives.
struct Quintic {
  std::array<double, 6> c{};  // coefficients of t^0 .. t^5
  double q(double t) const {
    double v = 0.0;
    for (int k = 5; k >= 0; --k) v = v * t + c[static_cast<std::size_t>(k)];
    return v;
  }
  double qd(double t) const {
    double v = 0.0;
    for (int k = 5; k >= 1; --k) v = v * t + k * c[static_cast<std::size_t>(k)];
    return v;
  }
  double qdd(double t) const {
    double v = 0.0;
    for (int k = 5; k >= 2; --k) v = v * t + k * (k - 1) * c[static_cast<std::size_t>(k)];
    return v;
  }
};

Task baton_task() { return io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json"); }

TEST(FreeFingerReference, ReproducesAQuinticWithItsDerivativesAndInverseDynamics) {
  const Task task = baton_task();
  const Finger& finger = task.scene.fingers[1];
  const std::array<int, 2> joints{2, 3};  // the finger's joints in a plan of the whole hand
  const int nj = 2 * static_cast<int>(task.scene.fingers.size());
  const double h = 0.01;
  const std::array<Quintic, 2> path{Quintic{{0.7, 1.9, -30.0, 400.0, -9000.0, 2.0e5}},
                                    Quintic{{1.2, -2.5, 45.0, -700.0, 1.1e4, -3.0e5}}};
  PlanSample sa, sb;
  for (PlanSample* s : {&sa, &sb}) {
    s->q = Eigen::VectorXd::Zero(nj);
    s->qd = Eigen::VectorXd::Zero(nj);
    s->qdd = Eigen::VectorXd::Zero(nj);
  }
  for (int i = 0; i < 2; ++i) {
    const int a = joints[static_cast<std::size_t>(i)];
    sa.q[a] = path[i].q(0.0);
    sa.qd[a] = path[i].qd(0.0);
    sa.qdd[a] = path[i].qdd(0.0);
    sb.q[a] = path[i].q(h);
    sb.qd[a] = path[i].qd(h);
    sb.qdd[a] = path[i].qdd(h);
  }
  const auto at = [&](double u, Eigen::VectorXd& q, Eigen::VectorXd& qd, Eigen::VectorXd& ff) {
    q = qd = ff = Eigen::VectorXd::Constant(nj, -7.0);
    detail::free_finger_reference(finger, task.scene.gravity, sa, sb, h, u, joints, q, qd, ff);
  };
  // Tolerances: round-off only (measured 2e-16 rad and 8e-15 rad/s), far inside them.
  Eigen::VectorXd q, qd, ff;
  for (const double u : {0.0, 0.25, 0.5, 0.8, 1.0}) {
    at(u, q, qd, ff);
    for (int i = 0; i < 2; ++i) {
      const int a = joints[static_cast<std::size_t>(i)];
      EXPECT_NEAR(q[a], path[i].q(u * h), 1e-12) << "u " << u;
      EXPECT_NEAR(qd[a], path[i].qd(u * h), 1e-9) << "u " << u;
    }
    EXPECT_EQ(q[0], -7.0) << "another finger's joints are left alone";
    EXPECT_EQ(ff[nj - 1], -7.0);
  }
  // Velocity against central differences of the reference's position in time: eps = 1e-6 s
  // leaves a truncation of eps^2 / 6 times the third derivative and a round-off of about
  // 1e-16 / eps, together under 1e-9 here (measured 8e-10 rad/s); tolerance 1e-5 relative.
  const double eps = 1e-6;
  for (const double u : {0.2, 0.5, 0.9}) {
    Eigen::VectorXd qp, qm, qc, unused_qd, unused_ff, qdc;
    at(u + eps / h, qp, unused_qd, unused_ff);
    at(u - eps / h, qm, unused_qd, unused_ff);
    at(u, qc, qdc, unused_ff);
    for (const int a : joints)
      EXPECT_NEAR((qp[a] - qm[a]) / (2 * eps), qdc[a], 1e-5 * (1.0 + std::abs(qdc[a]))) << "u " << u;
  }
  // The feedforward is the inverse dynamics of the quintic it reproduces, M_H qdd + h_H + g_H at
  // the quintic's q, qd, qdd (so its acceleration is the quintic's too), at the samples and
  // between them (measured 1e-11 N m: the same computation on the same numbers but for the
  // reference's round-off; tolerance 1e-8 relative).
  for (const double u : {0.0, 0.3, 0.6, 1.0}) {
    at(u, q, qd, ff);
    FingerVec qt = FingerVec::Zero(), qdt = FingerVec::Zero(), qddt = FingerVec::Zero();
    for (int i = 0; i < 2; ++i) {
      qt[i] = path[i].q(u * h);
      qdt[i] = path[i].qd(u * h);
      qddt[i] = path[i].qdd(u * h);
    }
    FingerKinematics fk;
    forward_kinematics(finger, qt, fk);
    const FingerVec tau = finger_inertia(finger, fk) * qddt + finger_coriolis(finger, qt, qdt) +
                          finger_gravity(finger, fk, task.scene.gravity);
    for (int i = 0; i < 2; ++i)
      EXPECT_NEAR(ff[joints[static_cast<std::size_t>(i)]], tau[i], 1e-8 * (1.0 + std::abs(tau[i]))) << "u " << u;
  }
}

// The task whose regrasping finger has a 30 ms approach (tests/data/tasks/disc_quick_approach.json).
class DiscQuickApproach : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const Task task = io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/disc_quick_approach.json");
    (void)seed_ompl(task.planner.seed);
    const PlanTaskResult r = plan_task(task);
    ASSERT_TRUE(r.ok) << r.error;
    plan_ = new Plan(r.plan);
    task_ = new Task(io::parse_task(r.plan.task));
  }
  static void TearDownTestSuite() {
    delete plan_;
    delete task_;
    plan_ = nullptr;
    task_ = nullptr;
  }
  static Plan* plan_;
  static Task* task_;
};
Plan* DiscQuickApproach::plan_ = nullptr;
Task* DiscQuickApproach::task_ = nullptr;

// At every sample, a finger free there (its tip not on the object: no contact force listed for
// it) has the plan's own torque as the reference's feedforward at u = 0 (measured: equal to the
// last bit; the tolerance, 1e-6 relative, would admit a plan written and read back with fewer
// digits).
TEST_F(DiscQuickApproach, FeedforwardAtTheSamplesIsThePlansTorque) {
  ASSERT_NE(plan_, nullptr);
  int compared = 0;
  for (std::size_t k = 0; k + 1 < plan_->samples.size(); ++k) {
    const PlanSample& s = plan_->samples[k];
    for (std::size_t j = 0; j < task_->scene.fingers.size(); ++j) {
      const std::string& name = task_->scene.fingers[j].name;
      const bool touches = std::any_of(s.contact_forces.begin(), s.contact_forces.end(),
                                       [&](const PlanContactForce& c) { return c.finger == name; });
      if (touches) continue;
      std::array<int, 2> joints{-1, -1};
      int found = 0;
      for (std::size_t a = 0; a < plan_->joint_names.size() && found < 2; ++a)
        if (Plan::finger_of_joint(plan_->joint_names[a]) == name) joints[static_cast<std::size_t>(found++)] = static_cast<int>(a);
      ASSERT_EQ(found, 2);
      Eigen::VectorXd q = s.q, qd = s.qd, ff = s.tau;
      ff.setConstant(1e9);
      detail::free_finger_reference(task_->scene.fingers[j], task_->scene.gravity, s, plan_->samples[k + 1],
                                    plan_->samples[k + 1].t - s.t, 0.0, joints, q, qd, ff);
      for (const int a : joints) EXPECT_NEAR(ff[a], s.tau[a], 1e-6 * (1.0 + std::abs(s.tau[a]))) << "t " << s.t << " " << name;
      ++compared;
    }
  }
  EXPECT_GT(compared, 50) << "too few free-finger samples: the comparison says little";
}

// The 30 ms approach: with the quintic reference and computed torque the replay passes,
// nominally and in at least 19 of 20 perturbed trials; with joint PD's cubic reference and
// linear torques it fails nominally and in most trials. Same plan, same worlds.
TEST_F(DiscQuickApproach, QuinticReferencePassesWhereTheCubicOneFails) {
  ASSERT_NE(plan_, nullptr);
  PhysicsOptions quintic, cubic;
  cubic.object_control.free_computed_torque = false;
  EXPECT_TRUE(simulate_plan(*task_, *plan_, quintic).ok());
  const PhysicsReport fails = simulate_plan(*task_, *plan_, cubic);
  EXPECT_FALSE(fails.ok()) << format_physics_report(fails);
  TrialsOptions trials;
  trials.trials = 20;
  trials.seed = 7;
  trials.threads = 2;
  trials.ranges = parse_perturbation_ranges("friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  const TrialsReport a = run_physics_trials(*plan_, quintic, trials);
  const TrialsReport b = run_physics_trials(*plan_, cubic, trials);
  EXPECT_GE(a.passed, 19);
  EXPECT_LE(b.passed, 10);
}

}  // namespace
}  // namespace regrasp::planner
