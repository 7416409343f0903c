// Friction cones and holding (core/contact.hpp; MODEL.md "Feasibility", paper
// eq. 3-4 and section IV-B). Optimal holding margins are checked against independent dense
// grids over lambda; the gradient against central differences.
#include "core/contact.hpp"

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace regrasp {
namespace {

// W_O^T rows of a planar contact at a (MODEL.md eq. 1): [[1, 0, -a_y], [0, 1, a_x]];
// spatial [I_3, -[a]x]. Returns W = (W_O^T)^T, n x cK.
Eigen::MatrixXd grasp_matrix(const Eigen::MatrixXd& a) {
  const int c = static_cast<int>(a.rows()), K = static_cast<int>(a.cols());
  const int n = c == 2 ? 3 : 6;
  Eigen::MatrixXd WOt = Eigen::MatrixXd::Zero(c * K, n);
  for (int k = 0; k < K; ++k) {
    if (c == 2) {
      WOt.block(2 * k, 0, 2, 3) << 1, 0, -a(1, k), 0, 1, a(0, k);
    } else {
      const Vec3 ak = a.col(k);
      Mat3 skew;
      skew << 0, -ak.z(), ak.y(), ak.z(), 0, -ak.x(), -ak.y(), ak.x(), 0;
      WOt.block(3 * k, 0, 3, 3).setIdentity();
      WOt.block(3 * k, 3, 3, 3) = -skew;
    }
  }
  return WOt.transpose();
}

struct Load {
  Eigen::VectorXd f_m;
  Eigen::MatrixXd E;
};

// f_m = W# g_O (eq. 4 at rest, g_O = -m [gravity; 0]), E = orthonormal basis of null W.
// `axis`: the component of x_O that carries the load (default: vertical, i.e. gravity).
Load holding_load(const Eigen::MatrixXd& a, double mass, int axis = -1) {
  const Eigen::MatrixXd W = grasp_matrix(a);
  Eigen::VectorXd g_O = Eigen::VectorXd::Zero(W.rows());
  g_O[axis >= 0 ? axis : (a.rows() == 2 ? 1 : 2)] = mass * 9.81;
  Load l;
  l.f_m = W.transpose() * (W * W.transpose()).ldlt().solve(g_O);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullV);
  l.E = svd.matrixV().rightCols(W.cols() - W.rows());
  return l;
}

double margin_at(const Load& l, const Eigen::MatrixXd& normals, const ConeParams& p,
                 const Eigen::VectorXd& lambda) {
  return grasp_margin(l.f_m + l.E * lambda, normals, p).margin;
}

TEST(ContactCone, PlanarMarginIsDistanceToCone) {
  // Independent: the Euclidean distance from f to the boundary of the planar cone
  // {f.n >= f_min} ∩ {|f_t| <= mu f_n}, from the three boundary lines.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  ConeParams p;
  p.mu = 0.6;
  p.f_min = 0.1;
  for (int trial = 0; trial < 200; ++trial) {
    const double ang = 3.0 * uni(rng);
    const Vec2 n(std::cos(ang), std::sin(ang));
    const Vec2 tau(-n.y(), n.x());
    const Vec2 f = 2.0 * Vec2(uni(rng), uni(rng));
    const double fn = f.dot(n), ft = f.dot(tau);
    const bool inside = fn >= p.f_min && std::abs(ft) <= p.mu * fn;
    const double m = cone_margin(f, n, p);
    EXPECT_EQ(m >= 0.0, inside);
    if (!inside) continue;
    const Vec2 e1 = (n + p.mu * tau).normalized(), e2 = (n - p.mu * tau).normalized();
    auto line_dist = [&](const Vec2& e) { return std::abs(e.x() * f.y() - e.y() * f.x()); };
    const double expected = std::min({fn - p.f_min, line_dist(e1), line_dist(e2)});
    EXPECT_NEAR(m, expected, 1e-12);
  }
}

TEST(ContactCone, GradientMatchesFiniteDifferences) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double h = 1e-6;
  for (ConeModel model : {ConeModel::SecondOrder, ConeModel::Pyramid}) {
    for (int c : {2, 3}) {
      ConeParams p;
      p.mu = 0.4;
      p.f_min = 0.2;
      p.model = model;
      for (int trial = 0; trial < 100; ++trial) {
        Eigen::VectorXd n = Eigen::VectorXd::NullaryExpr(c, [&]() { return uni(rng); }).normalized();
        Eigen::VectorXd f = Eigen::VectorXd::NullaryExpr(c, [&]() { return uni(rng); }) + n;
        Eigen::VectorXd g(c), fd(c), tmp(c);
        const double m = cone_margin(f, n, p, g);
        for (int i = 0; i < c; ++i) {
          Eigen::VectorXd fp = f, fm = f;
          fp[i] += h;
          fm[i] -= h;
          fd[i] = (cone_margin(fp, n, p) - cone_margin(fm, n, p)) / (2 * h);
        }
        // Skip the kinks of the min (where two terms are within the step of each other): the
        // gradient is one-sided there. Detect them by comparing the gradients at f +- 2h.
        Eigen::VectorXd gp(c), gm(c);
        cone_margin(f + 2 * h * Eigen::VectorXd::Ones(c), n, p, gp);
        cone_margin(f - 2 * h * Eigen::VectorXd::Ones(c), n, p, gm);
        if ((gp - gm).norm() > 1e-3) continue;
        EXPECT_LT((fd - g).norm(), 1e-7) << "c = " << c << " margin " << m;
      }
    }
  }
}

