// Grasp stiffness under joint servos (core/stiffness.hpp) against central second differences of
// the closed loop's potential V(x_O), evaluated independently by inverse kinematics of the
// body-fixed contact points:
//   V(x_O) = sum_i [ 1/2 (q_i - q_i0)^T Kp_i (q_i - q_i0) - tau_i0^T q_i + V_i(q_i) ]
// with tau_i0 = g_H,i(q_i0) + J_i^T f_i. The object's own gravity is linear in x_O and drops out.
// Step h = 1e-4 on a potential of scale ~1e3: truncation ~ h^2 |V''''| ~ 1e-5, round-off
// ~ eps |V| / h^2 ~ 1e-5, so 1e-3 relative to |H| leaves two orders of headroom.
#include "core/io/scene_io.hpp"
#include "core/stiffness.hpp"
#include "fixtures.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <random>

namespace regrasp {
namespace {

Task baton() { return io::read_task_file(test::source_path("tests/data/tasks/baton_stiff_servos.json")); }

double finger_potential(const Finger& f, const FingerVec& q, const Vec3& g) {
  FingerKinematics fk;
  forward_kinematics(f, q, fk);
  double V = 0.0;
  for (int L = 0; L < f.dofs(); ++L)
    V -= f.links[static_cast<std::size_t>(L)].mass * g.dot(fk.link_com[static_cast<std::size_t>(L)]);
  return V;
}

struct Loop {
  const Scene* scene;
  std::vector<Contact> contacts;
  std::vector<FingerVec> q0, tau0;
  double w;

  Loop(const Scene& s, const Pose& pose, const std::vector<Contact>& c, const Eigen::VectorXd& f, double w_)
      : scene(&s), contacts(c), w(w_) {
    for (std::size_t i = 0; i < c.size(); ++i) {
      const Finger& fi = s.fingers[static_cast<std::size_t>(c[i].finger)];
      FingerVec q = FingerVec::Zero();
      const Vec3 tip = pose.position + pose.R * c[i].p_OC;
      EXPECT_EQ(inverse_kinematics(fi, 2, tip, q), IkStatus::Ok);
      FingerKinematics fk;
      forward_kinematics(fi, q, fk);
      const Vec3 force(f[2 * i], f[2 * i + 1], 0.0);
      q0.push_back(q);
      tau0.push_back(finger_gravity(fi, fk, s.gravity) + fk.J.transpose() * force);
    }
  }

  double V(const Eigen::Vector3d& x) const {
    const Pose pose = Pose::planar(x[0], x[1], x[2]);
    double v = 0.0;
    for (std::size_t i = 0; i < contacts.size(); ++i) {
      const Finger& fi = scene->fingers[static_cast<std::size_t>(contacts[i].finger)];
      FingerVec q = FingerVec::Zero();
      const Vec3 tip = pose.position + pose.R * contacts[i].p_OC;
      if (inverse_kinematics(fi, 2, tip, q) != IkStatus::Ok) ADD_FAILURE() << "IK failed";
      const FingerVec kp = servo_stiffness(fi, w);
      const FingerVec dq = q - q0[i];
      for (int a = 0; a < 2; ++a) v += 0.5 * kp[a] * dq[a] * dq[a] - tau0[i][a] * q[a];
      v += finger_potential(fi, q, scene->gravity);
    }
    return v;
  }

