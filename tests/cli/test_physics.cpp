// `regrasp replay PLAN --physics`: the MuJoCo physics check through the command line.
//
// The example plan passes (exit 0, summary, JSON report with a "physics" member next to the
// verification's, the MJCF written); the same plan with its feedforward torques zeroed or its
// friction halved fails (exit 1, "fails the physics check"); flags are checked; spatial plans get
// one line; the baton twirl, planned here when the planner can plan it, is replayed and its
// verdict reported.
#include "cli/cli_runner.hpp"
#include "core/io/json_reader.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>

namespace fs = std::filesystem;
using regrasp::io::Json;
using regrasp::test::CommandResult;
using regrasp::test::read_text;
using regrasp::test::run_regrasp;
using regrasp::test::ScratchDir;

namespace {

const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";
const std::string kBatonTask = std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json";

std::string q(const std::string& s) { return "'" + s + "'"; }

Json fixture_doc() { return regrasp::io::read_file_strict(kFixture); }

std::string write_plan(const Json& doc, const ScratchDir& dir, const std::string& name) {
  const std::string f = dir.file(name);
  std::ofstream(f) << doc.dump(1);
  return f;
}

}  // namespace

TEST(PhysicsCli, ExamplePlanPassesWithReportAndModel) {
  ScratchDir dir;
  const std::string report = dir.file("report.json"), mjcf = dir.file("model.xml");
  const CommandResult r =
      run_regrasp("replay " + q(kFixture) + " --physics --report " + q(report) + " --mjcf " + q(mjcf));
  std::cout << r.out;
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("verify: passed"), std::string::npos);
  EXPECT_NE(r.out.find("physics: passed"), std::string::npos);
  EXPECT_NE(r.out.find("timestep 0.5 ms"), std::string::npos);
  // The verification comes first.
  EXPECT_LT(r.out.find("verify: passed"), r.out.find("physics: MuJoCo"));

  const Json doc = regrasp::io::read_file_strict(report);
  EXPECT_TRUE(doc.at("ok").get<bool>());  // the verification report, unchanged
  EXPECT_TRUE(doc.at("checks").is_array());
  const Json& p = doc.at("physics");
  EXPECT_TRUE(p.at("ok").get<bool>());
  EXPECT_TRUE(p.at("failures").empty());
  EXPECT_EQ(p.at("timestep").get<double>(), 5e-4);
  EXPECT_EQ(p.at("contacts").size(), 3u);
  EXPECT_LE(p.at("pose_error").at("final").at("position").get<double>(), p.at("tolerances").at("position").get<double>());
  EXPECT_LE(p.at("pose_error").at("final").at("angle_deg").get<double>(), 2.0);
  EXPECT_TRUE(p.at("warnings").empty());

  const std::string xml = read_text(mjcf);
  EXPECT_EQ(xml.rfind("<mujoco", 0), 0u);
  EXPECT_NE(xml.find("<compiler angle=\"radian\""), std::string::npos);
  EXPECT_NE(xml.find("cone=\"elliptic\""), std::string::npos);
  EXPECT_NE(xml.find("</mujoco>"), std::string::npos);
}

// The model alone, without simulating.
TEST(PhysicsCli, MjcfWithoutPhysics) {
  ScratchDir dir;
  const std::string mjcf = dir.file("model.xml");
  const CommandResult r = run_regrasp("replay " + q(kFixture) + " --no-verify --mjcf " + q(mjcf));
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.out.find("physics:"), std::string::npos);
  EXPECT_NE(read_text(mjcf).find("<motor name=\"f3/q2\""), std::string::npos);
}

// Without the feedforward torques the object falls: exit 1, and the report says why.
TEST(PhysicsCli, ZeroedFeedforwardFails) {
  ScratchDir dir;
  Json doc = fixture_doc();
  for (Json& s : doc["samples"])
    for (Json& v : s["tau"]) v = 0.0;
  const std::string plan = write_plan(doc, dir, "zero_tau.json"), report = dir.file("report.json");
  // Joint PD: the object controller's pose loop makes up for the missing feedforward.
  const CommandResult r =
      run_regrasp("replay " + q(plan) + " --no-verify --physics --controller joint-pd --report " + q(report));
  std::cout << r.out;
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("fails the physics check: final position error"), std::string::npos) << r.err;
  const Json rep = regrasp::io::read_file_strict(report);
  EXPECT_FALSE(rep.contains("checks"));  // --no-verify: the physics report alone
  EXPECT_FALSE(rep.at("physics").at("ok").get<bool>());
  EXPECT_FALSE(rep.at("physics").at("failures").empty());
}

