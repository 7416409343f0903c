// The measure (eq. 10-19) and the system matrices (eq. 1-9): the MODEL.md reference value,
// G against central differences, an independent solve of the constrained dynamics, and the
// invariance properties of mu_T; the time-normalised measure's unit invariances.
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


// --- The time-normalised measure ---------------------------------------------------------------

// The same scene and grasp in another unit of length: 1 m becomes c units. Lengths scale by c,
// inertias by c^2, gravity by c; masses stay. T is converted with it: the weights of the
// translations are divided by c, so that T x_O is the same number in both units.
Case in_length_unit(const Case& in, double c, Eigen::VectorXd& weights) {
  Case out = in;
  Scene& s = out.scene;
  for (Finger& f : s.fingers) {
    f.base *= c;
    for (PlanarLink& l : f.planar_links) {
      l.length *= c;
      l.inertia *= c * c;
    }
    if (s.dimension == 2) {
      make_planar_chain(f);
      continue;
    }
    f.base_position *= c;
    for (SpatialJoint& j : f.joints) j.origin *= c;
    for (SpatialLink& l : f.links) {
      l.com *= c;
      l.inertia *= c * c;
    }
    f.tip *= c;
  }
  s.object.inertia_planar *= c * c;
  s.object.inertia *= c * c;
  s.object.shape.size *= c;
  s.gravity *= c;
  s.output_point *= c;
  out.grasp.pose.position *= c;
  for (Contact& ct : out.grasp.contacts) ct.p_OC *= c;
  weights.head(s.dimension == 2 ? 2 : 3) /= c;
  return out;
}

// rho(P) by Gelfand's formula, ||P^k||^(1/k), independently of the eigenvalue solver.
double gelfand_spectral_radius(const Eigen::MatrixXd& P) {
  Eigen::MatrixXd Pk = P;
  double log_scale = 0.0;
  const int k = 4000;
  for (int i = 1; i < k; ++i) {
    Pk = P * Pk;
    const double nrm = Pk.norm();
    Pk /= nrm;
    log_scale += std::log(nrm);
  }
  return std::exp((log_scale + std::log(P.norm())) / k);
}

TEST(MeasureNormalised, MatchesTheExplicitlyScaledN) {
  // Block k of N scaled by tau^(2k), tau = 1 / sqrt(rho(P)), rho checked by Gelfand's formula.
  for (const Case& c : random_cases(2)) {
    MeasureWorkspace ws;
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 1.0, 5.0);
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, ws, false, MeasureScale::TimeNormalised).ok());
    EXPECT_EQ(ws.scale, MeasureScale::TimeNormalised);
    const Eigen::MatrixXd P = -Eigen::MatrixXd(ws.sys.Lambda_O) * Eigen::MatrixXd(ws.sys.G);
    const double rho = gelfand_spectral_radius(P);
    EXPECT_NEAR(ws.tau, 1.0 / std::sqrt(rho), 1e-3 * ws.tau);  // Gelfand converges like 1/k
    const int n = ws.sys.n, nj = ws.sys.nj;
    Eigen::MatrixXd N = output_controllability(c.scene, c.grasp.pose, ws.sys);
    for (int k = 1; k < n; ++k) N.middleCols(k * nj, nj) *= std::pow(ws.tau, 2 * k);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(w.asDiagonal() * N);
    for (int i = 0; i < n; ++i)
      EXPECT_NEAR(ws.sigma[i], svd.singularValues()[i], 1e-10 * svd.singularValues()[0]);
    EXPECT_NEAR(ws.mu_T, svd.singularValues()[n - 1] / svd.singularValues()[0], 1e-10);
    // output_controllability's own tau argument is the same scaling.
    const Eigen::MatrixXd N2 = output_controllability(c.scene, c.grasp.pose, ws.sys, ws.tau);
    EXPECT_LT((N2 - N).norm(), 1e-12 * N.norm());
  }
}

TEST(MeasureNormalised, InvariantUnderTheTimeUnit) {
  // Seconds to milliseconds (gravity 9.81 m/s^2 = 9.81e-6 m/ms^2) and to minutes: the only
  // quantity of the measure with a time in its unit is gravity. The raw mu_T changes (so the
  // test can fail), the normalised one, its singular values and tau in the new unit do not.
  for (const Case& c : random_cases(2)) {
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 1.0, 5.0);
    MeasureWorkspace raw, norm;
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, raw).ok());
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, norm, false, MeasureScale::TimeNormalised).ok());
    for (const double units_per_second : {1000.0, 1.0 / 60.0}) {
      Case u = c;
      u.scene.gravity /= units_per_second * units_per_second;
      MeasureWorkspace raw_u, norm_u;
      ASSERT_TRUE(evaluate_measure(u.scene, u.grasp, w, raw_u).ok());
      ASSERT_TRUE(evaluate_measure(u.scene, u.grasp, w, norm_u, false, MeasureScale::TimeNormalised).ok());
      EXPECT_GT(std::abs(raw_u.mu_T - raw.mu_T), 1e-3 * raw.mu_T);
      EXPECT_NEAR(norm_u.mu_T, norm.mu_T, 1e-9 * norm.mu_T);
      for (int i = 0; i < norm.sys.n; ++i) EXPECT_NEAR(norm_u.sigma[i], norm.sigma[i], 1e-9 * norm.sigma[0]);
      EXPECT_NEAR(norm_u.tau, norm.tau * units_per_second, 1e-9 * norm_u.tau);
    }
  }
}

