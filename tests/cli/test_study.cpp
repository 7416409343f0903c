// The scale-out recipe (tools/study, tools/study_job, tools/study_merge; README "Studies"): two
// suite tasks times two seeds run as independent jobs with GNU parallel, two at a time. The table
// has one row per job; the jobs' files do not depend on how they were run (each job rerun alone,
// one at a time, writes the same plan byte for byte and the same trials), and the merge of the
// same files copied elsewhere gives the same table.
#include "cli_runner.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using regrasp::test::read_text;
using regrasp::test::run_shell;
using regrasp::test::ScratchDir;

namespace {

const std::string kSource = REGRASP_SOURCE_DIR;

std::string q(const std::string& s) { return "'" + s + "'"; }

// The trials report without its wall times.
nlohmann::json trials_of(const std::string& file) {
  nlohmann::json j = nlohmann::json::parse(read_text(file));
  j.erase("wall_seconds");
  j["nominal"].erase("wall_seconds");
  for (auto& t : j["trial_results"]) t.erase("wall_seconds");
  return j;
}

}  // namespace

TEST(Study, GnuParallelRecipeOnTwoSuiteTasks) {
  ScratchDir dir;
  const std::string out = dir.file("study"), alone = dir.file("alone"), copy = dir.file("copy");
  const std::string tasks = q(kSource + "/tasks/suite/box_heavy_ccw_120.json") + " " +
                            q(kSource + "/tasks/suite/box_thick_ccw_90_one_switch.json");
  const std::string env = "REGRASP=" + q(regrasp::test::kRegraspExe) + " ";
  ASSERT_EQ(run_shell(env + q(kSource + "/tools/study") + " -j 2 --trials 4 --seeds '1 2' --out " + q(out) + " " + tasks + " > " +
               q(dir.file("table.txt")) + " 2>&1"),
            0)
      << read_text(dir.file("table.txt"));
  const std::string table = read_text(out + "/study.md");
  EXPECT_NE(read_text(dir.file("table.txt")).find(table), std::string::npos);
  int rows = 0;
  for (const char* job : {"box_heavy_ccw_120.s1", "box_heavy_ccw_120.s2", "box_thick_ccw_90_one_switch.s1",
                          "box_thick_ccw_90_one_switch.s2"}) {
    const auto at = table.find(std::string("| ") + job + " | yes |");
    EXPECT_NE(at, std::string::npos) << job << "\n" << table;
    if (at != std::string::npos) {
      ++rows;
      EXPECT_NE(table.find(" / 4 |", at), std::string::npos) << job;
    }
    // Rerun alone: the same plan, byte for byte, and the same trials.
    ASSERT_EQ(run_shell(env + q(kSource + "/tools/study_job") + " " +
                 q(kSource + "/tasks/suite/" + std::string(job).substr(0, std::string(job).rfind('.')) + ".json") + " " +
                 std::string(job).substr(std::string(job).rfind(".s") + 2) + " " + q(alone) + " 4 > /dev/null"),
              0);
    EXPECT_EQ(read_text(alone + "/" + job + ".plan.json"), read_text(out + "/" + job + ".plan.json")) << job;
    EXPECT_EQ(trials_of(alone + "/" + job + ".trials.json"), trials_of(out + "/" + job + ".trials.json")) << job;
  }
  EXPECT_EQ(rows, 4);
  // Seeds differ: the two seeds' trials draw different worlds.
  EXPECT_NE(trials_of(out + "/box_heavy_ccw_120.s1.trials.json")["trial_results"],
            trials_of(out + "/box_heavy_ccw_120.s2.trials.json")["trial_results"]);
  // Merged elsewhere (results copied from several machines): the same table.
  fs::create_directories(copy);
  for (const auto& e : fs::directory_iterator(out))
    if (e.path().filename() != "study.md") fs::copy_file(e.path(), copy + "/" + e.path().filename().string());
  ASSERT_EQ(run_shell(q(kSource + "/tools/study_merge") + " " + q(copy) + " > /dev/null"), 0);
  EXPECT_EQ(read_text(copy + "/study.md"), table);
  // Usage errors.
  EXPECT_EQ(run_shell(q(kSource + "/tools/study_job") + " only-one-arg 2> /dev/null"), 2);
  EXPECT_EQ(run_shell(env + q(kSource + "/tools/study_job") + " " + q(kSource + "/tasks/suite/box_heavy_ccw_120.json") +
               " x " + q(alone) + " 2> /dev/null"),
            2);
  EXPECT_EQ(run_shell(q(kSource + "/tools/study_merge") + " " + q(dir.file("none")) + " 2> /dev/null"), 2);
}