// Friction halved (0.8 -> 0.4) below what the plan's forces need (0.64): the contacts slip. The
// verification fails too (the forces leave the halved cones); both are named.
TEST(PhysicsCli, HalvedFrictionFails) {
  ScratchDir dir;
  Json doc = fixture_doc();
  doc["task"]["object"]["friction"] = 0.4;
  const std::string plan = write_plan(doc, dir, "low_mu.json");
  const CommandResult r = run_regrasp("replay " + q(plan) + " --physics");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("plan violates friction_cone"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("fails the physics check"), std::string::npos) << r.err;
  EXPECT_NE(r.out.find(" slips "), std::string::npos);
}

// A tolerance is a flag: the example plan's final error under joint PD (about 1.2 mm, 0.08 deg)
// fails 0.01 deg.
TEST(PhysicsCli, ToleranceFlags) {
  const CommandResult tight = run_regrasp("replay " + q(kFixture) + " --physics --controller joint-pd --angle-tol 0.01");
  EXPECT_EQ(tight.code, 1);
  EXPECT_NE(tight.err.find("final angle error"), std::string::npos) << tight.err;
  const CommandResult loose = run_regrasp("replay " + q(kFixture) + " --physics --position-tol 0.05 --slip-tol 0.02");
  EXPECT_EQ(loose.code, 0) << loose.err;
  EXPECT_NE(loose.out.find("tolerance 60 mm"), std::string::npos) << loose.out;
  // Physics tolerances need --physics; non-positive values are refused.
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --angle-tol 1").code, 0);
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --physics --angle-tol 0").code, 0);
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --physics --timestep -1").code, 0);
  // The verification report alone still needs the verification.
  ScratchDir dir;
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --no-verify --report " + q(dir.file("r.json"))).code, 0);
}

// --controller: object by default, joint-pd on request, both named in the summary and the JSON
// report; an unknown name is one line on stderr and exit 1, before anything runs.
TEST(PhysicsCli, ControllerFlag) {
  ScratchDir dir;
  const std::string report = dir.file("r.json");
  const CommandResult obj = run_regrasp("replay " + q(kFixture) + " --no-verify --physics --report " + q(report));
  EXPECT_EQ(obj.code, 0) << obj.err;
  EXPECT_NE(obj.out.find("controller  object: w_o = 50 rad/s"), std::string::npos) << obj.out;
  const Json rep = regrasp::io::read_file_strict(report);
  EXPECT_EQ(rep.at("physics").at("controller"), "object");
  EXPECT_EQ(rep.at("physics").at("gains").at("object").at("frequency").get<double>(), 50.0);
  const CommandResult pd =
      run_regrasp("replay " + q(kFixture) + " --no-verify --physics --controller joint-pd --object-frequency 10");
  EXPECT_EQ(pd.code, 0) << pd.err;
  EXPECT_NE(pd.out.find("controller  joint-pd: every joint on PD"), std::string::npos) << pd.out;
  const CommandResult bad = run_regrasp("replay " + q(kFixture) + " --no-verify --physics --controller pid");
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.err, "regrasp: --controller: expected joint-pd or object, found 'pid'\n");
  EXPECT_EQ(bad.out.find("physics:"), std::string::npos) << bad.out;
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --controller object").code, 0);  // needs --physics
  EXPECT_NE(run_regrasp("replay " + q(kFixture) + " --physics --object-frequency 0").code, 0);
}

TEST(PhysicsCli, TimestepFlagIsUsed) {
  const CommandResult r = run_regrasp("replay " + q(kFixture) + " --no-verify --physics --timestep 0.00025");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("timestep 0.25 ms, 8000 steps"), std::string::npos) << r.out;
}

