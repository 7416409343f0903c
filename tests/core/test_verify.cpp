// verify_plan on a Task and a Plan in memory (core/verify.hpp): the same report as the Plan-only
// version on the shipped plan fixtures (tests/data/plans/) and on tampered copies of them, without
// reading plan.task; a task that does not match the plan gives failing checks or a clear error.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/verify.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using regrasp::Plan;
using regrasp::Task;
using regrasp::VerifyReport;
using regrasp::io::Json;

namespace {

const std::string kPlans = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans";
const std::string kFixture = kPlans + "/peg_regrasp.plan.json";

std::vector<std::string> fixtures() {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(kPlans))
    if (e.path().filename().string().find(".plan.json") != std::string::npos) files.push_back(e.path().string());
  return files;
}

const regrasp::CheckResult& check(const VerifyReport& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return c;
  throw std::runtime_error("no check " + name);
}

// Both versions on `plan`: the same report, as JSON and as text.
void expect_same_reports(const Plan& plan, const std::string& what) {
  const Task task = regrasp::io::parse_task(plan.task);
  const VerifyReport from_plan = regrasp::verify_plan(plan);
  const VerifyReport from_task = regrasp::verify_plan(task, plan);
  EXPECT_EQ(regrasp::report_to_json(from_task).dump(), regrasp::report_to_json(from_plan).dump()) << what;
  EXPECT_EQ(regrasp::format_report(from_task), regrasp::format_report(from_plan)) << what;
}

// The fixture's task document, edited, as a Task.
Task edited_task(const std::function<void(Json&)>& edit) {
  Json doc = regrasp::io::plan_to_json(regrasp::io::read_plan_file(kFixture))["task"];
  edit(doc);
  return regrasp::io::parse_task(doc);
}

}  // namespace

TEST(VerifyTask, EqualsThePlanOnlyVersionOnEveryFixture) {
  const std::vector<std::string> files = fixtures();
  ASSERT_FALSE(files.empty());
  for (const std::string& f : files) {
    const Plan plan = regrasp::io::read_plan_file(f);
    expect_same_reports(plan, f);
    EXPECT_TRUE(regrasp::verify_plan(regrasp::io::parse_task(plan.task), plan).ok()) << f;
  }
}

// Failing reports too: the listed violations, their order and the counts beyond the cap agree.
TEST(VerifyTask, EqualsThePlanOnlyVersionOnTamperedCopies) {
  const Plan good = regrasp::io::read_plan_file(kFixture);
  const std::vector<std::pair<const char*, std::function<void(Plan&)>>> cases = {
      {"every mu_T doubled", [](Plan& p) { for (auto& s : p.samples) s.mu_T *= 2.0; }},
      {"shifted joint angle", [](Plan& p) { p.samples[10].q[0] += 1e-3; }},
      {"force outside its cone", [](Plan& p) { p.samples[20].contact_forces[0].force << 5.0, 10.0; }},
      {"reordered time", [](Plan& p) { std::swap(p.samples[5].t, p.samples[6].t); }},
      {"event off the boundary", [](Plan& p) { p.events[0].t -= 0.02; p.events[0].phi_deg += 3.0; }},
      {"contact moved", [](Plan& p) { p.phases[1].contacts[1] << -0.45, 0.85; }},
      {"force dropped", [](Plan& p) { p.samples[50].contact_forces.pop_back(); }},
      // A listed time-normalised value is checked too (the fixture lists none).
      {"wrong mu_T_normalised", [](Plan& p) { p.samples[30].mu_T_normalised = 0.5; }},
  };
  for (const auto& [what, edit] : cases) {
    Plan p = good;
    edit(p);
    ASSERT_FALSE(regrasp::verify_plan(p).ok()) << what;
    expect_same_reports(p, what);
  }
}

// plan.task is not read: without it the Plan-only version cannot verify, the Task version gives
// the same report as before.
TEST(VerifyTask, DoesNotReadTheEmbeddedTask) {
  const Plan plan = regrasp::io::read_plan_file(kFixture);
  const Task task = regrasp::io::parse_task(plan.task);
  Plan bare = plan;
  bare.task = Json::object();
  EXPECT_THROW((void)regrasp::verify_plan(bare), regrasp::io::InputError);
  EXPECT_EQ(regrasp::report_to_json(regrasp::verify_plan(task, bare)).dump(),
            regrasp::report_to_json(regrasp::verify_plan(plan)).dump());
}

// Another hand with more joints: one `schedule` violation naming the joint counts, nothing else
// evaluated.
TEST(VerifyTask, AnotherHandFailsTheScheduleCheck) {
  const Plan plan = regrasp::io::read_plan_file(kFixture);
  const Task four = edited_task([](Json& t) {
    Json f4 = t["hand"]["fingers"][2];
    f4["name"] = "f4";
    f4["base"] = {1.7, 2.1};
    t["hand"]["fingers"].push_back(f4);
  });
  const VerifyReport r = regrasp::verify_plan(four, plan);
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.violations(), 1);
  ASSERT_EQ(check(r, "schedule").listed.size(), 1u);
  EXPECT_EQ(check(r, "schedule").listed[0].message, "joint_names has 6 entries, the task's hand 8 joints");
  for (const auto& c : r.checks)
    if (c.name != "schedule") EXPECT_EQ(c.evaluated, 0) << c.name;
}

// The same joint count with other finger names: the names, the phases' and events' fingers and
// the contact forces are violations; the samples cannot be resolved, nothing crashes.
TEST(VerifyTask, RenamedFingersFailWithoutACrash) {
  const Plan plan = regrasp::io::read_plan_file(kFixture);
  const Task renamed = edited_task([](Json& t) {
    t["hand"]["fingers"][0]["name"] = "thumb";
    t["initial_fingers"] = {"thumb", "f2"};
  });
  const VerifyReport r = regrasp::verify_plan(renamed, plan);
  EXPECT_FALSE(r.ok());
  EXPECT_GT(check(r, "schedule").violations, 0);
  EXPECT_EQ(check(r, "schedule").listed.at(0).message, "joint_names[0] is \"f1/q1\", expected \"thumb/q1\"");
}

// The same hand moved: the kinematics, the dynamics and the measure no longer match the samples.
TEST(VerifyTask, AnotherHandGeometryFailsTheKinematicChecks) {
  const Plan plan = regrasp::io::read_plan_file(kFixture);
  const Task moved = edited_task([](Json& t) { t["hand"]["fingers"][1]["base"] = {0.6, 0.0}; });
  const VerifyReport r = regrasp::verify_plan(moved, plan);
  EXPECT_FALSE(r.ok());
  for (const char* name : {"fingertip", "ik_branch", "boundary", "mu_T"})
    EXPECT_GT(check(r, name).violations, 0) << name;
  EXPECT_EQ(check(r, "time").violations, 0);
  EXPECT_EQ(check(r, "schedule").violations, 0);
}

// A task of another dimension cannot describe the plan's poses, contacts and forces: an error,
// before anything is checked.
TEST(VerifyTask, AnotherDimensionIsAClearError) {
  const Plan plan = regrasp::io::read_plan_file(kFixture);
  Task task = regrasp::io::parse_task(plan.task);
  task.scene.dimension = 3;
  try {
    (void)regrasp::verify_plan(task, plan);
    ADD_FAILURE() << "a spatial task verified a planar plan";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "verify_plan: the task has dimension 3, the plan 2");
  }
}
