// The measure (eq. 10-19) and the system matrices (eq. 1-9): the MODEL.md reference value,
// G against central differences, an independent solve of the constrained dynamics, and the
// invariance properties of mu_T.
#include "core/measure.hpp"
#include "fixtures.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <algorithm>

namespace regrasp {
namespace {

TEST(Measure, ModelReferenceValue) {
  // MODEL.md: y_t = 1.5, y_c = 0.5 -> mu_T = 0.0975538, sigma(N_T) = 121.164, 13.5275, 11.8200.
  const Scene s = test::peg_in_hole_scene();
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(s, test::peg_in_hole_grasp(1.5, 0.5), s.weights, ws).ok());
  EXPECT_NEAR(ws.mu_T, 0.0975538, 1e-6);
  EXPECT_NEAR(ws.sigma[0], 121.164, 1e-3);
  EXPECT_NEAR(ws.sigma[1], 13.5275, 1e-4);
  EXPECT_NEAR(ws.sigma[2], 11.8200, 1e-4);
}

TEST(Measure, ReferenceFileGivesTheSameValue) {
  const io::GraspFile g = io::read_grasp_file(test::source_path("tasks/peg_in_hole_grasp.json"));
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(g.scene, g.grasp, g.scene.weights, ws).ok());
  EXPECT_NEAR(ws.mu_T, 0.0975538, 1e-6);
}

// --- G = d g_sys / d x_O by central differences through IK (MODEL.md) -------------------------

struct Case {
  Scene scene;
  Grasp grasp;
};

Scene three_finger_planar() {
  Scene s = test::peg_in_hole_scene();
  Finger f = s.fingers[0];
  f.name = "bottom";
  f.base = Vec2(0.0, -0.8);
  f.elbow = 1;
  make_planar_chain(f);
  s.fingers.push_back(f);
  return s;
}

std::vector<Case> random_cases(int count) {
  auto gen = test::rng();
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Case> out;
  const Scene peg = test::peg_in_hole_scene();
  const Scene three = three_finger_planar();
  const io::GraspFile nda = test::spatial_example();
  for (int i = 0; i < count; ++i) {
    // Planar pinch with unequal contact heights, object shifted and tilted.
    Case c{peg, test::peg_in_hole_grasp(1.3 + 0.3 * u(gen), 0.4 * u(gen))};
    c.grasp.contacts[1].p_OC.y() = 0.4 * u(gen);
    c.grasp.pose = Pose::planar(0.1 * u(gen), c.grasp.pose.position.y(), 0.2 * u(gen));
    out.push_back(c);
    // Planar three-contact grasp (null W of dimension 3).
    Case t{three, test::peg_in_hole_grasp(1.4 + 0.2 * u(gen), 0.3 * u(gen))};
    t.grasp.contacts.push_back(Contact{2, Vec3(0.3 * u(gen), -1.0, 0.0)});
    t.grasp.pose = Pose::planar(0.05 * u(gen), t.grasp.pose.position.y(), 0.1 * u(gen));
    out.push_back(t);
    // Spatial: the example with its contacts moved on their faces and the box tilted.
    Case sp{nda.scene, nda.grasp};
    for (auto& ct : sp.grasp.contacts) ct.p_OC.tail<2>() += Eigen::Vector2d(0.08 * u(gen), 0.08 * u(gen));
    Eigen::VectorXd dx(6);
    dx << 0.05 * u(gen), 0.05 * u(gen), 0.05 * u(gen), 0.1 * u(gen), 0.1 * u(gen), 0.1 * u(gen);
    sp.grasp.pose = sp.grasp.pose.perturbed(dx, 3);
    out.push_back(sp);
  }
  return out;
}