// A valid spatial plan (arbitrary numbers, as in the viewer test) loads; physics refuses it.
TEST(PhysicsCli, SpatialPlanIsRefusedInOneLine) {
  ScratchDir dir;
  Json finger = {{"name", "a"},
                 {"base", {{"position", {0.3, 0.0, 0.0}}, {"quaternion", {1.0, 0.0, 0.0, 0.0}}}},
                 {"joints", Json::array({{{"origin", {0, 0, 0.1}}, {"axis", {0, 0, 1}}},
                                         {{"origin", {0, 0, 0.1}}, {"axis", {0, 1, 0}}},
                                         {{"origin", {0.5, 0, 0}}, {"axis", {0, 1, 0}}}})},
                 {"tip", {0.5, 0.0, 0.0}}};
  Json other = finger;
  other["name"] = "b";
  other["base"]["position"] = {-0.3, 0.0, 0.0};
  Json task = {{"dimension", 3},
               {"hand", {{"fingers", {finger, other}}}},
               {"object", {{"mass", 1.0}, {"inertia", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
                           {"shape", {{"type", "box"}, {"size", {0.2, 0.3, 0.4}}}}, {"friction", 0.5}}}};
  Json samples = Json::array();
  for (int k = 0; k <= 2; ++k)
    samples.push_back({{"t", 0.1 * k},
                       {"pose", {{"position", {0.0, 0.0, 0.8}}, {"quaternion", {1.0, 0.0, 0.0, 0.0}}}},
                       {"q", {0.0, -0.5, 1.0, 3.0, -0.5, 1.0}},
                       {"qd", std::vector<double>(6, 0.0)},
                       {"qdd", std::vector<double>(6, 0.0)},
                       {"tau", std::vector<double>(6, 0.5)},
                       {"contact_forces", {{{"finger", "a"}, {"force", {-1.0, 0.2, 2.0}}},
                                           {{"finger", "b"}, {"force", {1.0, 0.0, 2.0}}}}},
                       {"mu_T", 0.1}});
  Json plan = {{"format", "regrasp-plan/1"},
               {"task", task},
               {"joint_names", {"a/q1", "a/q2", "a/q3", "b/q1", "b/q2", "b/q3"}},
               {"events", Json::array()},
               {"phases", {{{"t_start", 0.0}, {"t_end", 0.2}, {"fingers", {"a", "b"}},
                            {"contacts", {{0.1, 0.0, 0.0}, {-0.1, 0.0, 0.0}}},
                            {"weights", {1, 1, 1, 1, 1, 1}}}}},
               {"samples", samples},
               {"summary", {{"min_mu_T", 0.1}, {"mean_mu_T", 0.1}, {"planning_seconds", 0.0}}}};
  const std::string file = write_plan(plan, dir, "spatial.json");
  const CommandResult r = run_regrasp("replay " + q(file) + " --no-verify --physics");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.err, "regrasp: " + file + ": physics replay supports planar plans only\n");
  EXPECT_NE(r.out.find("physics: physics replay supports planar plans only"), std::string::npos) << r.out;
}

// The baton twirl: planned, verified and replayed in physics; the run is clean (no MuJoCo warning,
// not stopped) and passes.
TEST(PhysicsCli, BatonPlanIsReplayed) {
  ScratchDir dir;
  const std::string plan = dir.file("baton.plan.json"), report = dir.file("report.json");
  const CommandResult p = run_regrasp("plan " + q(kBatonTask) + " -o " + q(plan));
  ASSERT_EQ(p.code, 0) << p.err;
  ASSERT_TRUE(fs::exists(plan));
  const CommandResult r = run_regrasp("replay " + q(plan) + " --physics --report " + q(report));
  std::cout << r.out << r.err;
  const Json rep = regrasp::io::read_file_strict(report);
  const Json& ph = rep.at("physics");
  EXPECT_TRUE(ph.at("warnings").empty());
  EXPECT_FALSE(ph.contains("stopped"));
  EXPECT_EQ(ph.at("steps").get<long>(), 6000);
  EXPECT_LT(ph.at("wall_seconds").get<double>(), 2.0);  // a 3 s plan
  // Planned against its servos (planner.servo_frequency), the plan passes.
  EXPECT_TRUE(rep.at("ok").get<bool>());
  EXPECT_TRUE(ph.at("ok").get<bool>()) << ph.at("failures").dump();
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(ph.at("controller"), "object");
  EXPECT_EQ(ph.at("gains").at("tracking_frequency").get<double>(), 100.0);  // its free fingers
  EXPECT_EQ(ph.at("trace").size(), 300u);  // every sample but the last, where the run ends
}

