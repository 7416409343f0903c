// The sequence search (RRT* on the grasp state space) against exhaustive enumeration with the
// same contact placer. The placer here is a deterministic grid search over the boundary (mu_T
// at the switch pose, feasibility by check_grasp at every phase sample), so the test exercises
// the search itself; the Ipopt placer is used by the CLI tests.
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "planner/sequence_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace regrasp::planner {
namespace {

Task load(const std::string& name) {
  return io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/" + name);
}

// Grid placer: every free finger on a grid of `n` arc-length points; best feasible mu_T.
OptimizeResult grid_placer(const OptimizeRequest& r, int n) {
  OptimizeResult out;
  out.status = OptimizeStatus::Infeasible;
  out.message = "no feasible grid point";
  const PlanarShape shape(r.scene->object.shape);
  std::vector<int> idx(r.free.size(), 0);
  double best = -1.0;
  MeasureWorkspace ws;
  while (true) {
    std::vector<Contact> c = r.fixed;
    for (std::size_t i = 0; i < r.free.size(); ++i) {
      Contact k;
      k.finger = r.free[i].finger;
      const Vec2 p = shape.eval((idx[i] + 0.5) * shape.perimeter() / n).p;
      k.p_OC = Vec3(p.x(), p.y(), 0.0);
      c.push_back(k);
    }
    bool ok = check_grasp(*r.scene, r.pose, c, Eigen::VectorXd(), r.feasibility).ok();
    for (std::size_t j = 0; ok && j < r.also_feasible_at.size(); ++j)
      ok = check_grasp(*r.scene, r.also_feasible_at[j], c, Eigen::VectorXd(), r.feasibility).ok();
    if (ok) {
      Grasp g;
      g.pose = r.pose;
      g.contacts = c;
      if (evaluate_measure(*r.scene, g, r.weights, ws).ok() && ws.mu_T > best) {
        best = ws.mu_T;
        out.status = OptimizeStatus::Solved;
        out.contacts = c;
        out.mu_T = ws.mu_T;
      }
    }
    std::size_t i = 0;
    while (i < idx.size() && ++idx[i] == n) idx[i++] = 0;
    if (i == idx.size()) break;
  }
  return out;
}

TEST(SequenceSearch, OptimumEqualsExhaustiveEnumeration) {
  (void)seed_ompl(7);  // false when another test of this process seeded OMPL first
  const Task task = load("three_finger_two_switch.json");
  for (auto kind : {SequenceObjectiveKind::Paper, SequenceObjectiveKind::MinMu}) {
    SequenceOptions opt;
    opt.objective = kind;
    opt.check_step = 15.0 * 3.14159265358979323846 / 180.0;
    opt.placement_holding_margin = 0.0;
    opt.dynamic_holding = false;
    opt.feasibility.check_collisions = false;
    auto place = [](const OptimizeRequest& r) { return grid_placer(r, 64); };
    auto model = std::make_shared<SequenceModel>(task, opt, place);
    const SequenceResult exhaustive = enumerate_sequences(model);
    ASSERT_TRUE(exhaustive.ok()) << exhaustive.message;
    SearchSettings s;
    s.iterations = 1500;
    s.time_limit = 60.0;
    const SequenceResult found = plan_sequence(model, s);
    ASSERT_TRUE(found.ok()) << found.message;
    EXPECT_NEAR(found.cost, exhaustive.cost, 1e-12);
    EXPECT_EQ(found.grasps.size(), task.phases.size());
    // The search is not a sweep: it reuses the enumeration's cache and adds no placements of
    // its own beyond the enumeration's tree.
    EXPECT_LE(found.placements, exhaustive.placements);
  }
}

TEST(SequenceSearch, UnreachableObjectIsInfeasibleWithAMessage) {
  seed_ompl(7);
  Task task = load("three_finger_two_switch.json");
  task.motion.start = Pose::planar(0.0, 6.0, 0.0);  // far beyond the fingers' reach of 2
  auto place = [](const OptimizeRequest& r) { return grid_placer(r, 12); };
  auto model = std::make_shared<SequenceModel>(task, SequenceOptions(), place);
  SearchSettings s;
  s.iterations = 200;
  const SequenceResult r = plan_sequence(model, s);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.message.find("no valid initial grasp"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace regrasp::planner