TEST(ContactCone, PyramidIsInscribedAndNamedOnly) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  ConeParams soc, pyr;
  soc.mu = pyr.mu = 0.5;
  pyr.model = ConeModel::Pyramid;
  const Eigen::Vector3d n(0, 0, 1);
  for (int trial = 0; trial < 500; ++trial) {
    const Eigen::Vector3d f(uni(rng), uni(rng), 1.0 + uni(rng));
    // The inscribed pyramid lies inside the cone: pyramid-feasible implies cone-feasible.
    if (cone_margin(f, n, pyr) >= 0.0) EXPECT_GE(cone_margin(f, n, soc), 0.0);
  }
  // On the cone's surface between two pyramid edges: inside the cone, outside the pyramid.
  const double a = 3.14159265358979323846 / 8;  // a facet centre for 8 sides (default basis)
  Vec3 t1, t2;
  tangent_basis(n, t1, t2);
  const Vec3 f = n + 0.999 * 0.5 * (std::cos(a) * t1 + std::sin(a) * t2);
  EXPECT_GT(cone_margin(f, n, soc), 0.0);
  EXPECT_LT(cone_margin(f, n, pyr), 0.0);
}

TEST(ContactCone, RejectsBadArguments) {
  ConeParams p;
  EXPECT_THROW(cone_margin(Vec2(1, 0), Vec2(2, 0), p), std::invalid_argument);
  EXPECT_THROW(cone_margin(Vec2(1, 0), Vec3(1, 0, 0), p), std::invalid_argument);
  p.mu = -0.1;
  EXPECT_THROW(cone_margin(Vec2(1, 0), Vec2(1, 0), p), std::invalid_argument);
  p.mu = 0.5;
  EXPECT_THROW(cone_margin(Vec2(NAN, 0), Vec2(1, 0), p), std::invalid_argument);
}

TEST(HoldingLp, TextbookAndUnbounded) {
  Eigen::MatrixXd A(3, 2);
  A << 1, 0, 0, 2, 3, 2;
  Eigen::VectorXd x;
  double v = 0.0;
  ASSERT_TRUE(solve_lp_nonneg(A, Eigen::Vector3d(4, 12, 18), Eigen::Vector2d(3, 5), x, v));
  EXPECT_NEAR(v, 36.0, 1e-12);
  EXPECT_NEAR(x[0], 2.0, 1e-12);
  EXPECT_NEAR(x[1], 6.0, 1e-12);
  Eigen::MatrixXd U(1, 1);
  U << -1.0;
  EXPECT_FALSE(solve_lp_nonneg(U, Eigen::VectorXd::Ones(1), Eigen::VectorXd::Ones(1), x, v));
}