TEST(MeasureNormalised, InvariantUnderTheLengthUnitWithTConverted) {
  // Metres to centimetres and to feet. With T converted both values stay; with T left in the
  // old unit the value moves (so the conversion is what the test checks).
  for (const Case& c : random_cases(2)) {
    const Eigen::VectorXd w = Eigen::VectorXd::LinSpaced(c.scene.pose_dim(), 1.0, 5.0);
    MeasureWorkspace raw, norm;
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, raw).ok());
    ASSERT_TRUE(evaluate_measure(c.scene, c.grasp, w, norm, false, MeasureScale::TimeNormalised).ok());
    for (const double units_per_metre : {100.0, 1.0 / 0.3048}) {
      Eigen::VectorXd w_u = w;
      const Case u = in_length_unit(c, units_per_metre, w_u);
      MeasureWorkspace raw_u, norm_u, unconverted;
      ASSERT_TRUE(evaluate_measure(u.scene, u.grasp, w_u, raw_u).ok());
      ASSERT_TRUE(evaluate_measure(u.scene, u.grasp, w_u, norm_u, false, MeasureScale::TimeNormalised).ok());
      EXPECT_NEAR(norm_u.mu_T, norm.mu_T, 1e-8 * norm.mu_T);
      EXPECT_NEAR(raw_u.mu_T, raw.mu_T, 1e-8 * raw.mu_T);
      EXPECT_NEAR(norm_u.tau, norm.tau, 1e-9 * norm.tau);  // a time: the length unit leaves it
      ASSERT_TRUE(evaluate_measure(u.scene, u.grasp, w, unconverted, false, MeasureScale::TimeNormalised).ok());
      EXPECT_GT(std::abs(unconverted.mu_T - norm.mu_T), 1e-3 * norm.mu_T);
    }
  }
}

TEST(MeasureNormalised, RawIsThePapersValueAndRescaleGivesBoth) {
  const Scene s = test::peg_in_hole_scene();
  const Grasp g = test::peg_in_hole_grasp(1.5, 0.5);
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(s, g, s.weights, ws).ok());
  EXPECT_EQ(ws.scale, MeasureScale::Raw);
  EXPECT_EQ(ws.tau, 0.0);
  EXPECT_NEAR(ws.mu_T, 0.0975538, 5e-8);  // MODEL.md's reference value, unchanged
  const double raw = ws.mu_T;
  ASSERT_TRUE(rescale_measure(s.weights, ws, MeasureScale::TimeNormalised).ok());
  MeasureWorkspace fresh, general;
  ASSERT_TRUE(evaluate_measure(s, g, s.weights, fresh, false, MeasureScale::TimeNormalised).ok());
  ASSERT_TRUE(evaluate_measure_general(s, g, s.weights, general, false, MeasureScale::TimeNormalised).ok());
  EXPECT_EQ(ws.mu_T, fresh.mu_T);
  EXPECT_NEAR(general.mu_T, fresh.mu_T, 1e-12);
  EXPECT_NE(ws.mu_T, raw);
  ASSERT_TRUE(rescale_measure(s.weights, ws, MeasureScale::Raw).ok());
  EXPECT_EQ(ws.mu_T, raw);
  MeasureReport report;
  ASSERT_TRUE(measure_report(s, g, s.weights, report).ok());
  EXPECT_EQ(report.raw.mu_T, raw);
  ASSERT_TRUE(report.time_normalised.has_value());
  EXPECT_EQ(report.time_normalised->mu_T, fresh.mu_T);
  EXPECT_EQ(report.time_normalised->tau, fresh.tau);
}

TEST(MeasureNormalised, SpatialValueIsNoLongerDecadesDown) {
  // The spatial example's raw mu_T is 8.2e-6: six powers of P spread N_T's singular values.
  const io::GraspFile nda = test::spatial_example();
  MeasureReport r;
  ASSERT_TRUE(measure_report(nda.scene, nda.grasp, nda.scene.weights, r).ok());
  EXPECT_LT(r.raw.mu_T, 1e-5);
  ASSERT_TRUE(r.time_normalised.has_value());
  EXPECT_GT(r.time_normalised->mu_T, 100.0 * r.raw.mu_T);
  EXPECT_LE(r.time_normalised->mu_T, 1.0);
}

TEST(MeasureNormalised, NoGravityHasNoTimeScale) {
  Scene s = test::peg_in_hole_scene();
  s.gravity.setZero();
  const Grasp g = test::peg_in_hole_grasp(1.5, 0.5);
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(s, g, s.weights, ws).ok());  // the raw measure is defined
  EXPECT_EQ(evaluate_measure(s, g, s.weights, ws, false, MeasureScale::TimeNormalised).code, EvalCode::NoTimeScale);
  MeasureReport r;
  ASSERT_TRUE(measure_report(s, g, s.weights, r).ok());
  EXPECT_FALSE(r.time_normalised.has_value());
  EXPECT_EQ(measure_scale_from_name("time_normalised"), MeasureScale::TimeNormalised);
  EXPECT_EQ(measure_scale_from_name("raw"), MeasureScale::Raw);
  EXPECT_STREQ(measure_scale_name(MeasureScale::TimeNormalised), "time_normalised");
  EXPECT_FALSE(measure_scale_from_name("normalised").has_value());
}

}  // namespace
}  // namespace regrasp
