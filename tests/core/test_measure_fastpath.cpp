// The fixed-size fast paths of evaluate_dynamics / evaluate_measure (planar 2-3 contacts, spatial
// 3-4) against the general bounded-size path: every workspace output agrees to round-off, and the
// status codes agree on singular and degenerate configurations.
#include "core/measure.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

namespace regrasp {
namespace {

template <class A, class B>
double max_rel_diff(const A& a, const B& b) {
  const Eigen::MatrixXd x = a, y = b;
  if (x.rows() != y.rows() || x.cols() != y.cols()) return 1e300;
  if (x.size() == 0) return 0.0;
  return (x - y).cwiseAbs().maxCoeff() / std::max(1.0, y.cwiseAbs().maxCoeff());
}

void expect_same_dynamics(const Workspace& f, const Workspace& g) {
  constexpr double tol = 1e-12;
  EXPECT_LT(max_rel_diff(f.WOt, g.WOt), tol);
  EXPECT_LT(max_rel_diff(f.J, g.J), tol);
  EXPECT_LT(max_rel_diff(f.M_H, g.M_H), tol);
  EXPECT_LT(max_rel_diff(f.M_O, g.M_O), tol);
  EXPECT_LT(max_rel_diff(f.g_O, g.g_O), tol);
  EXPECT_LT(max_rel_diff(f.W_pinv, g.W_pinv), tol);
  EXPECT_LT(max_rel_diff(f.E, g.E), tol);  // same Householder QR: the same basis, not just the same span
  EXPECT_LT(max_rel_diff(f.M_sys, g.M_sys), tol);
  EXPECT_LT(max_rel_diff(f.g_sys, g.g_sys), tol);
  EXPECT_LT(max_rel_diff(f.M_sys_inv, g.M_sys_inv), 1e-10);
  EXPECT_LT(max_rel_diff(f.Lambda_O, g.Lambda_O), 1e-10);
  EXPECT_LT(max_rel_diff(f.G, g.G), 1e-10);
  EXPECT_LT(max_rel_diff(f.f_O, g.f_O), tol);
  EXPECT_LT(max_rel_diff(f.dtheta_dx, g.dtheta_dx), tol);
}

struct Case {
  Scene scene;
  Grasp grasp;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  const Scene peg = test::peg_in_hole_scene();
  out.push_back({peg, test::peg_in_hole_grasp(1.5, 0.5)});
  Case tilted{peg, test::peg_in_hole_grasp(1.4, 0.2)};
  tilted.grasp.pose = Pose::planar(0.05, tilted.grasp.pose.position.y(), 0.1);
  out.push_back(tilted);
  // Planar, three contacts.
  Scene three = peg;
  Finger f = peg.fingers[0];
  f.name = "bottom";
  f.base = Vec2(0.0, -0.8);
  f.elbow = 1;
  make_planar_chain(f);
  three.fingers.push_back(f);
  Case t{three, test::peg_in_hole_grasp(1.5, 0.2)};
  t.grasp.contacts.push_back(Contact{2, Vec3(0.1, -1.0, 0.0)});
  out.push_back(t);
  // Spatial example, and the same box tilted.
  const io::GraspFile nda = test::spatial_example();
  out.push_back({nda.scene, nda.grasp});
  Case sp{nda.scene, nda.grasp};
  Eigen::VectorXd dx(6);
  dx << 0.02, -0.01, 0.03, 0.05, -0.04, 0.08;
  sp.grasp.pose = sp.grasp.pose.perturbed(dx, 3);
  out.push_back(sp);
  return out;
}

TEST(MeasureFastPath, DynamicsMatchGeneralPath) {
  for (const Case& c : cases()) {
    Workspace fast, general;
    ASSERT_TRUE(evaluate_dynamics(c.scene, c.grasp, fast).ok());
    ASSERT_TRUE(evaluate_dynamics_general(c.scene, c.grasp, general).ok());
    SCOPED_TRACE("dimension " + std::to_string(c.scene.dimension) + ", contacts " + std::to_string(fast.k));
    expect_same_dynamics(fast, general);
  }
}

TEST(MeasureFastPath, MeasureMatchesGeneralPath) {
  for (const Case& c : cases()) {
    MeasureWorkspace fast, general;
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, c.scene.weights, fast).ok());
    ASSERT_TRUE(evaluate_measure_general(c.scene, c.grasp, c.scene.weights, general).ok());
    const int n = fast.sys.n;
    // sigma_min is accurate to about eps sigma_max (measure.hpp), so mu_T to eps / mu_T relative.
    EXPECT_NEAR(fast.mu_T, general.mu_T, 1e-10 * general.mu_T + 1e-14);
    for (int i = 0; i < n; ++i) EXPECT_NEAR(fast.sigma[i], general.sigma[i], 1e-11 * general.sigma[0]);
    for (int i = 0; i < n; ++i)
      if (i == 0 || i == n - 1)  // well-separated extreme singular values: directions agree
        EXPECT_LT((fast.U.col(i) - general.U.col(i)).norm(), 1e-6) << i;
  }
}

TEST(MeasureFastPath, StatusCodesMatchGeneralPath) {
  const Scene s = test::peg_in_hole_scene();
  Scene massless = s;
  massless.object.mass = massless.object.inertia_planar = 0.0;
  for (Finger& f : massless.fingers) {
    for (auto& l : f.planar_links) l.mass = l.inertia = 0.0;
    make_planar_chain(f);
  }
  io::GraspFile two = test::spatial_example();
  two.grasp.contacts.pop_back();
  const std::vector<Case> bad = {{s, test::peg_in_hole_grasp(2.0, 0.5)},
                                 {s, test::peg_in_hole_grasp(2.05, 0.5)},
                                 {massless, test::peg_in_hole_grasp(1.5, 0.5)},
                                 {two.scene, two.grasp}};
  for (const Case& c : bad) {
    Workspace fast, general;
    const EvalStatus a = evaluate_dynamics(c.scene, c.grasp, fast);
    const EvalStatus b = evaluate_dynamics_general(c.scene, c.grasp, general);
    EXPECT_FALSE(a.ok());
    EXPECT_EQ(a.code, b.code);
    EXPECT_EQ(a.contact, b.contact);
  }
}

}  // namespace
}  // namespace regrasp