TEST(Measure, GMatchesCentralDifferences) {
  // Step 1e-6 on x_O (rotations through R <- exp([dphi]x) R): truncation ~ h^2 |g'''| ~ 1e-11,
  // round-off ~ eps |g| / h ~ 1e-9 |g|; tolerance 1e-7 relative to the largest entry of G.
  constexpr double h = 1e-6;
  int checked = 0;
  for (const Case& c : random_cases(8)) {
    Workspace ws;
    if (!evaluate_dynamics(c.scene, c.grasp, ws).ok()) continue;
    const int n = ws.n;
    Eigen::MatrixXd G_fd(ws.nj, n);
    bool ok = true;
    for (int j = 0; j < n && ok; ++j) {
      Eigen::VectorXd dx = Eigen::VectorXd::Zero(n);
      dx[j] = h;
      Grasp plus = c.grasp, minus = c.grasp;
      plus.pose = c.grasp.pose.perturbed(dx, c.scene.dimension);
      minus.pose = c.grasp.pose.perturbed(-dx, c.scene.dimension);
      Workspace wp, wm;
      VecJ gp, gm;
      ok = system_gravity(c.scene, plus, wp, gp).ok() && system_gravity(c.scene, minus, wm, gm).ok();
      if (ok) G_fd.col(j) = (gp - gm) / (2 * h);
    }
    if (!ok) continue;
    const double scale = std::max(1.0, Eigen::MatrixXd(ws.G).cwiseAbs().maxCoeff());
    EXPECT_LT((G_fd - Eigen::MatrixXd(ws.G)).cwiseAbs().maxCoeff() / scale, 1e-7)
        << "dimension " << c.scene.dimension << " contacts " << ws.k << "\nG =\n" << ws.G << "\nFD =\n" << G_fd;
    ++checked;
  }
  EXPECT_GE(checked, 20);  // of 24 random cases; the rest may be unreachable draws
}

TEST(Measure, LambdaOMatchesConstrainedDynamicsSolve) {
  // Independent route to eq. (8): solve finger dynamics (2), object dynamics (3) and the
  // acceleration constraint (5) at rest together for theta'', x_O'' and f_C, then compare
  // x_O'' with Lambda_O (tau - g_sys).
  auto gen = test::rng();
  std::normal_distribution<double> nd;
  for (const Case& c : random_cases(3)) {
    Workspace ws;
    ASSERT_TRUE(evaluate_dynamics(c.scene, c.grasp, ws).ok());
    const int n = ws.n, nj = ws.nj;
    Eigen::VectorXd tau(nj);
    for (int i = 0; i < nj; ++i) tau[i] = 10.0 * nd(gen);
    Eigen::VectorXd gH(nj);
    for (int i = 0; i < ws.k; ++i) {
      const Finger& f = c.scene.fingers[static_cast<std::size_t>(c.grasp.contacts[static_cast<std::size_t>(i)].finger)];
      gH.segment(ws.c * i, ws.c) = finger_gravity(f, ws.fk[static_cast<std::size_t>(i)], c.scene.gravity).head(ws.c);
    }
    const Eigen::MatrixXd J = ws.J, WOt = ws.WOt, MH = ws.M_H, MO = ws.M_O;
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * nj + n, 2 * nj + n);
    Eigen::VectorXd b = Eigen::VectorXd::Zero(2 * nj + n);
    // unknowns [theta'' (nj), x'' (n), f_C (nj)]
    A.block(0, 0, nj, nj) = MH;
    A.block(0, nj + n, nj, nj) = J.transpose();
    b.head(nj) = tau - gH;
    A.block(nj, nj, n, n) = MO;
    A.block(nj, nj + n, n, nj) = -WOt.transpose();
    b.segment(nj, n) = -Eigen::VectorXd(ws.g_O);
    A.block(nj + n, 0, nj, nj) = J;
    A.block(nj + n, nj, nj, n) = -WOt;
    // For a non-redundant hand tau fixes theta'', x_O'' and f_C (internal force included): the
    // system is square and regular.
    const Eigen::VectorXd sol = A.fullPivLu().solve(b);
    const Eigen::VectorXd xdd = sol.segment(nj, n);
    const Eigen::VectorXd expected = Eigen::MatrixXd(ws.Lambda_O) * (tau - Eigen::VectorXd(ws.g_sys));
    EXPECT_LT((xdd - expected).norm(), 1e-8 * std::max(1.0, expected.norm()));
  }
}

