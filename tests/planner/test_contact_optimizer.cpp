// The contact optimiser (planner/contact_optimizer.hpp): optimality against dense grids,
// derivatives (Ipopt's checker and an independent finite-difference scheme), failures.
#include "core/io/json_reader.hpp"
#include "core/shape.hpp"
#include "planner/contact_optimizer.hpp"
#include "planner/map_sweep.hpp"
#include "planner/optimizer_io.hpp"
#include "planner/optimizer_problem.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace regrasp::planner {
namespace {

OptimizeFile peg() { return read_optimize_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/peg_in_hole.json"); }

// One regrasp: the right finger stays at (0.5, 0.5), the left finger is placed anywhere on the
// box (all four faces), object fixed at MODEL.md's reference pose.
OptimizeFile regrasp_case() {
  OptimizeFile f = peg();
  f.request.free_pose.clear();
  f.request.pose = Pose::planar(0.0, 1.0, 0.0);
  f.request.fixed = {Contact{1, Vec3(0.5, 0.5, 0.0)}};
  f.request.free = {FreeContact{0, {}}};
  return f;
}

TEST(ContactOptimizer, PegInHoleReachesTheDenseMapOptimum) {
  const OptimizeFile f = peg();
  const PinchMap map = sweep_pinch_map(f.scene, f.map, f.request.pose, f.request.weights, f.request.feasibility);
  ASSERT_GE(map.best, 0);
  const double map_best = map.mu_T[static_cast<std::size_t>(map.best)];
  const OptimizeResult r = optimize_contacts(f.bound());
  ASSERT_TRUE(r.ok()) << r.message;
  // The optimiser's domain contains every map cell (y = y_t - y_c within the free bounds, both
  // contact heights free), so its optimum can only be higher than the best grid cell.
  EXPECT_GE(r.mu_T, map_best);
  EXPECT_TRUE(r.check.ok());
  EXPECT_LT(r.evaluations, static_cast<int>(map.mu_T.size()));
  RecordProperty("optimizer_mu_T", std::to_string(r.mu_T));
  RecordProperty("map_mu_T", std::to_string(map_best));
  RecordProperty("evaluations", r.evaluations);
  std::printf("peg-in-hole: optimiser mu_T %.7f with %d evaluations (%d sampling, %d starts, %s); "
              "map %.7f with %zu cells\n",
              r.mu_T, r.evaluations, r.samples, r.starts_used, r.ipopt_status.c_str(), map_best, map.mu_T.size());
  // The optimum found lies on the ridge near the map's best cell: contacts above the centre.
  ASSERT_EQ(r.contacts.size(), 2u);
  EXPECT_GT(r.contacts[0].p_OC.y(), 0.0);
  EXPECT_NEAR(r.contacts[0].p_OC.x(), -0.5, 1e-12);
  EXPECT_NEAR(r.contacts[1].p_OC.x(), 0.5, 1e-12);
  const int bi = map.best / map.y_c.count;
  EXPECT_NEAR(r.pose.position.y() + r.contacts[0].p_OC.y(), map.y_t.at(bi), 0.05);
}

// The optimum of one free finger against check_grasp on a dense grid, for either measure.
void expect_one_free_finger_matches_a_dense_grid(MeasureScale measure) {
  OptimizeFile f = regrasp_case();
  f.request.feasibility.measure = measure;
  const OptimizeRequest req = f.bound();
  const OptimizeResult r = optimize_contacts(req);
  ASSERT_TRUE(r.ok()) << r.message;
  // Independent check: check_grasp on 4000 points of arc length around the whole boundary,
  // using the usable parts of the faces only.
  const PlanarShape shape(f.scene.object.shape);
  double grid_best = -1.0, grid_s = 0.0;
  const int n = 4000;
  for (int i = 0; i < n; ++i) {
    const double s = shape.perimeter() * (i + 0.5) / n;
    if (!shape.usable(s)) continue;
    const BoundaryPoint b = shape.eval(s);
    const std::vector<Contact> contacts = {Contact{1, Vec3(0.5, 0.5, 0.0)}, Contact{0, Vec3(b.p.x(), b.p.y(), 0.0)}};
    const GraspCheck c = check_grasp(f.scene, req.pose, contacts, req.weights, req.feasibility);
    if (c.ok() && c.mu_T > grid_best) {
      grid_best = c.mu_T;
      grid_s = s;
    }
  }
  ASSERT_GT(grid_best, 0.0);
  // The grid spacing is 6 mm / 4000 * ... = perimeter / 4000 = 1.5 mm; the optimiser must be at
  // least as good as the best grid point (it searches the same set continuously).
  EXPECT_GE(r.mu_T, grid_best - 1e-9);
  const BoundaryPoint at = shape.eval(grid_s);
  EXPECT_NEAR((r.contacts[1].p_OC.head<2>() - at.p).norm(), 0.0, 0.01) << "grid s " << grid_s;
  std::printf("one free finger (%s): optimiser mu_T %.7f (%d evaluations), dense grid %.7f at s = %.4f\n",
              measure_scale_name(measure), r.mu_T, r.evaluations, grid_best, grid_s);
}

TEST(ContactOptimizer, OneFreeFingerMatchesAnIndependentDenseGrid) {
  expect_one_free_finger_matches_a_dense_grid(MeasureScale::Raw);
}

TEST(ContactOptimizer, TimeNormalisedOptimumMatchesAnIndependentDenseGrid) {
  // planner.measure / the file's "measure": the optimiser maximises the other value, and the
  // grid of check_grasp under the same option finds no better point.
  expect_one_free_finger_matches_a_dense_grid(MeasureScale::TimeNormalised);
  // The two measures rank this grasp family differently enough that the optima are two values.
  OptimizeFile raw = regrasp_case(), norm = regrasp_case();
  norm.request.feasibility.measure = MeasureScale::TimeNormalised;
  const OptimizeResult a = optimize_contacts(raw.bound()), b = optimize_contacts(norm.bound());
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_NE(a.mu_T, b.mu_T);
}

// The spatial free-contact path: the thumb of the shipped spatial example (tasks/nda_box_grasp.json,
// three 3-joint fingers on a box) placed anywhere on the box's +x face, the two other contacts
// fixed, against check_grasp on a dense grid of the face's usable part, for either measure.
void expect_spatial_free_contact_matches_a_dense_grid(MeasureScale measure) {
  io::Json doc = io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/nda_box_grasp.json");
  doc["contacts"][0] = {{"finger", "thumb"}, {"point", "free"}, {"faces", {"+x"}}};
  doc["measure"] = measure_scale_name(measure);
  const OptimizeFile f = parse_optimize_file(doc);
  const OptimizeRequest req = f.bound();
  const OptimizeResult r = optimize_contacts(req);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_EQ(r.contacts.size(), 3u);
  ASSERT_EQ(r.faces, std::vector<std::string>{"+x"});
  EXPECT_TRUE(r.check.ok());
  const Contact placed = r.contacts.back();  // fixed contacts first, then the placed one
  EXPECT_NEAR(placed.p_OC.x(), 0.3, 1e-9);   // on the +x face of the 0.6 m box

  const SpatialShape shape(f.scene.object.shape);
  const int face = shape.face_index("+x");
  const SpatialFace& fc = shape.faces()[static_cast<std::size_t>(face)];
  const int n = 31;  // 961 points, about 3 ms each (Qhull's 6-D force-closure hull)
  double grid_best = -1.0;
  Vec3 grid_at = Vec3::Zero();
  int feasible = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const double u = fc.u_lo + (fc.u_hi - fc.u_lo) * i / (n - 1), v = fc.v_lo + (fc.v_hi - fc.v_lo) * j / (n - 1);
      if (!shape.usable(SurfaceCoord{face, u, v})) continue;
      std::vector<Contact> contacts = req.fixed;
      contacts.push_back(Contact{placed.finger, shape.eval(face, u, v).p});
      const GraspCheck c = check_grasp(f.scene, req.pose, contacts, req.weights, req.feasibility);
      if (!c.ok()) continue;
      ++feasible;
      if (c.mu_T > grid_best) {
        grid_best = c.mu_T;
        grid_at = contacts.back().p_OC;
      }
    }
  ASSERT_GT(feasible, 50);
  // The optimiser searches the same face continuously: at least the best grid point (the grid
  // spacing is 0.6 m / 30 = 2 cm; relative tolerance, the raw values are about 1e-5).
  EXPECT_GE(r.mu_T, grid_best * (1.0 - 1e-6));
  EXPECT_LT((placed.p_OC - grid_at).norm(), 0.03) << "grid best at " << grid_at.transpose();
  std::printf("spatial free contact (%s): optimiser mu_T %.6g at (%.4f, %.4f) in %d evaluations; "
              "dense grid %.6g at (%.4f, %.4f) over %d feasible points\n",
              measure_scale_name(measure), r.mu_T, placed.p_OC.y(), placed.p_OC.z(), r.evaluations, grid_best,
              grid_at.y(), grid_at.z(), feasible);
}

TEST(ContactOptimizer, SpatialFreeContactMatchesAnIndependentDenseGrid) {
  expect_spatial_free_contact_matches_a_dense_grid(MeasureScale::Raw);
}

TEST(ContactOptimizer, SpatialTimeNormalisedOptimumMatchesAnIndependentDenseGrid) {
  expect_spatial_free_contact_matches_a_dense_grid(MeasureScale::TimeNormalised);
}

TEST(ContactOptimizer, IpoptDerivativeCheckerFindsNoErrors) {
  OptimizeFile f = regrasp_case();
  OptimizeRequest req = f.bound();
  req.derivative_test = true;
  req.starts = 1;
  const OptimizeResult r = optimize_contacts(req);
  ASSERT_TRUE(r.ok()) << r.message;
  ASSERT_FALSE(r.derivative_test_output.empty());
  EXPECT_NE(r.derivative_test_output.find("derivative checker"), std::string::npos) << r.derivative_test_output;
  EXPECT_EQ(r.derivative_test_errors, 0) << r.derivative_test_output;
}

// Independent scheme: 5-point central differences (error O(h^4)) with a step 100 times larger
// than kFdStep. Away from kinks the two must agree to about the larger of the schemes' errors:
// kFdStep's truncation ~ h^2 |f'''| / 6 ~ 1e-10 and round-off ~ 1e-14 / h ~ 1e-9 (relative to
// the scale of sigma and c), the 5-point's ~ (1e-3)^4 |f^(5)| / 30 ~ 1e-13.
TEST(ContactOptimizer, JacobianMatchesFivePointDifferences) {
  const OptimizeFile f = peg();
  const OptimizeRequest req = f.bound();
  ContactProblem p(req, {2, 0});  // box faces: left finger on "left" (index 2), right on "right" (0)
  ASSERT_EQ(p.num_vars(), 3);
  // Arc lengths for y_c = 0.3 on both faces (left face runs downwards), object y = 1.1.
  const PlanarShape shape(f.scene.object.shape);
  const double s_left = shape.face("left").s_begin + (1.0 - 0.3);
  const double s_right = shape.face("right").s_begin + (1.0 + 0.2);
  Eigen::VectorXd z(3);
  z << s_left, s_right, 1.1;
  Eigen::MatrixXd ds(p.num_sigma(), 3), dc(p.num_constraints(), 3);
  ASSERT_TRUE(p.jacobian(z, ds, dc));
  const double h = 1e-3;
  Eigen::VectorXd s(p.num_sigma()), c(p.num_constraints());
  double worst_sigma = 0.0, worst_cons = 0.0;
  for (int i = 0; i < 3; ++i) {
    Eigen::MatrixXd S(p.num_sigma(), 4), C(p.num_constraints(), 4);
    const double k[4] = {-2, -1, 1, 2};
    for (int j = 0; j < 4; ++j) {
      Eigen::VectorXd zj = z;
      zj[i] += k[j] * h;
      ASSERT_TRUE(p.evaluate(zj, s, c));
      S.col(j) = s;
      C.col(j) = c;
    }
    const Eigen::VectorXd ds5 = (S.col(0) - 8 * S.col(1) + 8 * S.col(2) - S.col(3)) / (12 * h);
    const Eigen::VectorXd dc5 = (C.col(0) - 8 * C.col(1) + 8 * C.col(2) - C.col(3)) / (12 * h);
    const double sigma_scale = 1.0 + ds5.cwiseAbs().maxCoeff();
    worst_sigma = std::max(worst_sigma, (ds.col(i) - ds5).cwiseAbs().maxCoeff() / sigma_scale);
    worst_cons = std::max(worst_cons, ((dc.col(i) - dc5).array().abs() / (1.0 + dc5.array().abs())).maxCoeff());
    EXPECT_LT((ds.col(i) - ds5).cwiseAbs().maxCoeff() / sigma_scale, 1e-6) << "variable " << i;
    for (int r = 0; r < p.num_constraints(); ++r)
      EXPECT_NEAR(dc(r, i), dc5[r], 1e-6 * (1.0 + std::abs(dc5[r]))) << p.constraint_names()[static_cast<std::size_t>(r)];
  }
  std::printf("FD Jacobian vs 5-point: max relative error %.2e (sigma), %.2e (constraints)\n", worst_sigma, worst_cons);
  RecordProperty("fd_error_sigma", std::to_string(worst_sigma));
  RecordProperty("fd_error_constraints", std::to_string(worst_cons));
}

TEST(ContactOptimizer, BranchMatchingFollowsCrossingSingularValues) {
  // On the symmetric pinch at y_t = 1.833 two singular values cross near y_c = 0.9525 (the
  // ridge of the map). Sorted values have a kink there, so a central difference straddling the
  // crossing averages two slopes; branch-matched differences keep one slope per branch. With
  // both contact heights moved together (the map's y_c direction) the matched derivative must
  // be continuous across the crossing.
  const OptimizeFile f = peg();
  const OptimizeRequest req = f.bound();
  ContactProblem p(req, {2, 0});
  const PlanarShape shape(f.scene.object.shape);
  auto z_of = [&](double y_c) {
    Eigen::VectorXd z(3);
    z << shape.face("left").s_begin + (1.0 - y_c), shape.face("right").s_begin + (1.0 + y_c), 1.833 - y_c;
    return z;
  };
  Eigen::MatrixXd a(3, 3), b(3, 3), dc(p.num_constraints(), 3);
  Eigen::MatrixXd Ua, Ub;
  ASSERT_TRUE(p.jacobian(z_of(0.950), a, dc, kFdStep, &Ua));
  ASSERT_TRUE(p.jacobian(z_of(0.955), b, dc, kFdStep, &Ub));
  // Order the branches at 0.955 like those at 0.950, then the y_c-derivative (columns combined
  // as the map direction) changes by O(0.005 * second derivative), not by the jump of a kink.
  const std::vector<int> perm = branch_permutation(Ua, Ub);
  Eigen::Vector3d dir(-1.0, 1.0, -1.0);  // d z / d y_c
  Eigen::VectorXd ga = a * dir, gb(3);
  const Eigen::VectorXd gb_sorted = b * dir;
  for (int i = 0; i < 3; ++i) gb[i] = gb_sorted[perm[static_cast<std::size_t>(i)]];
  EXPECT_NE(perm[1], 1) << "the two smallest singular values were expected to swap order";
  EXPECT_LT((ga - gb).cwiseAbs().maxCoeff(), 0.1 * ga.cwiseAbs().maxCoeff());
}

TEST(ContactOptimizer, TinyFrictionIsInfeasibleWithACause) {
  OptimizeFile f = regrasp_case();
  f.scene.object.friction = 0.01;
  const OptimizeResult r = optimize_contacts(f.bound());
  EXPECT_EQ(r.status, OptimizeStatus::Infeasible);
  EXPECT_NE(r.message.find("holding"), std::string::npos) << r.message;
}

TEST(ContactOptimizer, InvalidRequests) {
  OptimizeFile f = regrasp_case();
  OptimizeRequest req = f.bound();
  req.free[0].faces = {"nowhere"};
  EXPECT_EQ(optimize_contacts(req).status, OptimizeStatus::InvalidRequest);
  req = f.bound();
  req.free[0].finger = 1;  // already a fixed contact
  EXPECT_EQ(optimize_contacts(req).status, OptimizeStatus::InvalidRequest);
  req = f.bound();
  req.weights = Eigen::VectorXd::Ones(2);
  EXPECT_EQ(optimize_contacts(req).status, OptimizeStatus::InvalidRequest);
  req = f.bound();
  req.scene = nullptr;
  EXPECT_EQ(optimize_contacts(req).status, OptimizeStatus::InvalidRequest);
}

TEST(ContactOptimizer, ConcurrentCallsAreSerialisedAndAgree) {
  const OptimizeFile f = regrasp_case();
  const OptimizeRequest req = f.bound();
  OptimizeResult a, b;
  std::thread t([&] { a = optimize_contacts(req); });
  b = optimize_contacts(req);
  t.join();
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(a.mu_T, b.mu_T);
  EXPECT_EQ(a.evaluations, b.evaluations);
}

}  // namespace
}  // namespace regrasp::planner