// Two planar side contacts on a unit box (the peg of MODEL.md's reference): E is 1-D.
TEST(HoldingPlanar, SideGraspMatchesGridOverLambda) {
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.5, 0.5, 0.2, 0.2;
  normals << 1, -1, 0, 0;
  const Load l = holding_load(a, 1.0);
  ASSERT_EQ(l.E.cols(), 1);
  for (double mu : {0.3, 0.5, 1.0}) {
    HoldingOptions o;
    o.cone.mu = mu;
    o.cone.f_min = 0.5;
    o.lambda_bound = 60.0;
    const HoldingResult r = solve_holding(l.f_m, l.E, normals, o);
    double grid_best = -1e300;
    const int N = 200000;
    for (int i = 0; i <= N; ++i) {
      Eigen::VectorXd lam(1);
      lam[0] = -60.0 + 120.0 * i / N;
      grid_best = std::max(grid_best, margin_at(l, normals, o.cone, lam));
    }
    // The grid can miss the optimum by at most Lipschitz (|E| = 1) times half the step.
    EXPECT_GE(r.margin, grid_best - 1e-9) << mu;
    EXPECT_LE(r.margin, grid_best + 60.0 / N + 1e-9) << mu;
    EXPECT_NEAR(r.margin, margin_at(l, normals, o.cone, r.lambda), 1e-12);
    EXPECT_TRUE((r.f_C - (l.f_m + l.E * r.lambda)).norm() < 1e-12);
    EXPECT_TRUE(r.holding);
    EXPECT_TRUE(r.at_bound);  // squeezing harder always helps a side grasp
  }
}

TEST(HoldingPlanar, InfeasibleCasesReported) {
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.5, 0.5, 0.2, 0.2;
  normals << 1, -1, 0, 0;
  const Load l = holding_load(a, 1.0);
  HoldingOptions o;
  o.cone.mu = 0.0;  // frictionless side contacts cannot carry the weight
  const HoldingResult r0 = solve_holding(l.f_m, l.E, normals, o);
  EXPECT_FALSE(r0.holding);
  EXPECT_LT(r0.margin, 0.0);
  // mu = 0.1 needs a normal force of 49 N per finger: infeasible when |lambda| <= 20 ...
  o.cone.mu = 0.1;
  o.lambda_bound = 20.0;
  const HoldingResult r1 = solve_holding(l.f_m, l.E, normals, o);
  EXPECT_FALSE(r1.holding);
  for (double lam = -20.0; lam <= 20.0; lam += 0.01) {
    Eigen::VectorXd v(1);
    v[0] = lam;
    EXPECT_LE(margin_at(l, normals, o.cone, v), r1.margin + 1e-9);
  }
  // ... and feasible with the default bound (10 x the 9.81 N load).
  o.lambda_bound = 0.0;
  const HoldingResult r2 = solve_holding(l.f_m, l.E, normals, o);
  EXPECT_TRUE(r2.holding);
  EXPECT_NEAR(r2.lambda_bound, 10.0 * l.f_m.norm(), 1e-9);
}

TEST(HoldingPlanar, RestingGraspHasInteriorOptimum) {
  // Two fingers under the object pushing up: any internal force is a tangential squeeze that
  // only costs friction margin, so the optimum is lambda = 0, not on the bound.
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.5, 0.5, -0.5, -0.5;
  normals << 0, 0, 1, 1;
  const Load l = holding_load(a, 1.0);
  HoldingOptions o;
  o.cone.mu = 0.5;
  o.cone.f_min = 0.2;
  const HoldingResult r = solve_holding(l.f_m, l.E, normals, o);
  EXPECT_TRUE(r.holding);
  EXPECT_FALSE(r.at_bound);
  EXPECT_NEAR(r.lambda[0], 0.0, 1e-9);
  // Each finger carries 4.905 N normal, 0 tangential: margin = min(4.905 - 0.2, mu 4.905 / sqrt(1+mu^2)).
  EXPECT_NEAR(r.margin, std::min(4.905 - 0.2, 0.5 * 4.905 / std::sqrt(1.25)), 1e-9);
}