// Monte Carlo trials (--trials): the summary, the JSON report with every trial and the figure
// are written, and the exit code follows --min-success. The example plan (planned without
// friction margins) slips in some of the four worlds whose friction is up to half lower (asserted
// from the report, so that the exit codes below test the threshold both ways).
TEST(PhysicsCli, TrialsReportFigureAndThreshold) {
  ScratchDir dir;
  const std::string report = dir.file("trials.json"), figures = dir.file("figs");
  const std::string run = "replay " + q(kFixture) + " --physics --trials 4 --seed 1 --threads 2 --perturb friction=0.5";
  const CommandResult r = run_regrasp(run + " --min-success 1 --trials-report " + q(report) + " --trials-figure " + q(figures));
  std::cout << r.out << r.err;
  EXPECT_NE(r.out.find("physics: passed"), std::string::npos);  // the nominal replay
  EXPECT_NE(r.out.find("physics trials: 4 trials, seed 1, perturb friction=0.5,mass=0,inertia=0,contact=0,start=0"),
            std::string::npos);
  const Json rep = regrasp::io::read_file_strict(report);
  EXPECT_EQ(rep.at("format"), "regrasp-physics-trials/1");
  EXPECT_EQ(rep.at("trials").get<int>(), 4);
  EXPECT_EQ(rep.at("seed").get<int>(), 1);
  EXPECT_EQ(rep.at("threads").get<int>(), 2);
  EXPECT_TRUE(rep.at("nominal").at("ok").get<bool>());
  const Json& trials = rep.at("trial_results");
  ASSERT_EQ(trials.size(), 4u);
  int passed = 0;
  for (const Json& t : trials) passed += t.at("ok").get<bool>() ? 1 : 0;
  EXPECT_EQ(rep.at("passed").get<int>(), passed);
  EXPECT_EQ(rep.at("success_rate").get<double>(), passed / 4.0);
  ASSERT_LT(passed, 4) << "no trial failed: the threshold is not tested";
  EXPECT_EQ(rep.at("failed").size(), static_cast<std::size_t>(4 - passed));
  for (const Json& f : rep.at("failed")) {
    const Json& t = trials.at(f.at("index").get<std::size_t>());
    EXPECT_FALSE(t.at("ok").get<bool>());
    EXPECT_EQ(f.at("seed"), t.at("seed"));
    EXPECT_EQ(f.at("first_failure"), t.at("failures").at(0));
  }
  for (const char* k : {"final_position_error", "final_angle_error_deg", "max_slip"})
    for (const char* p : {"p50", "p90", "p99", "max"}) EXPECT_TRUE(rep.at("percentiles").at(k).at(p).is_number()) << k << p;
  EXPECT_EQ(rep.at("trial_results")[0].at("drawn").at("start").size(), 3u);
  EXPECT_EQ(rep.at("worst").size(), 4u);
  EXPECT_FALSE(rep.at("worst")[0].at("trace").empty());
  for (const char* f : {"trials.png", "trials.svg"}) EXPECT_GT(fs::file_size(fs::path(figures) / f), 1000u) << f;
  EXPECT_NE(read_text(figures + "/trials.svg").find("<svg"), std::string::npos);
  // Below --min-success 1: exit 1, one line naming the rate; at exactly the rate: exit 0.
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.err.find("plan passes " + std::to_string(passed) + " of 4 physics trials"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  const CommandResult at_rate = run_regrasp(run + " --min-success " + std::to_string(passed / 4.0));
  EXPECT_EQ(at_rate.code, 0) << at_rate.err;
}
