// The band of mu_T under contact-placement errors (planner/mu_band.hpp): it contains the nominal
// measure, collapses to it at delta 0, agrees with an independent dense grid over the same box,
// reports contacts that leave their face and grasps that slip at the lowest friction, and a plan's
// band (the baton) is consistent with its samples.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "fixtures.hpp"
#include "planner/mu_band.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace regrasp::planner {
namespace {

// The MODEL.md pinch: contacts on the box's left and right faces, 0.5 below its top.
struct Pinch {
  Scene scene = test::peg_in_hole_scene();
  Grasp grasp = test::peg_in_hole_grasp(1.5, 0.5);
  Eigen::VectorXd weights = Eigen::Vector3d(20.0, 1.0, 20.0);
};

double measure(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts, const Eigen::VectorXd& w) {
  MeasureWorkspace ws;
  Grasp g{pose, contacts};
  EXPECT_TRUE(evaluate_measure(scene, g, w, ws).ok());
  return ws.mu_T;
}

TEST(MuBand, ContainsTheNominalAndCollapsesAtZeroDelta) {
  const Pinch p;
  const double nominal = measure(p.scene, p.grasp.pose, p.grasp.contacts, p.weights);
  BandOptions o;
  const GraspBand b = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), 0.05, o);
  EXPECT_EQ(b.nominal, nominal);  // the same evaluation as the planner's
  EXPECT_EQ(b.combinations, 9);
  EXPECT_LE(b.lo, nominal);
  EXPECT_GE(b.hi, nominal);
  EXPECT_LT(b.lo, b.hi);  // a 5 cm error moves mu_T
  EXPECT_FALSE(b.issues.any());
  const GraspBand z = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), 0.0, o);
  EXPECT_EQ(z.lo, nominal);
  EXPECT_EQ(z.hi, nominal);
  // The extremes are at moved grasps whose recomputed mu_T they are.
  std::vector<Contact> moved = p.grasp.contacts;
  const PlanarShape shape(p.scene.object.shape);
  for (int i = 0; i < 2; ++i) {
    const Vec2 q = shape.eval(shape.project(moved[i].p_OC.head<2>()) + b.lo_offsets[static_cast<std::size_t>(i)]).p;
    moved[i].p_OC = Vec3(q.x(), q.y(), 0.0);
  }
  EXPECT_NEAR(measure(p.scene, p.grasp.pose, moved, p.weights), b.lo, 1e-15);
}

// Independent check: the range over a 41 x 41 grid of the box [-delta, delta]^2 against the
// default 3 x 3 one. The dense grid contains the 3 x 3 points, so its band is at least as wide;
// on the pinch mu_T takes its extremes at the grid's points (no refinement grasp is needed).
TEST(MuBand, CornerGridAgreesWithADenseGrid) {
  const Pinch p;
  for (double delta : {0.01, 0.05, 0.2}) {
    BandOptions coarse, dense;
    dense.grid = 41;
    coarse.refine = false;
    const GraspBand c = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), delta, coarse);
    const GraspBand d = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), delta, dense);
    EXPECT_EQ(d.combinations, 41 * 41);
    EXPECT_LE(d.lo, c.lo);
    EXPECT_GE(d.hi, c.hi);
    const double width = c.hi - c.lo;
    EXPECT_LE(c.lo - d.lo, 1e-9 * width) << "delta " << delta;
    EXPECT_LE(d.hi - c.hi, 1e-9 * width) << "delta " << delta;
  }
}

TEST(MuBand, ContactPastACornerIsReportedNotDropped) {
  const Pinch p;
  // The right contact 0.01 below the box's top right corner (the box is 1 x 2, top at y = 1):
  // +delta (counter-clockwise, upwards on the right face) crosses onto the top face.
  std::vector<Contact> c = p.grasp.contacts;
  c[0].p_OC = Vec3(-0.5, 0.99, 0.0);
  c[1].p_OC = Vec3(0.5, 0.99, 0.0);
  const Pose pose = Pose::planar(0.0, 0.5, 0.0);
  const GraspBand b = grasp_band(p.scene, pose, c, p.weights, Eigen::VectorXd(), 0.05, BandOptions{});
  // Right contact +delta (3 grasps) and left contact -delta (clockwise is upwards on the left
  // face; 3 grasps), sharing one: 5 grasps off their face, 4 evaluated.
  EXPECT_EQ(b.issues.off_face, 5);
  EXPECT_EQ(b.combinations, 9);
  EXPECT_LE(b.lo, b.nominal);
  EXPECT_GE(b.hi, b.nominal);
}

TEST(MuBand, LowFrictionFlagsGraspsThatNoLongerHold) {
  Pinch p;
  p.scene.object.friction = 1.0;
  BandOptions o;
  const GraspBand ok = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), 0.05, o);
  EXPECT_EQ(ok.issues.not_holding, 0);
  EXPECT_GT(ok.min_holding_margin, 0.0);
  // Side contacts hold the weight by friction alone: with mu 0.01 no squeeze suffices.
  o.friction_fraction = 0.99;
  const GraspBand slip = grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), 0.05, o);
  EXPECT_EQ(slip.issues.not_holding, 9);
  EXPECT_LT(slip.min_holding_margin, 0.0);
  // Friction does not enter N: the band is the same.
  EXPECT_EQ(slip.lo, ok.lo);
  EXPECT_EQ(slip.hi, ok.hi);
}