TEST(Measure, ExplicitNMatchesWorkspaceSingularValues) {
  for (const Case& c : random_cases(2)) {
    MeasureWorkspace ws;
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 1.0, 5.0);
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, ws).ok());
    const Eigen::MatrixXd NT = w.asDiagonal() * output_controllability(c.scene, c.grasp.pose, ws.sys);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(NT);
    for (int i = 0; i < ws.sys.n; ++i)
      EXPECT_NEAR(ws.sigma[i], svd.singularValues()[i], 1e-10 * svd.singularValues()[0]);
  }
}

TEST(Measure, ExplicitNMatchesMatrixPowersOfA) {
  // eq. (13) literally: N = C [B, AB, ..., A^(2n-1) B] with the 2n x 2n state matrices.
  const Scene s = test::peg_in_hole_scene();
  MeasureWorkspace ws;
  const Grasp g = test::peg_in_hole_grasp(1.5, 0.5);
  ASSERT_TRUE(evaluate_measure(s, g, s.weights, ws).ok());
  const int n = 3, nj = 4;
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2 * n, 2 * n), B = Eigen::MatrixXd::Zero(2 * n, nj),
                  C = Eigen::MatrixXd::Zero(n, 2 * n);
  A.topRightCorner(n, n).setIdentity();
  A.bottomLeftCorner(n, n) = -Eigen::MatrixXd(ws.sys.Lambda_O) * Eigen::MatrixXd(ws.sys.G);
  B.bottomRows(n) = ws.sys.Lambda_O;
  C.leftCols(n) = ws.S;
  Eigen::MatrixXd N(n, 2 * n * nj), Ak = Eigen::MatrixXd::Identity(2 * n, 2 * n);
  for (int k = 0; k < 2 * n; ++k) {
    N.middleCols(k * nj, nj) = C * Ak * B;
    Ak = A * Ak;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(s.weights.asDiagonal() * N);
  EXPECT_NEAR(svd.singularValues()[n - 1] / svd.singularValues()[0], ws.mu_T, 1e-12);
}

// --- Properties --------------------------------------------------------------------------------

TEST(Measure, MuIsInUnitIntervalAndScaleInvariant) {
  for (const Case& c : random_cases(4)) {
    MeasureWorkspace a, b;
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 1.0, 20.0);
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, a).ok());
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, 7.5 * w, b).ok());
    EXPECT_GT(a.mu_T, 0.0);
    EXPECT_LE(a.mu_T, 1.0);
    EXPECT_NEAR(a.mu_T, b.mu_T, 1e-12 * std::max(1.0, a.mu_T) + 1e-14);
    EXPECT_NEAR(b.sigma[0], 7.5 * a.sigma[0], 1e-9 * b.sigma[0]);
  }
}

TEST(Measure, RotatingThePlanarSceneKeepsSingularValues) {
  // Bases, base angles, gravity and object pose rotated by one angle; isotropic weights.
  const Scene s = test::peg_in_hole_scene();
  const Grasp g = test::peg_in_hole_grasp(1.6, 0.3);
  const Eigen::VectorXd w = Eigen::Vector3d::Constant(3.0);
  MeasureWorkspace ref;
  ASSERT_TRUE(evaluate_measure(s, g, w, ref).ok());
  for (double angle : {0.3, -1.2, 2.5}) {
    const Eigen::Rotation2Dd R(angle);
    Scene r = s;
    for (Finger& f : r.fingers) {
      f.base = R * f.base;
      f.base_angle += angle;
      make_planar_chain(f);
    }
    r.gravity.head<2>() = R * s.gravity.head<2>();
    Grasp rg = g;
    const Vec2 p = R * g.pose.position.head<2>();
    rg.pose = Pose::planar(p.x(), p.y(), g.pose.phi + angle);
    MeasureWorkspace ws;
    ASSERT_TRUE(evaluate_measure(r, rg, w, ws).ok());
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(ws.sigma[i], ref.sigma[i], 1e-9 * ref.sigma[0]) << angle;
  }
}

