// regrasp plan from the command line: failures are one line with a non-zero exit and no file.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {

const std::string kBin = std::string(REGRASP_BINARY_DIR) + "/bin/regrasp";
const std::string kData = std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/";

int run(const std::string& args, std::string& err) {
  const std::string errfile = std::string(::testing::TempDir()) + "plan_cli_err.txt";
  const int rc = std::system((kBin + " " + args + " > /dev/null 2> " + errfile).c_str());
  std::ifstream in(errfile);
  std::stringstream ss;
  ss << in.rdbuf();
  err = ss.str();
  return rc;
}

bool exists(const std::string& f) { return std::ifstream(f).good(); }

TEST(PlanCli, UnreachableTaskFailsWithOneLineAndNoFile) {
  const std::string out = std::string(::testing::TempDir()) + "unreachable_plan.json";
  std::remove(out.c_str());
  std::string err;
  EXPECT_NE(run("plan " + kData + "unreachable.json -o " + out, err), 0);
  EXPECT_FALSE(exists(out));
  EXPECT_EQ(err.rfind("regrasp: plan: infeasible", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

TEST(PlanCli, BadTaskNamesTheJsonPath) {
  const std::string task = std::string(::testing::TempDir()) + "bad_task.json";
  {
    std::ifstream in(kData + "three_finger_two_switch.json");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string s = ss.str();
    const auto pos = s.find("\"duration\"");
    s.insert(pos, "\"durration\": 1, ");
    std::ofstream(task) << s;
  }
  const std::string out = std::string(::testing::TempDir()) + "bad_plan.json";
  std::remove(out.c_str());
  std::string err;
  EXPECT_NE(run("plan " + task + " -o " + out, err), 0);
  EXPECT_FALSE(exists(out));
  EXPECT_NE(err.find("regrasp: motion"), std::string::npos) << err;
  EXPECT_NE(err.find("durration"), std::string::npos) << err;
}

}  // namespace