  Eigen::Matrix3d fd_hessian(const Eigen::Vector3d& x, double h) const {
    Eigen::Matrix3d H;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) {
        const Eigen::Vector3d ea = h * Eigen::Vector3d::Unit(a), eb = h * Eigen::Vector3d::Unit(b);
        H(a, b) = (V(x + ea + eb) - V(x + ea - eb) - V(x - ea + eb) + V(x - ea - eb)) / (4.0 * h * h);
      }
    return H;
  }
};

// H equals the potential's Hessian for random contact forces and servo frequencies, with the
// baton's three grasps of the planned twirl.
TEST(GraspStiffness, MatchesSecondDifferencesOfThePotential) {
  const Task task = baton();
  const Scene& scene = task.scene;
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> uf(-300.0, 300.0), uw(10.0, 120.0);
  const std::vector<std::vector<Contact>> grasps = {
      {{1, Vec3(-0.6, -0.1376, 0)}, {2, Vec3(0.6, 0.1147, 0)}},
      {{0, Vec3(-0.3428, 0.15, 0)}, {1, Vec3(-0.6, -0.1376, 0)}},
      {{0, Vec3(-0.3428, 0.15, 0)}, {1, Vec3(-0.6, -0.0918, 0)}}};
  const std::vector<double> phis = {0.1, 0.9, 2.6};
  for (std::size_t g = 0; g < grasps.size(); ++g)
    for (int trial = 0; trial < 5; ++trial) {
      Eigen::VectorXd f(4);
      for (int i = 0; i < 4; ++i) f[i] = uf(gen);
      const double w = uw(gen);
      const Eigen::Vector3d x(0.0, 1.5, phis[g]);
      const Pose pose = Pose::planar(x[0], x[1], x[2]);
      const GraspStiffness s = grasp_stiffness(scene, pose, grasps[g], f, w);
      ASSERT_TRUE(s.evaluable);
      const Loop loop(scene, pose, grasps[g], f, w);
      const Eigen::Matrix3d fd = loop.fd_hessian(x, 1e-4);
      EXPECT_LT((s.H - fd).norm(), 1e-3 * fd.norm()) << "grasp " << g << " w " << w << "\nH\n" << s.H << "\nfd\n" << fd;
      // With zero force only the servos and the fingers' own gravity remain.
      const GraspStiffness s0 = grasp_stiffness(scene, pose, grasps[g], Eigen::VectorXd::Zero(4), w);
      const Eigen::Matrix3d fd0 = Loop(scene, pose, grasps[g], Eigen::VectorXd::Zero(4), w).fd_hessian(x, 1e-4);
      EXPECT_LT((s0.H - fd0).norm(), 1e-3 * fd0.norm());
      EXPECT_DOUBLE_EQ(s0.squeeze_term, 0.0);
    }
}

// Squeezing along the segment between two contacts on either side of the mass centre lowers the
// rotational stiffness by about the squeeze times the contacts' distance from the centre, and the
// servos' stiffness grows with w^2.
TEST(GraspStiffness, SqueezeSoftensAndServosStiffen) {
  const Task task = baton();
  const Scene& scene = task.scene;
  const std::vector<Contact> c = {{1, Vec3(-0.6, -0.1376, 0)}, {2, Vec3(0.6, 0.1147, 0)}};
  const Pose pose = Pose::planar(0.0, 1.5, 0.1);
  const Eigen::Vector2d a = (pose.R * c[0].p_OC).head<2>(), b = (pose.R * c[1].p_OC).head<2>();
  const Eigen::Vector2d u = (b - a).normalized();
  Eigen::VectorXd f(4);
  const double squeeze = 100.0;
  f << squeeze * u, -squeeze * u;  // each contact pushes towards the other
  const GraspStiffness s = grasp_stiffness(scene, pose, c, f, 20.0);
  ASSERT_TRUE(s.evaluable);
  EXPECT_NEAR(s.squeeze_term, -squeeze * (b - a).norm(), 1e-9 * squeeze);
  const GraspStiffness s40 = grasp_stiffness(scene, pose, c, f, 40.0);
  EXPECT_NEAR(s40.servo_min_eigenvalue, 4.0 * s.servo_min_eigenvalue, 1e-9 * s40.servo_min_eigenvalue);
  EXPECT_GT(s40.ratio, s.ratio);
  EXPECT_LT(s.ratio, 1.0);
}

// A single contact cannot hold the object's rotation: not evaluable. Spatial scenes are not
// modelled.
TEST(GraspStiffness, DegenerateCasesAreNotEvaluable) {
  const Task task = baton();
  const std::vector<Contact> one = {{1, Vec3(-0.6, -0.1376, 0)}};
  EXPECT_FALSE(grasp_stiffness(task.scene, Pose::planar(0, 1.5, 0), one, Eigen::VectorXd::Zero(2), 20.0).evaluable);
  const std::vector<Contact> far = {{1, Vec3(-0.6, -0.1376, 0)}, {2, Vec3(0.6, 0.1147, 0)}};
  EXPECT_FALSE(grasp_stiffness(task.scene, Pose::planar(0, 9.0, 0), far, Eigen::VectorXd::Zero(4), 20.0).evaluable);
  EXPECT_FALSE(grasp_stiffness(task.scene, Pose::planar(0, 1.5, 0), far, Eigen::VectorXd::Zero(4), 0.0).evaluable);
}

}  // namespace
}  // namespace regrasp