TEST(Measure, ContactOrderDoesNotMatter) {
  for (const Case& c : random_cases(3)) {
    MeasureWorkspace a;
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 2.0, 9.0);
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, a).ok());
    Grasp reversed = c.grasp;
    std::reverse(reversed.contacts.begin(), reversed.contacts.end());
    MeasureWorkspace b;
    ASSERT_TRUE(evaluate_measure(c.scene, reversed, w, b).ok());
    EXPECT_NEAR(a.mu_T, b.mu_T, 1e-9 * a.mu_T);
    for (int i = 0; i < a.sys.n; ++i) EXPECT_NEAR(a.sigma[i], b.sigma[i], 1e-9 * a.sigma[0]);
  }
}

TEST(Measure, DirectionsAreUnitSingularVectors) {
  const Scene s = test::peg_in_hole_scene();
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(s, test::peg_in_hole_grasp(1.5, 0.5), s.weights, ws).ok());
  const MeasureResult r = result_of(ws);
  const Eigen::MatrixXd NT = s.weights.asDiagonal() * output_controllability(s, test::peg_in_hole_grasp(1.5, 0.5).pose, ws.sys);
  // u_min^T N_T has norm sigma_min, u_max^T N_T has norm sigma_max.
  EXPECT_NEAR((r.most_accurate.transpose() * NT).norm(), r.singular_values[2], 1e-9 * r.singular_values[0]);
  EXPECT_NEAR((r.least_accurate.transpose() * NT).norm(), r.singular_values[0], 1e-9 * r.singular_values[0]);
  EXPECT_NEAR(r.most_accurate.norm(), 1.0, 1e-12);
}

// --- Singular and degenerate configurations are reported ---------------------------------------

TEST(MeasureErrors, StretchedFingerIsSingular) {
  const Scene s = test::peg_in_hole_scene();
  MeasureWorkspace ws;
  const EvalStatus st = evaluate_measure(s, test::peg_in_hole_grasp(2.0, 0.5), s.weights, ws);
  EXPECT_EQ(st.code, EvalCode::SingularJacobian);
  EXPECT_NE(st.message().find("singular"), std::string::npos);
}

TEST(MeasureErrors, OutOfReachIsUnreachable) {
  const Scene s = test::peg_in_hole_scene();
  MeasureWorkspace ws;
  const EvalStatus st = evaluate_measure(s, test::peg_in_hole_grasp(2.05, 0.5), s.weights, ws);
  EXPECT_EQ(st.code, EvalCode::Unreachable);
  EXPECT_EQ(st.contact, 0);
  EXPECT_NE(st.message().find("unreachable"), std::string::npos);
}

TEST(MeasureErrors, TwoContactsOnASpatialObjectAreDegenerate) {
  io::GraspFile g = test::spatial_example();
  g.grasp.contacts.pop_back();
  MeasureWorkspace ws;
  const EvalStatus st = evaluate_measure(g.scene, g.grasp, g.scene.weights, ws);
  EXPECT_EQ(st.code, EvalCode::DegenerateGrasp);
  EXPECT_NE(st.message().find("rank deficient"), std::string::npos);
}

TEST(MeasureErrors, OneContactOnAPlanarObjectIsDegenerate) {
  const Scene s = test::peg_in_hole_scene();
  Grasp g = test::peg_in_hole_grasp(1.5, 0.5);
  g.contacts.pop_back();
  MeasureWorkspace ws;
  EXPECT_EQ(evaluate_measure(s, g, s.weights, ws).code, EvalCode::DegenerateGrasp);
}

TEST(MeasureErrors, SingularSystemIsReported) {
  // M_sys is singular when the object is massless and inertia-free and the fingers too:
  // then tau = 0 rows appear. Zero every mass and inertia of fingers and object.
  Scene s = test::peg_in_hole_scene();
  s.object.mass = 0.0;
  s.object.inertia_planar = 0.0;
  for (Finger& f : s.fingers) {
    for (auto& l : f.planar_links) l.mass = l.inertia = 0.0;
    make_planar_chain(f);
  }
  MeasureWorkspace ws;
  const EvalStatus st = evaluate_measure(s, test::peg_in_hole_grasp(1.5, 0.5), s.weights, ws);
  EXPECT_EQ(st.code, EvalCode::SingularSystem);
}

}  // namespace
}  // namespace regrasp
