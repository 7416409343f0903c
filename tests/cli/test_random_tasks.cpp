// tools/random_tasks (README "Task suite"): the same seeds write the same files, every file is a
// valid task file (the strict reader accepts it) with a description and "auto" elbows, and bad
// arguments fail without writing.
#include "cli_runner.hpp"

#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace fs = std::filesystem;
using regrasp::test::read_text;
using regrasp::test::run_shell;
using regrasp::test::ScratchDir;

namespace {

const std::string kTool = std::string(REGRASP_SOURCE_DIR) + "/tools/random_tasks";

TEST(RandomTasks, AreValidTasksAndTheSameForTheSameSeeds) {
  ScratchDir dir;
  const std::string a = dir.file("a"), b = dir.file("b");
  ASSERT_EQ(run_shell("'" + kTool + "' '" + a + "' --first 5 --count 12 > /dev/null"), 0);
  ASSERT_EQ(run_shell("'" + kTool + "' '" + b + "' --first 11 --count 6 --time-limit 30 > /dev/null"), 0);
  int files = 0;
  for (int i = 5; i < 17; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "random_%03d.json", i);
    const std::string path = a + "/" + name;
    ASSERT_TRUE(fs::exists(path)) << path;
    ++files;
    regrasp::Task task;
    ASSERT_NO_THROW(task = regrasp::io::read_task_file(path)) << path;
    EXPECT_EQ(task.planner.time_limit, 90.0);
    EXPECT_GE(task.scene.fingers.size(), 3u);
    for (const auto& f : task.scene.fingers) EXPECT_TRUE(f.elbow_auto) << path;
    EXPECT_NE(read_text(path).find("\"description\": \"Random task " + std::to_string(i) + " "), std::string::npos);
    if (i >= 11) {
      // The other run drew the same task; only the time limit it was given differs.
      std::string other = read_text(b + "/" + name), mine = read_text(path);
      const auto at = mine.find("\"time_limit\": 90.0"), at_other = other.find("\"time_limit\": 30.0");
      ASSERT_NE(at, std::string::npos);
      ASSERT_NE(at_other, std::string::npos);
      EXPECT_EQ(mine.substr(0, at), other.substr(0, at_other)) << name;
    }
  }
  EXPECT_EQ(files, 12);
  EXPECT_FALSE(fs::exists(b + "/random_010.json"));
}

TEST(RandomTasks, BadArgumentsFailAndWriteNothing) {
  ScratchDir dir;
  const std::string out = dir.file("none");
  EXPECT_NE(run_shell("'" + kTool + "' '" + out + "' --count 0 2> /dev/null"), 0);
  EXPECT_NE(run_shell("'" + kTool + "' '" + out + "' --time-limit -1 2> /dev/null"), 0);
  EXPECT_NE(run_shell("'" + kTool + "' '" + out + "' --count x 2> /dev/null"), 0);
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
