// regrasp plan from the command line: failures are one line with a non-zero exit and no file.
#include "cli/cli_runner.hpp"

#include <nlohmann/json.hpp>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

namespace {
using namespace regrasp::test;

const std::string kData = std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/";

// Each call captures stderr in a scratch directory of its own (a shared file under TempDir()
// was overwritten by another PlanCli test running at the same time under ctest -j).
int run(const std::string& args, std::string& err) {
  const CommandResult r = run_regrasp(args);
  err = r.err;
  return r.code;
}

bool exists(const std::string& f) { return std::ifstream(f).good(); }

const std::string kBatonTask = std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json";
// The baton twirl's earlier geometry, whose last grasp only stiff servos hold.
const std::string kStiffBatonTask = std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json";

TEST(PlanCli, BatonTwirlPlansAndEveryRegraspRaisesMu) {
  ScratchDir dir;
  const std::string out = dir.file("baton.plan.json");
  const CommandResult r = run_regrasp("plan '" + kBatonTask + "' -o '" + out + "'");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const nlohmann::json plan = nlohmann::json::parse(read_text(out));
  ASSERT_EQ(plan["events"].size(), 3u);
  const double switches[] = {30.0, 80.0, 145.0};
  for (std::size_t k = 0; k < 3; ++k) {
    const auto& e = plan["events"][k];
    EXPECT_NEAR(e["phi_deg"].get<double>(), switches[k], 1e-9);
    // The paper's claim (Fig. 8(b)): mu_T just after each regrasp exceeds mu_T just before it.
    EXPECT_GT(e["mu_T_after"].get<double>(), e["mu_T_before"].get<double>()) << "switch at " << switches[k];
    EXPECT_NE(e["release"], e["regrasp"]);
  }
  EXPECT_EQ(plan["phases"].size(), 4u);
  EXPECT_FALSE(plan["summary"]["planner"]["time_capped"].get<bool>());
  EXPECT_EQ(plan["summary"]["planner"]["sequence"], "RRTstar");
  EXPECT_GT(plan["summary"]["min_mu_T"].get<double>(), 0.0);
  // 100 Hz over 3 s, both ends included.
  EXPECT_EQ(plan["samples"].size(), 301u);
}

TEST(PlanCli, SameSeedGivesAByteIdenticalPlanAcrossProcesses) {
  ScratchDir dir;
  const std::string a = dir.file("a.plan.json"), b = dir.file("b.plan.json");
  ASSERT_EQ(run_regrasp("plan '" + kBatonTask + "' --no-timing -o '" + a + "'").code, 0);
  ASSERT_EQ(run_regrasp("plan '" + kBatonTask + "' --no-timing -o '" + b + "'").code, 0);
  const std::string ta = read_text(a), tb = read_text(b);
  ASSERT_FALSE(ta.empty());
  EXPECT_TRUE(ta == tb) << "plans differ";
}

// --seed overrides planner.seed and is recorded in the plan's embedded task: the plan equals the
// one of a task file that names the same seed.
TEST(PlanCli, SeedOptionIsTheTasksSeed) {
  ScratchDir dir;
  const std::string a = dir.file("a.plan.json"), b = dir.file("b.plan.json"), task = dir.file("seed7.json");
  ASSERT_EQ(run_regrasp("plan '" + kBatonTask + "' --seed 7 --no-timing --no-band -o '" + a + "'").code, 0);
  nlohmann::json doc = nlohmann::json::parse(read_text(kBatonTask));
  doc["planner"]["seed"] = 7;
  { std::ofstream(task) << doc.dump(2); }
  ASSERT_EQ(run_regrasp("plan '" + task + "' --no-timing --no-band -o '" + b + "'").code, 0);
  const nlohmann::json pa = nlohmann::json::parse(read_text(a)), pb = nlohmann::json::parse(read_text(b));
  EXPECT_EQ(pa["task"]["planner"]["seed"], 7);
  EXPECT_EQ(pa, pb);
  EXPECT_NE(run_regrasp("plan '" + kBatonTask + "' --seed -3 -o '" + dir.file("c.json") + "'").code, 0);
  EXPECT_FALSE(std::filesystem::exists(dir.file("c.json")));
}

TEST(PlanCli, ComparePaperReportsBothSequences) {
  const CommandResult r = run_regrasp("plan '" + kBatonTask + "' --compare-paper");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json cmp = nlohmann::json::parse(r.out);
  EXPECT_EQ(cmp["objective"], "paper");
  EXPECT_EQ(cmp["found"]["status"], "solved");
  ASSERT_TRUE(cmp["paper"].contains("status"));
  if (cmp["paper"]["status"] == "solved") EXPECT_LE(cmp["found"]["cost"].get<double>(), cmp["paper"]["cost"].get<double>() + 1e-9);
  else EXPECT_FALSE(cmp["paper"]["message"].get<std::string>().empty());
}

TEST(PlanCli, MinMuObjectiveIsRecorded) {
  ScratchDir dir;
  const std::string out = dir.file("minmu.plan.json");
  const CommandResult r = run_regrasp("plan '" + kBatonTask + "' --objective min_mu -o '" + out + "'");
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json plan = nlohmann::json::parse(read_text(out));
  EXPECT_EQ(plan["summary"]["planner"]["objective"], "min_mu");
  // The score of min_mu is the smallest mu_T over the phase samples, which include both sides of
  // every switch: it is at most each event's mu_T before and after.
  const double score = plan["summary"]["planner"]["score"].get<double>();
  EXPECT_GT(score, 0.0);
  for (const auto& e : plan["events"]) {
    EXPECT_LE(score, e["mu_T_before"].get<double>() + 1e-9);
    EXPECT_LE(score, e["mu_T_after"].get<double>() + 1e-9);
  }
}

TEST(PlanCli, UnreachableTaskFailsWithOneLineAndNoFile) {
  const ScratchDir dir;
  const std::string out = dir.file("unreachable_plan.json");
  std::string err;
  EXPECT_NE(run("plan " + kData + "unreachable.json -o " + out, err), 0);
  EXPECT_FALSE(exists(out));
  EXPECT_EQ(err.rfind("regrasp: plan: infeasible", 0), 0u) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
}

// The baton's earlier geometry under servos too soft for its squeezed grasps (20 rad/s):
// infeasible, and the one line says which causes rejected the candidates, instability among them.
TEST(PlanCli, SoftServosMakeTheBatonInfeasibleAndSayWhy) {
  ScratchDir dir;
  nlohmann::json task = nlohmann::json::parse(read_text(kStiffBatonTask));
  task["planner"]["servo_frequency"] = 20;
  const std::string file = dir.file("soft.json"), out = dir.file("soft.plan.json");
  std::ofstream(file) << task.dump(1);
  const CommandResult r = run_regrasp("plan '" + file + "' -o '" + out + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(exists(out));
  EXPECT_EQ(r.err.rfind("regrasp: plan: infeasible", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("candidates rejected"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unstable"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(PlanCli, BadTaskNamesTheJsonPath) {
  const ScratchDir dir;
  const std::string task = dir.file("bad_task.json");
  {
    std::ifstream in(kData + "three_finger_two_switch.json");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string s = ss.str();
    const auto pos = s.find("\"duration\"");
    s.insert(pos, "\"durration\": 1, ");
    std::ofstream(task) << s;
  }
  const std::string out = dir.file("bad_plan.json");
  std::string err;
  EXPECT_NE(run("plan " + task + " -o " + out, err), 0);
  EXPECT_FALSE(exists(out));
  EXPECT_NE(err.find("regrasp: motion"), std::string::npos) << err;
  EXPECT_NE(err.find("durration"), std::string::npos) << err;
}

}  // namespace

// The mu_T band (planner/mu_band.hpp): `regrasp plan` writes it by default and prints one line per
// phase; --no-band leaves it out. The plan of BatonTwirlPlansAndEveryRegraspRaisesMu is the same
// plan: the band adds fields, it changes none.
TEST(PlanCli, BandIsWrittenAndPrintedPerPhase) {
  ScratchDir dir;
  const std::string out = dir.file("baton.plan.json");
  const CommandResult r = run_regrasp("plan '" + kBatonTask + "' -o '" + out + "'");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("mu_T band: contacts +-0.005 m"), std::string::npos) << r.out;  // 0.5 % of the 1 m baton
  for (const char* p : {"  phase 0 (", "  phase 1 (", "  phase 2 (", "  phase 3 ("})
    EXPECT_NE(r.out.find(p), std::string::npos) << p << "\n" << r.out;
  const nlohmann::json plan = nlohmann::json::parse(read_text(out));
  EXPECT_EQ(plan["summary"]["mu_T_band"]["grid"], 3);
  EXPECT_DOUBLE_EQ(plan["summary"]["mu_T_band"]["friction_fraction"].get<double>(), 0.2);
  for (const auto& s : plan["samples"]) {
    ASSERT_TRUE(s.contains("mu_T_band"));
    EXPECT_LE(s["mu_T_band"][0].get<double>(), s["mu_T"].get<double>());
    EXPECT_GE(s["mu_T_band"][1].get<double>(), s["mu_T"].get<double>());
  }
  for (const auto& ph : plan["phases"]) EXPECT_TRUE(ph.contains("mu_T_band"));
}

TEST(PlanCli, BadBandOptionIsOneLineNamingItAndWritesNothing) {
  ScratchDir dir;
  const std::string out = dir.file("never.plan.json");
  const std::pair<const char*, const char*> cases[] = {
      {"--band-grid 4", "regrasp: --band-grid: expected an odd number"},
      {"--band-grid 43", "regrasp: --band-grid: expected an odd number"},
      {"--band-delta -0.001", "regrasp: --band-delta: expected a finite length >= 0"},
      {"--band-friction 1", "regrasp: --band-friction: expected a fraction of mu in [0, 1)"},
      {"--band-friction -0.1", "regrasp: --band-friction: expected a fraction of mu in [0, 1)"},
      {"--band-every 0", "regrasp: --band-every: expected a sample stride >= 1"},
  };
  for (const auto& [args, message] : cases) {
    const CommandResult r = run_regrasp("plan '" + kBatonTask + "' " + args + " -o '" + out + "'");
    EXPECT_EQ(r.code, 1) << args;
    EXPECT_EQ(r.err.rfind(message, 0), 0u) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(exists(out)) << args;
  }
  // --no-band with a band option is a contradiction CLI11 refuses.
  const CommandResult r = run_regrasp("plan '" + kBatonTask + "' --no-band --band-grid 5 -o '" + out + "'");
  EXPECT_NE(r.code, 0);
  EXPECT_FALSE(exists(out));
}

// "elbow": "auto": the command says which branches it chose, the plan's task names them, and the
// plan replays through the verifier with that task.
TEST(PlanCli, AutoElbowsArePrintedAndNamedInThePlan) {
  ScratchDir dir;
  nlohmann::json task = nlohmann::json::parse(read_text(kBatonTask));
  for (auto& f : task["hand"]["fingers"]) f["elbow"] = "auto";
  const std::string in = dir.file("auto.json"), out = dir.file("auto.plan.json");
  std::ofstream(in) << task.dump(1);
  const CommandResult r = run_regrasp("plan '" + in + "' --no-band -o '" + out + "'");
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const auto line = r.out.find("elbows: f1 ");
  ASSERT_NE(line, std::string::npos) << r.out;
  EXPECT_NE(r.out.find(" of 8 of the \"auto\" elbows)", line), std::string::npos) << r.out;
  const nlohmann::json plan = nlohmann::json::parse(read_text(out));
  for (const auto& f : plan["task"]["hand"]["fingers"]) {
    ASSERT_TRUE(f["elbow"].is_number_integer()) << f.dump();
    const int e = f["elbow"].get<int>();
    EXPECT_TRUE(e == 1 || e == -1);
    EXPECT_NE(r.out.find(f["name"].get<std::string>() + (e > 0 ? " +1" : " -1"), line), std::string::npos) << r.out;
  }
  const CommandResult v = run_regrasp("replay '" + out + "'");
  EXPECT_EQ(v.code, 0) << v.out << v.err;
}