TEST(HoldingPlanar, TwoDimensionalLambdaMatchesGrid) {
  // Three contacts on a box, E restricted to two of its three columns: a generic 2-D lambda.
  Eigen::MatrixXd a(2, 3), normals(2, 3);
  a << -0.5, 0.5, 0.1, 0.1, 0.3, -0.5;
  normals << 1, -1, 0, 0, 0, 1;
  Load l = holding_load(a, 1.0);
  ASSERT_EQ(l.E.cols(), 3);
  l.E = l.E.leftCols(2).eval();
  HoldingOptions o;
  o.cone.mu = 0.3;
  o.lambda_bound = 8.0;
  const HoldingResult r = solve_holding(l.f_m, l.E, normals, o);
  const int N = 800;
  double grid_best = -1e300;
  Eigen::VectorXd lam(2);
  for (int i = 0; i <= N; ++i)
    for (int j = 0; j <= N; ++j) {
      lam << -8.0 + 16.0 * i / N, -8.0 + 16.0 * j / N;
      grid_best = std::max(grid_best, margin_at(l, normals, o.cone, lam));
    }
  EXPECT_GE(r.margin, grid_best - 1e-9);
  EXPECT_LE(r.margin, grid_best + std::sqrt(2.0) * 8.0 / N + 1e-9);
}

// Robust holding (MODEL.md "Robust holding"): the loads of the mass margin held with one
// internal force. The LP's optimum against a dense grid of the worst margin over the loads.
TEST(HoldingRobust, WorstLoadMarginMatchesGridOverLambda) {
  Eigen::MatrixXd a(2, 2), normals(2, 2);
  a << -0.6, 0.6, 0.05, -0.05;  // two side contacts, slightly skewed
  normals << 1, -1, 0, 0;
  const Eigen::MatrixXd W = grasp_matrix(a);
  const Eigen::MatrixXd W_pinv = W.transpose() * (W * W.transpose()).inverse();
  Eigen::VectorXd wrench(3);
  wrench << 1.5, 2.0 * 9.81, 0.8;  // m (x'' - g) and I phi'' at the mass centre
  const Eigen::MatrixXd loads = load_vertices(W_pinv, wrench, 0.2);
  ASSERT_EQ(loads.cols(), 5);
  // Each column carries its scaled wrench exactly: W f = S w.
  const double s[4][2] = {{0.8, 0.8}, {1.2, 0.8}, {0.8, 1.2}, {1.2, 1.2}};
  EXPECT_LT((W * loads.col(0) - wrench).norm(), 1e-12);
  for (int v = 0; v < 4; ++v) {
    Eigen::VectorXd w = wrench;
    w.head(2) *= s[v][0];
    w[2] *= s[v][1];
    EXPECT_LT((W * loads.col(1 + v) - w).norm(), 1e-12) << v;
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullV);
  const Eigen::MatrixXd E = svd.matrixV().rightCols(1);
  HoldingOptions o;
  o.cone.mu = 0.9;
  o.lambda_bound = 200.0;
  const HoldingResult r = solve_holding_robust(loads, E, normals, o);
  const auto worst = [&](double lam) {
    double m = 1e300;
    for (int v = 0; v < loads.cols(); ++v)
      m = std::min(m, grasp_margin(loads.col(v) + E.col(0) * lam, normals, o.cone).margin);
    return m;
  };
  const int N = 400000;
  double best = -1e300;
  for (int i = 0; i <= N; ++i) best = std::max(best, worst(-200.0 + 400.0 * i / N));
  EXPECT_GE(r.margin, best - 1e-9);
  EXPECT_LE(r.margin, best + 400.0 / N + 1e-9);
  EXPECT_NEAR(r.margin, worst(r.lambda[0]), 1e-9);
  // The nominal load alone admits at least this margin; with the loads it is smaller here.
  const HoldingResult nominal = solve_holding(Eigen::VectorXd(loads.col(0)), E, normals, o);
  EXPECT_GE(nominal.margin, r.margin - 1e-9);
  EXPECT_LT(r.margin, nominal.margin - 1e-3);
  // f_C is the nominal load's force.
  EXPECT_LT((r.f_C - (loads.col(0) + E * r.lambda)).norm(), 1e-9);
}

