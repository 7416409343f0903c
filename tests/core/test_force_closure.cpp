// Force closure and the Ferrari-Canny epsilon (core/contact.hpp, core/force_closure.cpp; MODEL.md
// "Feasibility", paper section IV-B): epsilons computed by hand, negative cases and degenerate
// hulls.
#include "core/contact.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <cmath>

namespace regrasp {
namespace {

TEST(ForceClosure, AntipodalPlanarEpsilonByHand) {
  // Contacts (-0.5, 0) and (0.5, 0), normals +x and -x, rho = 0.5. Edge wrenches
  // (f_x, f_y, torque / rho): (1, mu, -mu), (1, -mu, mu), (-1, mu, mu), (-1, -mu, -mu), a
  // tetrahedron whose symmetry group is transitive on its faces; the face through the first
  // three is x + y/mu + z/mu = 1, at distance 1 / sqrt(1 + 2/mu^2) = mu / sqrt(mu^2 + 2).
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.5, 0.5, 0, 0;
  normals << 1, -1, 0, 0;
  for (double mu : {0.2, 0.5, 1.0}) {
    ForceClosureOptions o;
    o.mu = mu;
    o.characteristic_length = 0.5;
    const ForceClosureResult r = force_closure(a, normals, o);
    EXPECT_TRUE(r.force_closure()) << mu;
    EXPECT_NEAR(r.epsilon, mu / std::sqrt(mu * mu + 2.0), 1e-12) << mu;
    EXPECT_EQ(r.wrenches, 4);
    EXPECT_EQ(r.facets, 4);
  }
}

TEST(ForceClosure, PlanarNegativeCases) {
  ForceClosureOptions o;
  o.mu = 0.5;
  o.characteristic_length = 0.7;
  // Two contacts on the same (top) face.
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.3, 0.3, 0.5, 0.5;
  normals << 0, 0, -1, -1;
  EXPECT_FALSE(force_closure(a, normals, o).force_closure());
  // mu = 0: antipodal but frictionless.
  a << -0.5, 0.5, 0, 0;
  normals << 1, -1, 0, 0;
  o.mu = 0.0;
  const ForceClosureResult r0 = force_closure(a, normals, o);
  EXPECT_FALSE(r0.force_closure());
  EXPECT_LE(r0.epsilon, 0.0);
}

TEST(ForceClosure, TwoContactsNeedTheSegmentInsideBothCones) {
  // Side contacts at different heights: the segment makes atan(0.3) = 16.7 deg with the normals.
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.5, 0.5, 0.0, 0.3;
  normals << 1, -1, 0, 0;
  ForceClosureOptions o;
  o.characteristic_length = 0.6;
  o.mu = std::tan(0.9 * std::atan(0.3));  // cone half-angle below 16.7 deg
  const ForceClosureResult no = force_closure(a, normals, o);
  EXPECT_FALSE(no.force_closure());
  EXPECT_LT(no.epsilon, 0.0);
  o.mu = std::tan(1.1 * std::atan(0.3));
  EXPECT_TRUE(force_closure(a, normals, o).force_closure());
}

TEST(ForceClosure, SpatialCases) {
  ForceClosureOptions o;
  o.mu = 0.5;
  o.characteristic_length = 0.5;
  // Two antipodal point contacts on a sphere cannot resist torque about their axis.
  Eigen::MatrixXd a2(3, 2), n2(3, 2);
  a2 << -0.5, 0.5, 0, 0, 0, 0;
  n2 << 1, -1, 0, 0, 0, 0;
  EXPECT_FALSE(force_closure(a2, n2, o).force_closure());
  // Three contacts at 120 deg on the equator with friction: force closure.
  Eigen::MatrixXd a3(3, 3), n3(3, 3);
  for (int k = 0; k < 3; ++k) {
    const double az = 2.0 * 3.14159265358979323846 * k / 3.0;
    a3.col(k) = 0.5 * Vec3(std::cos(az), std::sin(az), 0.0);
    n3.col(k) = -a3.col(k) / 0.5;
  }
  const ForceClosureResult r3 = force_closure(a3, n3, o);
  EXPECT_TRUE(r3.force_closure());
  EXPECT_GT(r3.epsilon, 0.0);
  // More cone edges approximate the cone from inside: epsilon grows towards the cone's value.
  o.cone_edges = 32;
  EXPECT_GE(force_closure(a3, n3, o).epsilon, r3.epsilon - 1e-12);
  o.mu = 0.0;
  EXPECT_FALSE(force_closure(a3, n3, o).force_closure());
}

TEST(ForceClosure, HullEpsilonKnownValuesAndDegenerateQuietly) {
  Eigen::MatrixXd cube(3, 8);
  for (int i = 0; i < 8; ++i) cube.col(i) << (i & 1 ? 1 : -1), (i & 2 ? 1 : -1), (i & 4 ? 1 : -1);
  const ForceClosureResult in = hull_epsilon(cube);
  EXPECT_EQ(in.code, ClosureCode::Closure);
  EXPECT_NEAR(in.epsilon, 1.0, 1e-12);
  Eigen::MatrixXd shifted = cube;
  shifted.row(0).array() += 2.0;  // [1, 3] x [-1, 1]^2: origin outside, 1 from the x = 1 face
  const ForceClosureResult out = hull_epsilon(shifted);
  EXPECT_EQ(out.code, ClosureCode::NotClosure);
  EXPECT_NEAR(out.epsilon, -1.0, 1e-12);
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  Eigen::MatrixXd flat = cube;
  flat.row(2).setZero();  // a square in 3-D: QH6154-type flat hull
  const ForceClosureResult f = hull_epsilon(flat);
  const ForceClosureResult few = hull_epsilon(cube.leftCols(3));
  const std::string so = testing::internal::GetCapturedStdout();
  const std::string se = testing::internal::GetCapturedStderr();
  EXPECT_EQ(f.code, ClosureCode::Degenerate);
  EXPECT_EQ(few.code, ClosureCode::Degenerate);
  EXPECT_EQ(f.epsilon, 0.0);
  EXPECT_TRUE(so.empty()) << so;
  EXPECT_TRUE(se.empty()) << se;
}

}  // namespace
}  // namespace regrasp
