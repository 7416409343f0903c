// The physics replay of a Task and a Plan in memory (planner/physics.hpp, "A plan and its task").
//
// The Task form gives the Plan-only form's report, MJCF and model terms on the shipped plan
// without reading the plan's embedded task (it is replaced by a non-task here), uses the task it
// is given, and refuses a task whose hand is not the plan's with one line naming the joint.
// Fast: two replays of the example plan (well under a second in Release).
#include "core/io/json_reader.hpp"
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "fixtures.hpp"
#include "planner/physics.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <functional>
#include <string>

using namespace regrasp;
using namespace regrasp::planner;

namespace {

const Plan& peg_plan() {
  static const Plan p = io::read_plan_file(test::source_path("tests/data/plans/peg_regrasp.plan.json"));
  return p;
}

// The plan with its embedded task replaced by something that is no task.
Plan without_its_task(Plan plan) {
  plan.task = "not a task";
  return plan;
}

// The report as JSON without its one wall-clock figure.
nlohmann::json timeless(const PhysicsReport& r) {
  nlohmann::json j = physics_report_to_json(r);
  j.erase("wall_seconds");
  return j;
}

// The message of the PhysicsError that f throws ("" when it throws none).
std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const PhysicsError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(PhysicsApi, TaskAndPlanReplayAsThePlanAlone) {
  const Plan& plan = peg_plan();
  const Task task = io::parse_task(plan.task);
  const Plan bare = without_its_task(plan);
  EXPECT_THROW((void)simulate_plan(bare), io::InputError);  // the Plan-only form parses plan.task

  const nlohmann::json alone = timeless(simulate_plan(plan)), with_task = timeless(simulate_plan(task, bare));
  EXPECT_TRUE(alone.at("ok").get<bool>());
  EXPECT_EQ(alone.at("steps").get<long>(), 4000);
  EXPECT_EQ(with_task, alone);

  EXPECT_EQ(build_mjcf(task, bare), build_mjcf(plan));
  for (int k : {0, static_cast<int>(plan.samples.size()) - 1}) {
    const PhysicsModelTerms a = model_terms(plan, k), b = model_terms(task, bare, k);
    EXPECT_EQ(a.M, b.M) << k;
    EXPECT_EQ(a.bias, b.bias) << k;
    EXPECT_EQ(a.tips, b.tips) << k;
    EXPECT_EQ(a.object_mass, b.object_mass) << k;
    EXPECT_EQ(a.object_inertia, b.object_inertia) << k;
  }

  // The task given is the one modelled: another friction coefficient and mass reach the MJCF.
  Task other = task;
  other.scene.object.friction = 0.25;
  other.scene.object.mass = 2.5;
  const std::string xml = build_mjcf(other, bare);
  EXPECT_NE(xml.find("friction=\"0.25 0 0\""), std::string::npos);
  EXPECT_EQ(model_terms(other, bare, 0).object_mass, 2.5);
}

// A task whose hand is not the plan's: a finger fewer, a finger more, a finger renamed. Each call
// refuses it before anything is built.
TEST(PhysicsApi, ATaskOfAnotherHandIsRefused) {
  const Plan& plan = peg_plan();
  const Task task = io::parse_task(plan.task);
  ASSERT_EQ(task.scene.fingers.size(), 3u);
  ASSERT_EQ(task.scene.fingers[2].name, "f3");

  Task fewer = task;
  fewer.scene.fingers.pop_back();
  Task more = task;
  more.scene.fingers.push_back(task.scene.fingers[0]);
  more.scene.fingers.back().name = "f4";
  Task renamed = task;
  renamed.scene.fingers[0].name = "thumb";
  const std::pair<const Task*, std::string> cases[] = {
      {&fewer, "physics: plan joint f3/q1 is not in the task's hand"},
      {&more, "physics: the plan has no joint f4/q1"},
      {&renamed, "physics: the plan has no joint thumb/q1"}};
  for (const auto& [t, expected] : cases) {
    EXPECT_EQ(refusal([&] { (void)simulate_plan(*t, plan); }), expected);
    EXPECT_EQ(refusal([&] { (void)build_mjcf(*t, plan); }), expected);
    EXPECT_EQ(refusal([&] { (void)model_terms(*t, plan, 0); }), expected);
  }

  // A spatial task is no planar plan's.
  Task spatial = task;
  spatial.scene.dimension = 3;
  EXPECT_EQ(refusal([&] { (void)simulate_plan(spatial, plan); }), "physics replay supports planar plans only");

  // The plan's own consistency with the hand: a sample short of a joint, a phase of another finger.
  Plan short_sample = plan;
  short_sample.samples[3].tau.conservativeResize(short_sample.samples[3].tau.size() - 1);
  EXPECT_EQ(refusal([&] { (void)simulate_plan(task, short_sample); }),
            "physics: sample 3 lacks q, qd or tau of the plan's 6 joints");
  Plan stranger = plan;
  stranger.phases[0].fingers[0] = "f9";
  EXPECT_EQ(refusal([&] { (void)simulate_plan(task, stranger); }), "physics: unknown finger f9 in phases");
}
