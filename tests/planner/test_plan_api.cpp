// plan_task on a Task built in memory (no task file): it is checked as a file would be, a bad
// field gives the reader's one-line error and no plan, and the plan embeds the task as
// io::task_to_json writes it, which reads back to the task that was planned.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/verify.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <string>

namespace regrasp::planner {
namespace {

Task baton() { return io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json"); }

TEST(PlanApi, PlansATaskBuiltInMemoryAndEmbedsIt) {
  Task t = baton();
  (void)seed_ompl(t.planner.seed);
  const PlanTaskResult r = plan_task(t);
  ASSERT_TRUE(r.ok) << r.error;
  EXPECT_EQ(r.status, SequenceStatus::Solved);
  EXPECT_TRUE(verify_plan(r.plan).ok());
  const Task back = io::parse_task(r.plan.task);
  EXPECT_EQ(back.scene.fingers.size(), t.scene.fingers.size());
  ASSERT_EQ(back.phases.size(), t.phases.size());
  for (std::size_t i = 0; i < t.phases.size(); ++i) EXPECT_NEAR(back.phases[i].from, t.phases[i].from, 1e-12);
  EXPECT_EQ(back.planner.squeeze_margin, t.planner.squeeze_margin);
  EXPECT_EQ(back.planner.servo_frequency, t.planner.servo_frequency);
  EXPECT_EQ(r.plan.events.size(), 3u);
}

TEST(PlanApi, ABadTaskIsRefusedWithThePathAndNothingIsPlanned) {
  Task t = baton();
  t.planner.sample_rate = -5.0;
  const PlanTaskResult r = plan_task(t);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.status, SequenceStatus::InvalidTask);
  EXPECT_EQ(r.error, "task: planner.sample_rate: expected a number > 0, found -5.0") << r.error;
  EXPECT_TRUE(r.plan.samples.empty());
  EXPECT_FALSE(r.model);  // refused before any search
  t = baton();
  t.grasp_size = 3;  // three of three fingers: nothing is left to regrasp with
  const PlanTaskResult r3 = plan_task(t);
  EXPECT_FALSE(r3.ok);
  EXPECT_EQ(r3.error.rfind("task: hand.fingers: a regrasp needs a free finger", 0), 0u) << r3.error;
}

// planner.measure = "time_normalised": the plan carries both values at every sample, passes the
// verifier (which recomputes both), embeds the setting, and the search ranks grasps by the other
// value: on this task it picks another sequence than the raw measure does.
TEST(PlanApi, TimeNormalisedMeasureIsPlannedVerifiedAndChangesTheChoice) {
  Task raw = io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_small.json");
  Task norm = raw;
  norm.planner.measure = MeasureScale::TimeNormalised;
  (void)seed_ompl(raw.planner.seed);
  const PlanTaskResult a = plan_task(raw);
  const PlanTaskResult b = plan_task(norm);
  ASSERT_TRUE(a.ok) << a.error;
  ASSERT_TRUE(b.ok) << b.error;
  EXPECT_TRUE(verify_plan(b.plan).ok());
  EXPECT_EQ(io::parse_task(b.plan.task).planner.measure, MeasureScale::TimeNormalised);
  for (const PlanSample& s : b.plan.samples) {
    ASSERT_TRUE(s.mu_T_normalised.has_value());
    EXPECT_GT(*s.mu_T_normalised, 0.0);
    EXPECT_LE(*s.mu_T_normalised, 1.0);
  }
  ASSERT_FALSE(a.plan.samples.empty());
  EXPECT_TRUE(a.plan.samples.front().mu_T_normalised.has_value());  // reported by a raw plan too
  std::vector<std::vector<std::string>> fa, fb;
  for (const PlanPhase& p : a.plan.phases) fa.push_back(p.fingers);
  for (const PlanPhase& p : b.plan.phases) fb.push_back(p.fingers);
  EXPECT_NE(fa, fb);
}

// A transit's pieces last at least 3 samples (planner/transit.hpp), so the sample rate bounds how
// quick a regrasp can be: the small baton task (switches 0.2 s apart, transits of about 0.1 s)
// plans at its 200 Hz, and at 100 Hz it is infeasible, with candidates refused as "transit too
// short" and a line that says what would widen it.
TEST(PlanApi, QuickRegraspsNeedASampleRateThatRepresentsTheirTransits) {
  Task fine = io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_small.json");
  ASSERT_EQ(fine.planner.sample_rate, 200.0);
  Task coarse = fine;
  coarse.planner.sample_rate = 100.0;
  (void)seed_ompl(fine.planner.seed);
  const PlanTaskResult a = plan_task(fine);
  ASSERT_TRUE(a.ok) << a.error;
  EXPECT_TRUE(verify_plan(a.plan).ok());
  const PlanTaskResult b = plan_task(coarse);
  EXPECT_FALSE(b.ok);
  EXPECT_EQ(b.status, SequenceStatus::Infeasible) << b.error;
  EXPECT_NE(b.error.find("transit too short"), std::string::npos) << b.error;
  EXPECT_NE(b.error.find("a longer motion.duration or a higher planner.sample_rate (transit pieces last at least 3 samples)"),
            std::string::npos)
      << b.error;
  EXPECT_EQ(b.error.find('\n'), std::string::npos);
}

// A task the lattice admits no sequence for says so in its status as well as its message (the
// suite's box with no inserted regrasps; tests/planner/test_suite.cpp confirms it by enumeration).
TEST(PlanApi, AnInfeasibleTaskHasTheInfeasibleStatus) {
  const Task t = io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/suite/box_no_extra_regrasps_ccw_180.json");
  (void)seed_ompl(t.planner.seed);
  const PlanTaskResult r = plan_task(t);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.status, SequenceStatus::Infeasible) << r.error;
  EXPECT_EQ(r.error.rfind("plan: infeasible", 0), 0u) << r.error;
}

// The seed is honoured on every call: the baton planned, then another task with another seed,
// then the baton again, in one process, gives the same plan twice (each call seeds OMPL with its
// task's planner.seed; before, the first seed of the process held for every later call).
TEST(PlanApi, EveryCallHonoursItsTasksSeed) {
  const Task baton_task = baton();
  Task other = io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/suite/box_heavy_ccw_120.json");
  other.planner.seed = 12345;
  const PlanTaskResult first = plan_task(baton_task);
  ASSERT_TRUE(first.ok) << first.error;
  const PlanTaskResult between = plan_task(other);
  ASSERT_TRUE(between.ok) << between.error;
  const PlanTaskResult again = plan_task(baton_task);
  ASSERT_TRUE(again.ok) << again.error;
  EXPECT_EQ(io::plan_to_json(first.plan).dump(), io::plan_to_json(again.plan).dump());
  EXPECT_EQ(first.sequence.cost, again.sequence.cost);
}

}  // namespace
}  // namespace regrasp::planner
