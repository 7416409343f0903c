// Finger kinematics and dynamics terms (kinematics.hpp) against central finite differences.
// Step h = 1e-5: truncation error ~ h^2 * |third derivative| ~ 1e-10, round-off ~ eps / h ~ 1e-11,
// so a tolerance of 1e-7 (relative to the quantity's scale) has three orders of headroom.
#include "core/kinematics.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

namespace regrasp {
namespace {

constexpr double kH = 1e-5;
constexpr double kTol = 1e-7;

std::vector<Finger> test_fingers() {
  std::vector<Finger> out = test::peg_in_hole_scene().fingers;
  Finger rotated = out[0];
  rotated.base_angle = 0.7;
  rotated.planar_links[0] = PlanarLink{0.8, 1.3, 0.2, 0.3};
  make_planar_chain(rotated);
  out.push_back(rotated);
  for (const Finger& f : test::spatial_example().scene.fingers) out.push_back(f);
  return out;
}

FingerVec random_q(std::mt19937& gen, int dofs) {
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  FingerVec q = FingerVec::Zero();
  for (int i = 0; i < dofs; ++i) q[i] = u(gen);
  return q;
}

double potential(const Finger& f, const FingerVec& q, const Vec3& g) {
  FingerKinematics fk;
  forward_kinematics(f, q, fk);
  double V = 0.0;
  for (int L = 0; L < f.dofs(); ++L) V -= f.links[static_cast<std::size_t>(L)].mass * g.dot(fk.link_com[static_cast<std::size_t>(L)]);
  return V;
}

TEST(Kinematics, JacobianMatchesFiniteDifferences) {
  auto gen = test::rng();
  for (const Finger& f : test_fingers())
    for (int trial = 0; trial < 20; ++trial) {
      const FingerVec q = random_q(gen, f.dofs());
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      for (int i = 0; i < f.dofs(); ++i) {
        FingerVec dq = FingerVec::Zero();
        dq[i] = kH;
        const Vec3 fd = (fingertip(f, q + dq) - fingertip(f, q - dq)) / (2 * kH);
        EXPECT_LT((fd - fk.J.col(i)).norm(), kTol * std::max(1.0, fd.norm())) << f.name << " joint " << i;
      }
    }
}

TEST(Kinematics, PlanarFingerFollowsModelConventions) {
  // MODEL.md: q1 is link 1's angle from the base x axis (world angle beta + q1), q2 relative.
  Finger f = test_fingers()[2];  // base angle 0.7, l1 = 0.8
  const FingerVec q(0.3, -0.4, 0.0);
  const double a1 = 0.7 + 0.3, a2 = a1 - 0.4;
  const Vec2 expected = f.base + 0.8 * Vec2(std::cos(a1), std::sin(a1)) + 1.0 * Vec2(std::cos(a2), std::sin(a2));
  EXPECT_LT((fingertip(f, q).head<2>() - expected).norm(), 1e-14);
}

TEST(Kinematics, GravityTorqueIsGradientOfPotential) {
  auto gen = test::rng();
  const Vec3 g(0.3, -9.81, -1.2);
  for (const Finger& f : test_fingers())
    for (int trial = 0; trial < 10; ++trial) {
      const FingerVec q = random_q(gen, f.dofs());
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      const FingerVec gH = finger_gravity(f, fk, f.dofs() == 2 ? Vec3(g.x(), g.y(), 0) : g);
      for (int i = 0; i < f.dofs(); ++i) {
        FingerVec dq = FingerVec::Zero();
        dq[i] = kH;
        const Vec3 gg = f.dofs() == 2 ? Vec3(g.x(), g.y(), 0) : g;
        const double fd = (potential(f, q + dq, gg) - potential(f, q - dq, gg)) / (2 * kH);
        EXPECT_NEAR(gH[i], fd, kTol * 10.0) << f.name;
      }
    }
}

TEST(Kinematics, StiffnessIsDerivativeOfGravityPlusContactTorque) {
  // K(f) = d/dq [g_H(q) + J(q)^T f] with f fixed.
  auto gen = test::rng();
  const Vec3 gravity(0.0, -9.81, 0.0);
  for (const Finger& f : test_fingers())
    for (int trial = 0; trial < 10; ++trial) {
      const FingerVec q = random_q(gen, f.dofs());
      const Vec3 force = f.dofs() == 2 ? Vec3(3.0, -2.0, 0.0) : Vec3(3.0, -2.0, 5.0);
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      const FingerMat K = finger_stiffness(f, fk, gravity, force);
      auto torque = [&](const FingerVec& qq) {
        FingerKinematics k2;
        forward_kinematics(f, qq, k2);
        return FingerVec(finger_gravity(f, k2, gravity) + k2.J.transpose() * force);
      };
      for (int i = 0; i < f.dofs(); ++i) {
        FingerVec dq = FingerVec::Zero();
        dq[i] = kH;
        const FingerVec fd = (torque(q + dq) - torque(q - dq)) / (2 * kH);
        EXPECT_LT((fd - K.col(i)).head(f.dofs()).norm(), kTol * std::max(1.0, fd.norm()) * 10) << f.name;
      }
      EXPECT_LT((K - K.transpose()).norm(), 1e-12);
    }
}

TEST(Kinematics, InertiaIsSymmetricPositiveDefinite) {
  auto gen = test::rng();
  for (const Finger& f : test_fingers()) {
    const FingerVec q = random_q(gen, f.dofs());
    FingerKinematics fk;
    forward_kinematics(f, q, fk);
    const FingerMat M = finger_inertia(f, fk);
    const int d = f.dofs();
    EXPECT_LT((M - M.transpose()).norm(), 1e-12);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M.topLeftCorner(d, d));
    EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  }
}

TEST(Kinematics, PlanarInertiaMatchesClosedForm2R) {
  // Textbook 2R arm: M11 = I1 + I2 + m1 c1^2 + m2 (l1^2 + c2^2 + 2 l1 c2 cos q2), ...
  Finger f = test::peg_in_hole_scene().fingers[0];
  const FingerVec q(0.4, 1.1, 0.0);
  FingerKinematics fk;
  forward_kinematics(f, q, fk);
  const FingerMat M = finger_inertia(f, fk);
  const double l1 = 1, c1 = 0.5, c2 = 0.5, m1 = 1, m2 = 1, I1 = 1, I2 = 1, cq = std::cos(1.1);
  EXPECT_NEAR(M(0, 0), I1 + I2 + m1 * c1 * c1 + m2 * (l1 * l1 + c2 * c2 + 2 * l1 * c2 * cq), 1e-12);
  EXPECT_NEAR(M(0, 1), I2 + m2 * (c2 * c2 + l1 * c2 * cq), 1e-12);
  EXPECT_NEAR(M(1, 1), I2 + m2 * c2 * c2, 1e-12);
}

TEST(Kinematics, CoriolisMatchesLagrangian) {
  // h = Mdot qd - 1/2 d(qd^T M qd)/dq, with Mdot and the gradient by central differences.
  auto gen = test::rng();
  for (const Finger& f : test_fingers())
    for (int trial = 0; trial < 5; ++trial) {
      const int d = f.dofs();
      const FingerVec q = random_q(gen, d), qd = random_q(gen, d);
      auto M = [&](const FingerVec& qq) {
        FingerKinematics k2;
        forward_kinematics(f, qq, k2);
        return FingerMat(finger_inertia(f, k2));
      };
      const FingerMat Mdot = (M(q + kH * qd) - M(q - kH * qd)) / (2 * kH);
      FingerVec grad = FingerVec::Zero();
      for (int i = 0; i < d; ++i) {
        FingerVec dq = FingerVec::Zero();
        dq[i] = kH;
        grad[i] = (qd.dot(M(q + dq) * qd) - qd.dot(M(q - dq) * qd)) / (2 * kH);
      }
      const FingerVec expected = Mdot * qd - 0.5 * grad;
      const FingerVec h = finger_coriolis(f, q, qd);
      EXPECT_LT((h - expected).head(d).norm(), 1e-6 * std::max(1.0, expected.norm())) << f.name;
    }
}

TEST(Kinematics, BiasAccelerationIsJdotQd) {
  auto gen = test::rng();
  for (const Finger& f : test_fingers()) {
    const FingerVec q = random_q(gen, f.dofs()), qd = random_q(gen, f.dofs());
    auto J = [&](const FingerVec& qq) {
      FingerKinematics k2;
      forward_kinematics(f, qq, k2);
      return FingerMat(k2.J);
    };
    const Vec3 fd = (J(q + kH * qd) - J(q - kH * qd)) / (2 * kH) * qd;
    EXPECT_LT((fingertip_bias_acceleration(f, q, qd) - fd).norm(), 1e-6 * std::max(1.0, fd.norm()));
  }
}

TEST(Kinematics, InverseKinematicsRoundTrip) {
  auto gen = test::rng();
  for (const Finger& f : test_fingers())
    for (int trial = 0; trial < 20; ++trial) {
      FingerVec q = random_q(gen, f.dofs());
      if (f.dofs() == 2) q[1] = f.elbow * std::abs(q[1]) + f.elbow * 0.05;  // on the elbow branch
      const Vec3 target = fingertip(f, q);
      FingerVec sol = f.dofs() == 3 ? FingerVec(q + FingerVec::Constant(0.05)) : FingerVec::Zero();
      ASSERT_EQ(inverse_kinematics(f, f.dofs(), target, sol, /*warm=*/f.dofs() == 3), IkStatus::Ok) << f.name;
      EXPECT_LT((fingertip(f, sol) - target).norm(), 1e-10);
      if (f.dofs() == 2) EXPECT_GT(sol[1] * f.elbow, 0.0);
    }
}

TEST(Kinematics, InverseKinematicsReportsUnreachable) {
  for (const Finger& f : test_fingers()) {
    FingerVec q = FingerVec::Zero();
    const Vec3 far = f.base_position + Vec3(10.0, 10.0, f.dofs() == 3 ? 10.0 : 0.0);
    EXPECT_EQ(inverse_kinematics(f, f.dofs(), far, q), IkStatus::Unreachable) << f.name;
  }
}

}  // namespace
}  // namespace regrasp