// The planar smallest squeeze is computed in closed form; a bisection on the worst margin is the
// independent reference, on random grasps and loads.
TEST(HoldingRobust, SmallestSqueezeMatchesBisection) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  int reached = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Eigen::MatrixXd a(2, 3), normals(2, 3);
    for (int k = 0; k < 3; ++k) {
      const double ang = 3.14159265358979 * U(rng);
      normals.col(k) << std::cos(ang), std::sin(ang);
      a.col(k) = -0.5 * normals.col(k) + 0.1 * Eigen::Vector2d(U(rng), U(rng));
    }
    const Eigen::MatrixXd W = grasp_matrix(a);
    const Eigen::MatrixXd W_pinv = W.transpose() * (W * W.transpose()).inverse();
    Eigen::VectorXd wrench(3);
    wrench << 5 * U(rng), 20 + 5 * U(rng), U(rng);
    const Eigen::MatrixXd loads = load_vertices(W_pinv, wrench, 0.15);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullV);
    const Eigen::MatrixXd E = svd.matrixV().rightCols(3);
    ConeParams cone;
    cone.mu = 0.5 + 0.5 * (U(rng) + 1.0);
    HoldingOptions o;
    o.cone = cone;
    const HoldingResult h = solve_holding_robust(loads, E, normals, o);
    const double target = 2.0;
    const double s = smallest_squeeze_robust(loads, E, h.lambda, normals, cone, target);
    const auto worst = [&](double sc) {
      double m = 1e300;
      for (int v = 0; v < loads.cols(); ++v)
        m = std::min(m, grasp_margin(loads.col(v) + E * (sc * h.lambda), normals, cone).margin);
      return m;
    };
    const double goal = std::min(target, worst(1.0));
    double lo = 0.0, hi = 1.0;
    if (worst(0.0) >= goal) hi = 0.0;
    else
      for (int it = 0; it < 100; ++it) (worst(0.5 * (lo + hi)) >= goal ? hi : lo) = 0.5 * (lo + hi);
    EXPECT_NEAR(s, hi, 1e-9) << "trial " << trial;
    EXPECT_GE(worst(s), goal - 1e-9 * std::max(1.0, std::abs(goal)));
    reached += s > 0.0 && s < 1.0;
  }
  EXPECT_GT(reached, 20);  // the interior case (0 < s < 1) is exercised, not only the ends
}

TEST(HoldingRobust, BadLoadArguments) {
  const Eigen::MatrixXd W_pinv = Eigen::MatrixXd::Identity(3, 3);
  EXPECT_THROW((void)load_vertices(W_pinv, Eigen::VectorXd::Zero(4), 0.1), std::invalid_argument);
  EXPECT_THROW((void)load_vertices(W_pinv, Eigen::VectorXd::Zero(3), 1.0), std::invalid_argument);
  EXPECT_THROW((void)load_vertices(W_pinv, Eigen::VectorXd::Zero(3), -0.1), std::invalid_argument);
  EXPECT_EQ(load_vertices(W_pinv, Eigen::VectorXd::Ones(3), 0.0).cols(), 1);
}

// Local optimality on a fine grid around lambda*: for a concave objective this is global.
void expect_locally_optimal(const Load& l, const Eigen::MatrixXd& normals, const HoldingOptions& o,
                            const HoldingResult& r, double radius, int N) {
  const int dim = static_cast<int>(l.E.cols());
  ASSERT_EQ(dim, 3);
  const double L = r.lambda_bound;
  Eigen::VectorXd lam(3);
  for (int i = 0; i <= N; ++i)
    for (int j = 0; j <= N; ++j)
      for (int k = 0; k <= N; ++k) {
        lam << i, j, k;
        lam = (r.lambda.array() + radius * (2.0 * lam.array() / N - 1.0)).cwiseMax(-L).cwiseMin(L);
        ASSERT_LE(margin_at(l, normals, o.cone, lam), r.margin + 1e-8) << lam.transpose();
      }
}

