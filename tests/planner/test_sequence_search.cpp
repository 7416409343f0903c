// The sequence search (RRT* on the grasp state space) against exhaustive enumeration with the
// same placer, and the placement of the found sequence's contacts within their cells (Ipopt)
// against a dense grid.
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "planner/schedule.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace regrasp::planner {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Task load(const std::string& name) {
  return io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/" + name);
}

SequenceOptions small_options(SequenceObjectiveKind kind) {
  SequenceOptions opt;
  opt.objective = kind;
  opt.check_step = 15.0 * kDeg;
  opt.face_windows = 4;
  return opt;
}

TEST(SequenceSearch, OptimumEqualsExhaustiveEnumeration) {
  (void)seed_ompl(7);
  const Task task = load("baton_small.json");
  for (auto kind : {SequenceObjectiveKind::Paper, SequenceObjectiveKind::MinMu})
  for (auto measure : {MeasureScale::Raw, MeasureScale::TimeNormalised}) {  // planner.measure
    SCOPED_TRACE(std::string(objective_name(kind)) + ", " + measure_scale_name(measure));
    SequenceOptions opt = small_options(kind);
    opt.feasibility.measure = measure;
    auto model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
    const SequenceResult exhaustive = enumerate_sequences(model);
    ASSERT_TRUE(exhaustive.ok()) << exhaustive.message;
    SearchSettings s;
    s.informed = true;
    const SequenceResult found = plan_sequence(model, s);
    ASSERT_TRUE(found.ok()) << found.message;
    EXPECT_NEAR(found.cost, exhaustive.cost, 1e-12);
    ASSERT_EQ(found.grasps.size(), task.phases.size());
    // The found sequence is a chain of regrasps of valid grasps.
    for (std::size_t p = 0; p < found.grasps.size(); ++p) {
      EXPECT_TRUE(model->info(found.grasps[p]).valid);
      if (p > 0) EXPECT_TRUE(model->is_transition(found.grasps[p - 1], found.grasps[p]));
    }
  }
}

TEST(SequenceSearch, UninformedSearchFindsAValidSequence) {
  // Without the continuation analysis the sampler is uniform over assignments and points and the
  // steering picks cells from the hint: it still returns a valid sequence.
  (void)seed_ompl(7);
  const Task task = load("baton_small.json");
  auto model = std::make_shared<SequenceModel>(task, small_options(SequenceObjectiveKind::Paper), place_at_cell_centres);
  const SequenceResult exhaustive = enumerate_sequences(model);
  ASSERT_TRUE(exhaustive.ok()) << exhaustive.message;
  auto fresh = std::make_shared<SequenceModel>(task, small_options(SequenceObjectiveKind::Paper), place_at_cell_centres);
  SearchSettings s;
  s.iterations = 6000;
  s.time_limit = 120.0;
  const SequenceResult found = plan_sequence(fresh, s);
  ASSERT_TRUE(found.ok()) << found.message;
  // Not reliably optimal (that takes the analysis), but never better than the enumeration.
  EXPECT_GE(found.cost, exhaustive.cost - 1e-12);
  for (std::size_t p = 1; p < found.grasps.size(); ++p) EXPECT_TRUE(fresh->reaches(found.grasps[p - 1], found.grasps[p]));
}

TEST(SequenceSearch, RequireImprovementHoldsAtEverySwitch) {
  (void)seed_ompl(7);
  const Task task = load("baton_small.json");
  SequenceOptions opt = small_options(SequenceObjectiveKind::Paper);
  opt.require_improvement = true;
  auto model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  const SequenceResult exhaustive = enumerate_sequences(model);
  SearchSettings s;
  s.informed = true;
  const SequenceResult found = plan_sequence(model, s);
  ASSERT_EQ(found.ok(), exhaustive.ok()) << found.message << " / " << exhaustive.message;
  ASSERT_TRUE(found.ok()) << found.message;
  EXPECT_NEAR(found.cost, exhaustive.cost, 1e-12);
  for (std::size_t p = 1; p < found.grasps.size(); ++p)
    EXPECT_GT(model->info(found.grasps[p]).mu_start, model->info(found.grasps[p - 1]).mu_end) << "switch " << p;
}