TEST(MuBand, BadOptionsNameTheOption) {
  const auto message = [](BandOptions o) {
    try {
      validate_band_options(o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("<accepted>");
  };
  BandOptions o;
  EXPECT_EQ(message(o), "<accepted>");
  o.grid = 4;
  EXPECT_EQ(message(o).rfind("grid: ", 0), 0u) << message(o);
  o = BandOptions{};
  o.friction_fraction = 1.0;
  EXPECT_EQ(message(o).rfind("friction: ", 0), 0u) << message(o);
  o = BandOptions{};
  o.every = 0;
  EXPECT_EQ(message(o).rfind("every: ", 0), 0u) << message(o);
  o = BandOptions{};
  o.delta = std::nan("");
  EXPECT_EQ(message(o).rfind("delta: ", 0), 0u) << message(o);
  const Pinch p;
  EXPECT_THROW((void)grasp_band(p.scene, p.grasp.pose, p.grasp.contacts, p.weights, Eigen::VectorXd(), -0.01, BandOptions{}),
               std::invalid_argument);
}

// The baton as planned: every sample's band contains its mu_T, delta 0 collapses every band, the
// phases sum their samples up, and the band survives the plan file. Against a 41 x 41 grid at
// every sample: the 3 x 3 grid alone misses up to a few % of the band's width (mu_T is not
// monotone in the offsets everywhere), the refined band (the default) much less.
TEST(MuBand, BatonPlanBand) {
  (void)seed_ompl(1);
  const std::string file = std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json";
  const Task task = io::read_task_file(file);
  PlanTaskResult r = plan_task(task, io::read_file_strict(file));
  ASSERT_TRUE(r.ok) << r.error;
  Plan plan = r.plan;
  add_plan_band(task, plan, BandOptions{});
  ASSERT_TRUE(plan.summary.mu_T_band);
  EXPECT_DOUBLE_EQ(plan.summary.mu_T_band->delta, 0.006);  // 0.5 % of the 1.2 m baton
  for (const PlanSample& s : plan.samples) {
    ASSERT_TRUE(s.mu_T_band);
    EXPECT_LE((*s.mu_T_band)[0], s.mu_T);
    EXPECT_GE((*s.mu_T_band)[1], s.mu_T);
  }
  for (const PlanPhase& ph : plan.phases) {
    ASSERT_TRUE(ph.mu_T_band);
    EXPECT_GT(ph.mu_T_band->samples, 0);
    EXPECT_EQ(ph.mu_T_band->combinations, 9);
    EXPECT_LE(ph.mu_T_band->worst_ratio, 1.0);
    EXPECT_EQ(ph.mu_T_band->issues.not_holding, 0) << "the plan holds with a 20 % friction margin";
  }
  EXPECT_EQ(band_report(plan).size(), plan.phases.size());
  const Plan back = io::plan_from_json(io::plan_to_json(plan));
  EXPECT_EQ(back, plan);

  // The dense grid at every sample, against the grid alone and the refined band.
  BandOptions plain;
  plain.refine = false;
  Plan unrefined = plan;
  add_plan_band(task, unrefined, plain);
  double miss_plain = 0.0, miss_refined = 0.0;
  std::size_t p = 0;
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    const PlanSample& s = plan.samples[i];
    while (p + 1 < plan.phases.size() && s.t >= plan.phases[p].t_end) ++p;
    const PlanPhase& ph = plan.phases[p];
    std::vector<Contact> contacts;
    for (std::size_t c = 0; c < ph.fingers.size(); ++c)
      for (std::size_t f = 0; f < task.scene.fingers.size(); ++f)
        if (task.scene.fingers[f].name == ph.fingers[c])
          contacts.push_back(Contact{static_cast<int>(f), Vec3(ph.contacts[c].x(), ph.contacts[c].y(), 0.0)});
    BandOptions dense;
    dense.grid = 41;
    const GraspBand d = grasp_band(task.scene, Pose::planar(s.pose.position.x(), s.pose.position.y(), s.pose.phi),
                                   contacts, ph.weights, Eigen::VectorXd(), 0.006, dense);
    const Eigen::Vector2d r = *s.mu_T_band, u = *unrefined.samples[i].mu_T_band;
    EXPECT_LE(r[0], u[0]);
    EXPECT_GE(r[1], u[1]);
    const double width = d.hi - d.lo;
    miss_plain = std::max({miss_plain, (u[0] - d.lo) / width, (d.hi - u[1]) / width});
    miss_refined = std::max({miss_refined, (r[0] - d.lo) / width, (d.hi - r[1]) / width});
  }
  RecordProperty("dense_grid_miss_plain", std::to_string(miss_plain));
  RecordProperty("dense_grid_miss_refined", std::to_string(miss_refined));
  EXPECT_GT(miss_plain, 0.01);  // the corners alone are not the extremes everywhere
  EXPECT_LT(miss_refined, 0.005) << "plain " << miss_plain;

  BandOptions zero;
  zero.delta = 0.0;
  add_plan_band(task, plan, zero);
  for (const PlanSample& s : plan.samples) {
    EXPECT_EQ((*s.mu_T_band)[0], s.mu_T);
    EXPECT_EQ((*s.mu_T_band)[1], s.mu_T);
  }
  for (const PlanPhase& ph : plan.phases) EXPECT_EQ(ph.mu_T_band->worst_ratio, 1.0);

  BandOptions sparse;
  sparse.every = 10;
  add_plan_band(task, plan, sparse);
  std::size_t banded = 0;
  for (const PlanSample& s : plan.samples) banded += s.mu_T_band ? 1 : 0;
  EXPECT_LT(banded, plan.samples.size() / 5);
  EXPECT_GE(banded, plan.phases.size() * 2);
}

}  // namespace
}  // namespace regrasp::planner