TEST(HoldingSpatial, SecondOrderConesCertifiedAndLocallyOptimal) {
  // Three contacts around a sphere of radius 0.5, 20 deg below the equator, normals inward.
  Eigen::MatrixXd a(3, 3), normals(3, 3);
  for (int k = 0; k < 3; ++k) {
    const double az = 2.0 * 3.14159265358979323846 * k / 3.0, el = -0.35;
    a.col(k) = 0.5 * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    normals.col(k) = -a.col(k).normalized();
  }
  const Load l = holding_load(a, 1.0);
  ASSERT_EQ(l.E.cols(), 3);
  HoldingOptions o;
  o.cone.mu = 0.4;
  o.cone.f_min = 0.1;
  o.lambda_bound = 12.0;
  const HoldingResult r = solve_holding(l.f_m, l.E, normals, o);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.upper_bound - r.margin, r.tolerance);
  EXPECT_TRUE(r.holding);
  expect_locally_optimal(l, normals, o, r, 0.05, 20);
  // The inscribed pyramid is a restriction: its optimum cannot exceed the cone's, and with many
  // sides it approaches it (the inscribed facets are cos(pi/m) of the cone).
  HoldingOptions op = o;
  op.cone.model = ConeModel::Pyramid;
  op.cone.pyramid_sides = 8;
  const HoldingResult p8 = solve_holding(l.f_m, l.E, normals, op);
  op.cone.pyramid_sides = 256;
  const HoldingResult p256 = solve_holding(l.f_m, l.E, normals, op);
  EXPECT_LE(p8.margin, r.margin + 1e-9);
  EXPECT_LE(p256.margin, r.margin + 1e-9);
  EXPECT_GT(p256.margin, p8.margin);
  EXPECT_NEAR(p256.margin, r.margin, 1e-3 * std::abs(r.margin) + 1e-3);
}

TEST(HoldingSpatial, AsymmetricGraspNeedsCuttingPlanes) {
  // Contacts at uneven azimuths and elevations, load with sideways force and a torque: the
  // tangential forces at the optimum are not along the initial facet directions, so the
  // cutting planes must do the work (more than one LP).
  Eigen::MatrixXd a(3, 3), normals(3, 3);
  for (int k = 0; k < 3; ++k) {
    const double az = 2.0 * 3.14159265358979323846 * k / 3.0 + 0.3 * k * k, el = -0.35 + 0.2 * k;
    a.col(k) = 0.5 * Vec3(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    normals.col(k) = -a.col(k).normalized();
  }
  const Eigen::MatrixXd W = grasp_matrix(a);
  Eigen::VectorXd load = Eigen::VectorXd::Zero(6);
  load << 3.0, 0.0, 9.81, 0.0, 0.5, 0.0;
  Load l;
  l.f_m = W.transpose() * (W * W.transpose()).ldlt().solve(load);
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(W, Eigen::ComputeFullV);
  l.E = svd.matrixV().rightCols(3);
  HoldingOptions o;
  o.cone.mu = 0.4;
  o.cone.f_min = 0.1;
  for (double bound : {12.0, 40.0}) {  // infeasible, then feasible
    o.lambda_bound = bound;
    const HoldingResult r = solve_holding(l.f_m, l.E, normals, o);
    EXPECT_GT(r.rounds, 1);
    EXPECT_TRUE(r.converged);
    EXPECT_LE(r.upper_bound - r.margin, r.tolerance);
    EXPECT_EQ(r.holding, bound > 20.0);
    expect_locally_optimal(l, normals, o, r, 0.05, 20);
    HoldingOptions op = o;
    op.cone.model = ConeModel::Pyramid;
    op.cone.pyramid_sides = 256;
    const HoldingResult p256 = solve_holding(l.f_m, l.E, normals, op);
    EXPECT_LE(p256.margin, r.margin + 1e-9);
    EXPECT_NEAR(p256.margin, r.margin, 1e-3);
  }
}

TEST(HoldingSpatial, FrictionlessFromBelowIsInfeasibleSideways) {
  // Three frictionless contacts from below (normals with a positive z component) hold the
  // weight, but not a purely horizontal load: W f = load needs sum c_k n_k,z = 0 with c_k >= 0.
  Eigen::MatrixXd a(3, 3), normals(3, 3);
  for (int k = 0; k < 3; ++k) {
    const double az = 2.0 * 3.14159265358979323846 * k / 3.0;
    a.col(k) = 0.5 * Vec3(std::cos(az), std::sin(az), -1.0).normalized();
    normals.col(k) = -a.col(k).normalized();
  }
  HoldingOptions o;
  o.cone.mu = 0.0;
  const Load up = holding_load(a, 1.0);
  const HoldingResult r_up = solve_holding(up.f_m, up.E, normals, o);
  EXPECT_TRUE(r_up.holding);
  const Load side = holding_load(a, 1.0, 0);
  const HoldingResult r = solve_holding(side.f_m, side.E, normals, o);
  EXPECT_FALSE(r.holding);
  EXPECT_LT(r.margin, 0.0);
}

}  // namespace
}  // namespace regrasp