TEST(SequenceSearch, PlacingContactsInTheirCellsKeepsTheSequenceValidAndNoWorse) {
  (void)seed_ompl(7);
  const Task task = load("baton_small.json");
  const SequenceOptions opt = small_options(SequenceObjectiveKind::Paper);
  auto lattice = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  auto refine = std::make_shared<SequenceModel>(task, opt, PlaceContacts());
  SearchSettings s;
  s.informed = true;
  const SequenceResult found = plan_sequence(lattice, s);
  ASSERT_TRUE(found.ok()) << found.message;
  PolishStats stats;
  const SequenceResult placed = polish_sequence(lattice, refine, found, &stats);
  ASSERT_TRUE(placed.ok());
  EXPECT_EQ(stats.attempted, static_cast<int>(task.phases.size()));
  EXPECT_GE(stats.accepted, 1);
  EXPECT_LE(placed.cost, found.cost);
  const PlanarShape shape(task.scene.object.shape);
  for (std::size_t p = 0; p < placed.grasps.size(); ++p) {
    const GraspNode& g = placed.grasps[p];
    EXPECT_TRUE(lattice->info(g).valid) << "phase " << p;
    if (p > 0) {
      EXPECT_TRUE(lattice->is_transition(placed.grasps[p - 1], g));
      EXPECT_TRUE(lattice->switch_clear(placed.grasps[p - 1], g));
    }
    // Every contact is on the boundary and inside its cell.
    for (int i = 0; i < g.count; ++i) {
      ASSERT_GE(g.cell[i], 0);
      const PlanarFace& face = shape.faces()[static_cast<std::size_t>(g.cell[i] / opt.face_windows)];
      const double w = (face.s_hi - face.s_lo) / opt.face_windows;
      const double lo = face.s_lo + w * (g.cell[i] % opt.face_windows), hi = lo + w;
      double best = 1e9;
      for (int k = 0; k <= 2000; ++k) {
        const Vec2 b = shape.eval(lo + (hi - lo) * k / 2000.0).p;
        best = std::min(best, (b - g.point[i].head<2>()).norm());
      }
      EXPECT_LT(best, 1e-3 * (hi - lo)) << "phase " << p << " contact " << i;
    }
  }
}

TEST(SequenceSearch, CellPlacementMatchesADenseGrid) {
  // One regrasp placement restricted to a cell, as polish_sequence asks it: Ipopt's optimum
  // against a 400-point grid over the same cell with the same constraints at every phase sample.
  const Task task = load("baton_small.json");
  const SequenceOptions opt = small_options(SequenceObjectiveKind::Paper);
  auto lattice = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  (void)seed_ompl(7);
  SearchSettings s;
  s.informed = true;
  const SequenceResult found = plan_sequence(lattice, s);
  ASSERT_TRUE(found.ok()) << found.message;
  const GraspNode& a = found.grasps[0];
  const GraspNode& b = found.grasps[1];
  int keep = -1, add = -1;
  for (int i = 0; i < b.count; ++i) {
    bool had = false;
    for (int j = 0; j < a.count; ++j) had = had || a.finger[j] == b.finger[i];
    (had ? keep : add) = i;
  }
  ASSERT_GE(keep, 0);
  ASSERT_GE(add, 0);
  const PlanarShape shape(task.scene.object.shape);
  const int cell = b.cell[add];
  OptimizeRequest req;
  req.scene = &task.scene;
  req.pose = lattice->phase_poses(1).front();
  req.also_feasible_at.assign(lattice->phase_poses(1).begin() + 1, lattice->phase_poses(1).end());
  req.weights = task.phases[1].weights;
  req.fixed = {Contact{b.finger[keep], b.point[keep]}};
  FreeContact fc;
  fc.finger = b.finger[add];
  fc.faces = {shape.faces()[static_cast<std::size_t>(cell / opt.face_windows)].name};
  fc.window_lo = static_cast<double>(cell % opt.face_windows) / opt.face_windows;
  fc.window_hi = static_cast<double>(cell % opt.face_windows + 1) / opt.face_windows;
  req.free = {fc};
  req.feasibility.holding_margin = opt.placement_holding_margin;
  req.samples_per_variable = opt.optimizer_samples;
  req.starts = opt.optimizer_starts;
  const OptimizeResult r = optimize_contacts(req);
  ASSERT_TRUE(r.ok()) << r.message;

  const PlanarFace& face = shape.face(fc.faces.front());
  const double lo = face.s_lo + fc.window_lo * (face.s_hi - face.s_lo);
  const double hi = face.s_lo + fc.window_hi * (face.s_hi - face.s_lo);
  double grid_best = -1.0;
  for (int k = 0; k < 400; ++k) {
    const Vec2 p = shape.eval(lo + (hi - lo) * (k + 0.5) / 400.0).p;
    std::vector<Contact> c = req.fixed;
    c.push_back(Contact{fc.finger, Vec3(p.x(), p.y(), 0.0)});
    GraspCheck first = check_grasp(task.scene, req.pose, c, req.weights, req.feasibility);
    bool ok = first.ok();
    for (std::size_t j = 0; ok && j < req.also_feasible_at.size(); ++j)
      ok = check_grasp(task.scene, req.also_feasible_at[j], c, Eigen::VectorXd(), req.feasibility).ok();
    if (ok) grid_best = std::max(grid_best, first.mu_T);
  }
  ASSERT_GT(grid_best, 0.0);
  EXPECT_GE(r.mu_T, grid_best * (1.0 - 1e-4));
  EXPECT_LE(r.mu_T, grid_best * (1.0 + 2e-2));  // the grid's spacing bounds how much better it can be
}

TEST(SequenceSearch, UnreachableObjectIsInfeasibleWithAMessage) {
  (void)seed_ompl(7);
  Task task = load("baton_small.json");
  task.motion.start = Pose::planar(0.0, 6.0, 0.0);  // far beyond the fingers' reach of 2
  auto model = std::make_shared<SequenceModel>(task, small_options(SequenceObjectiveKind::Paper), place_at_cell_centres);
  SearchSettings s;
  s.informed = true;
  const SequenceResult r = plan_sequence(model, s);
  EXPECT_FALSE(r.ok());
  EXPECT_NE(r.message.find("no valid initial grasp"), std::string::npos) << r.message;
}

}  // namespace
}  // namespace regrasp::planner
