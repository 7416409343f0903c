// `regrasp optimize` and `regrasp map`: output and the one-line errors on bad input.
#include "cli_runner.hpp"

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

namespace regrasp::test {
namespace {

const std::string kPeg = std::string(REGRASP_SOURCE_DIR) + "/tasks/peg_in_hole.json";

nlohmann::json peg_json() { return nlohmann::json::parse(read_text(kPeg)); }

CommandResult optimize_doc(const nlohmann::json& doc, const ScratchDir& dir) {
  const std::string file = dir.file("in.json");
  std::ofstream(file) << doc.dump(1);
  return run_regrasp("optimize '" + file + "'");
}

void expect_one_line_error(const CommandResult& r, const std::string& needle) {
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(r.out.empty()) << r.out;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.rfind("regrasp: ", 0), 0u) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
}

TEST(OptimizeCli, PegInHolePrintsTheBestGrasp) {
  const CommandResult r = run_regrasp("optimize '" + kPeg + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_EQ(out["status"], "solved");
  EXPECT_GT(out["mu_T"].get<double>(), 0.154);
  ASSERT_EQ(out["contacts"].size(), 2u);
  EXPECT_EQ(out["contacts"][0]["finger"], "left");
  EXPECT_EQ(out["contacts"][0]["face"], "left");
  EXPECT_EQ(out["contacts"][1]["face"], "right");
  for (const char* key : {"pose", "internal_force", "epsilon", "ipopt_status", "evaluations", "starts", "torques"})
    EXPECT_TRUE(out.contains(key)) << key;
  EXPECT_GT(out["epsilon"].get<double>(), 0.0);
  EXPECT_EQ(out["pose"][0], 0.0);  // x and phi are not free
  EXPECT_EQ(out["pose"][2], 0.0);
}

TEST(OptimizeCli, MalformedFreeSpec) {
  ScratchDir dir;
  nlohmann::json doc = peg_json();
  doc["contacts"][0]["point"] = "loose";
  expect_one_line_error(optimize_doc(doc, dir), "contacts[0].point");
  doc = peg_json();
  doc["contacts"][1]["faces"] = {"right", "sideways"};
  expect_one_line_error(optimize_doc(doc, dir), "contacts[1].faces[1]: unknown face \"sideways\"");
  doc = peg_json();
  doc["contacts"][1] = {{"finger", "right"}, {"point", {0.5, 0.0}}, {"faces", {"right"}}};
  expect_one_line_error(optimize_doc(doc, dir), "contacts[1].faces");
  doc = peg_json();
  doc["free_pose"][0]["component"] = "w";
  expect_one_line_error(optimize_doc(doc, dir), "free_pose[0].component");
  doc = peg_json();
  doc["free_pose"][0]["lo"] = 5.0;
  expect_one_line_error(optimize_doc(doc, dir), "free_pose[0]: expected lo < hi");
  doc = peg_json();
  doc["measure"] = "normalised";
  expect_one_line_error(optimize_doc(doc, dir), "measure: expected \"raw\" or \"time_normalised\"");
  doc = peg_json();
  doc["measure"] = "time_normalised";
  doc["gravity"] = {0.0, 0.0};
  expect_one_line_error(optimize_doc(doc, dir), "measure: the time-normalised measure needs gravity");
}

TEST(OptimizeCli, UnknownFieldsAreRejectedWithTheirPath) {
  ScratchDir dir;
  nlohmann::json doc = peg_json();
  doc["contacts"][0]["side"] = "left";
  expect_one_line_error(optimize_doc(doc, dir), "contacts[0]");
  doc = peg_json();
  doc["feasibility"] = {{"min_epsilonn", 0.1}};
  expect_one_line_error(optimize_doc(doc, dir), "feasibility");
  doc = peg_json();
  doc["free_pose"][0]["bounds"] = {0, 1};
  expect_one_line_error(optimize_doc(doc, dir), "free_pose[0]");
  doc = peg_json();
  doc["map"]["y_t"]["step"] = 0.1;
  expect_one_line_error(optimize_doc(doc, dir), "map.y_t");
  doc = peg_json();
  doc["optimiser"] = {{"starts", 2}};
  expect_one_line_error(optimize_doc(doc, dir), "optimiser");
}

TEST(OptimizeCli, InfeasibleProblemExitsNonZeroWithTheCause) {
  ScratchDir dir;
  nlohmann::json doc = peg_json();
  doc["object"]["friction"] = 0.01;
  expect_one_line_error(optimize_doc(doc, dir), "infeasible");
}

TEST(MapCli, WritesCsvAndFigures) {
  ScratchDir dir;
  const CommandResult r = run_regrasp("map '" + kPeg + "' --count 40 --out '" + dir.file("out") + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const std::string csv = read_text(dir.file("out/map.csv"));
  EXPECT_EQ(csv.rfind("y_t,y_c,mu_T,feasible\n", 0), 0u);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 1 + 40 * 40);
  EXPECT_EQ(csv.find("nan"), std::string::npos);
  EXPECT_EQ(csv.find("inf"), std::string::npos);
  // The last y_t row (2.0: stretched fingers) is singular: empty mu_T, feasible 0.
  EXPECT_NE(csv.find("\n2,-0.97763932,,0\n"), std::string::npos);
  for (const char* f : {"map.png", "map.svg", "grasp.png", "grasp.svg"})
    EXPECT_GT(std::filesystem::file_size(dir.file(std::string("out/") + f)), 1000u) << f;
  const nlohmann::json out = nlohmann::json::parse(r.out);
  EXPECT_GT(out["best"]["y_c"].get<double>(), 0.0);
}

}  // namespace
}  // namespace regrasp::test
