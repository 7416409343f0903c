// The task suite (tasks/suite/*.json), one test case per file, planned in-process as
// `regrasp plan` does (seed_ompl with the task's seed; each ctest case runs in its own process).
//
// A task that plans must give a plan the verifier (core/verify.hpp) passes without a violation,
// and that plan must survive the plan writer and reader unchanged (core/io/plan_io.hpp); the
// re-read plan is what gets verified, and then replayed in MuJoCo (planner/physics.hpp), where
// it must pass the physics check with the default controller. A task that does not plan must
// say why in one line; it is reported as skipped with that line (ctest lists it), not failed:
// which of these tasks the planner solves is the planner's business, not the suite's. But a task
// it calls infeasible is checked by exhaustive enumeration on both lattices it searched (the
// task's switches; the inserted regrasps would multiply the work by the ways to insert them),
// and for a task whose elbows are "auto", with every assignment of them.
//
// Label `long` (tests/CMakeLists.txt): `tools/test` runs it, `tools/test --sanitize` does not.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/verify.hpp"
#include "planner/physics.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace regrasp::planner {
namespace {

namespace fs = std::filesystem;

const fs::path& suite_dir() {
  static const fs::path dir = fs::path(REGRASP_SOURCE_DIR) / "tasks" / "suite";
  return dir;
}

// The suite's file names without ".json", sorted.
std::vector<std::string> suite_tasks() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(suite_dir(), ec))
    if (e.is_regular_file() && e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

// GoogleTest names may hold only letters, digits and '_'.
std::string case_name(const testing::TestParamInfo<std::string>& info) {
  std::string s = info.param;
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return s;
}

class SuiteTask : public testing::TestWithParam<std::string> {};

TEST(SuiteDirectory, HasTheTasks) { EXPECT_GE(suite_tasks().size(), 16u) << suite_dir(); }

TEST_P(SuiteTask, PlansVerifiesAndRoundTrips) {
  const fs::path file = suite_dir() / (GetParam() + ".json");
  std::ifstream in(file);
  ASSERT_TRUE(in) << file;
  const nlohmann::json doc = nlohmann::json::parse(in);
  ASSERT_TRUE(doc.contains("description") && doc["description"].is_string() &&
              !doc["description"].get<std::string>().empty())
      << "every suite task says what it tests";
  const Task task = io::parse_task(doc);  // a suite task is a valid task file
  (void)seed_ompl(task.planner.seed);

  const PlanTaskResult r = plan_task(task, doc);
  if (!r.ok) {
    ASSERT_FALSE(r.error.empty()) << "a task that does not plan must say why";
    EXPECT_EQ(r.error.find('\n'), std::string::npos) << "the reason is one line: " << r.error;
    if (r.error.rfind("plan: infeasible", 0) == 0) {
      // A claim of infeasibility, checked by another method: exhaustive enumeration of every
      // sequence (enumerate_sequences, no continuation analysis, no sampling) on the task's
      // lattice and on the finer one, with the task's own switches, finds none either.
      // With "elbow": "auto", on every assignment of the free elbows (each written out here).
      EXPECT_EQ(r.transit_repairs, 0) << "a claim after transit repairs rests on the transit planner too";
      std::vector<int> free;
      for (std::size_t i = 0; i < task.scene.fingers.size(); ++i)
        if (task.scene.fingers[i].elbow_auto) free.push_back(static_cast<int>(i));
      for (unsigned mask = 0; mask < (1U << free.size()); ++mask) {
        Task variant = task;
        for (std::size_t k = 0; k < free.size(); ++k) {
          Finger& f = variant.scene.fingers[static_cast<std::size_t>(free[k])];
          f.elbow = (mask >> k) & 1U ? -1 : 1;
          f.elbow_auto = false;
        }
        for (const int cells : {task.planner.cells_per_face, 2 * task.planner.cells_per_face}) {
          if (cells > 64) continue;  // the finest lattice plan_task searches
          Task t = variant;
          t.planner.cells_per_face = cells;
          auto model = std::make_shared<SequenceModel>(t, sequence_options(t), place_at_cell_centres);
          const SequenceResult e = enumerate_sequences(model);
          EXPECT_EQ(e.status, SequenceStatus::Infeasible)
              << cells << " cells per face, elbow assignment " << mask << ": " << e.message;
        }
      }
    }
    RecordProperty("does_not_plan", r.error);
    GTEST_SKIP() << "does not plan: " << r.error;
  }

  ASSERT_NO_THROW(io::validate_plan(r.plan));
  const nlohmann::json written = io::plan_to_json(r.plan);

  // Through a file, as `regrasp plan -o` and `regrasp replay` exchange it.
  const fs::path tmp = fs::temp_directory_path() / ("regrasp_suite_" + GetParam() + ".plan.json");
  io::write_plan_file(r.plan, tmp.string());
  const Plan reread = io::read_plan_file(tmp.string());
  fs::remove(tmp);
  EXPECT_EQ(io::plan_to_json(reread), written) << "the plan changes through the writer and reader";
  EXPECT_EQ(io::plan_to_json(io::plan_from_json(written)), written);

  const VerifyReport report = verify_plan(reread);
  EXPECT_TRUE(report.ok()) << format_report(report);
  EXPECT_EQ(verify_plan(r.plan).violations(), report.violations());

  // And it holds the object in physics (MuJoCo, the default object controller, the nominal
  // world): what the plan is for, and what the verifier's model alone does not show (a transit
  // too quick for the plan's sample rate verified but struck the object; planner/transit.hpp).
  const PhysicsReport physics = simulate_plan(reread);
  EXPECT_TRUE(physics.ok()) << format_physics_report(physics);
  std::cout << GetParam() << ": " << r.plan.events.size() << " regrasps, min mu_T " << r.plan.summary.min_mu_T
            << ", " << r.plan.samples.size() << " samples\n";
}

INSTANTIATE_TEST_SUITE_P(Suite, SuiteTask, testing::ValuesIn(suite_tasks()), case_name);
GTEST_ALLOW_UNINSTANTIATED_PARAMETERIZED_TEST(SuiteTask);

}  // namespace
}  // namespace regrasp::planner
