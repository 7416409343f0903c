// `regrasp replay PLAN` as an independent verifier (core/verify.hpp) and its figures.
//
// A good plan (the fixture tests/data/plans/peg_regrasp.plan.json, and the baton twirl planned
// here through the CLI when the planner can plan it) passes; each tampered copy fails with a
// non-zero exit and a message naming the check: a shifted joint angle, a force outside its cone,
// a reordered time stamp, a wrong mu_T, a non-finite number (refused at load with its JSON path),
// a contact moved off the surface.
#include "cli/cli_runner.hpp"
#include "core/io/plan_io.hpp"
#include "core/verify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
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

CommandResult replay(const Json& doc, const ScratchDir& dir, const std::string& extra = "") {
  const std::string f = dir.file("plan.json");
  { std::ofstream(f) << doc.dump(1); }
  return run_regrasp("replay " + q(f) + " " + extra);
}

const regrasp::CheckResult& check(const regrasp::VerifyReport& r, const std::string& name) {
  for (const auto& c : r.checks)
    if (c.name == name) return c;
  throw std::runtime_error("no check " + name);
}

// The baton twirl planned through the CLI into `dir`; empty when the planner cannot plan it.
std::string baton_plan(const ScratchDir& dir) {
  const std::string out = dir.file("baton.plan.json");
  const CommandResult r = run_regrasp("plan " + q(kBatonTask) + " -o " + q(out));
  if (r.code != 0 || !fs::exists(out)) return {};
  return out;
}

}  // namespace

TEST(Replay, FixturePassesEveryCheck) {
  const CommandResult r = run_regrasp("replay " + q(kFixture));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("verify: passed"), std::string::npos) << r.out;
  for (const char* name : {"fingertip", "friction_cone", "object_dynamics", "finger_dynamics", "collision", "mu_T",
                           "schedule", "closure", "motion"})
    EXPECT_NE(r.out.find(name), std::string::npos) << "summary lacks " << name;

  const regrasp::VerifyReport rep = regrasp::verify_plan(regrasp::io::read_plan_file(kFixture));
  EXPECT_TRUE(rep.ok()) << regrasp::format_report(rep);
  // The fixture's hand has no limits (tamper tests add some), and its regrasp is instantaneous,
  // which the continuity check leaves alone (tests/planner/test_handover.cpp checks windows).
  for (const auto& c : rep.checks)
    if (c.name != "joint_limits" && c.name != "torque_limits" && c.name != "continuity")
      EXPECT_GT(c.evaluated, 0) << c.name;
  EXPECT_EQ(check(rep, "continuity").evaluated, 0);
  // The fixture keeps its forces inside 80 % of the cone with a 0.5 N normal force: the margin is
  // positive, not merely above the tolerance.
  ASSERT_TRUE(check(rep, "friction_cone").worst.has_value());
  EXPECT_GT(*check(rep, "friction_cone").worst, 0.1);
  std::printf("fixture: fingertip %.3g m, object_dynamics %.3g N, finger_dynamics %.3g N m, mu_T %.3g (rel), "
              "cone margin %.3g N, clearance %.3g m\n",
              *check(rep, "fingertip").worst, *check(rep, "object_dynamics").worst,
              *check(rep, "finger_dynamics").worst, *check(rep, "mu_T").worst, *check(rep, "friction_cone").worst,
              *check(rep, "collision").worst);
}

TEST(Replay, ReportIsWrittenAsJson) {
  ScratchDir dir;
  const std::string out = dir.file("report.json");
  const CommandResult r = run_regrasp("replay " + q(kFixture) + " --report " + q(out));
  ASSERT_EQ(r.code, 0) << r.err;
  const Json rep = Json::parse(read_text(out));
  EXPECT_EQ(rep["ok"], true);
  EXPECT_EQ(rep["violations"], 0);
  EXPECT_EQ(rep["samples"], 101);
  ASSERT_TRUE(rep["checks"].is_array());
  for (const auto& c : rep["checks"]) {
    EXPECT_TRUE(c.contains("name") && c.contains("tolerance") && c.contains("worst")) << c.dump();
    EXPECT_EQ(c["violations"], 0) << c.dump();
  }
}

struct Tamper {
  const char* what;
  std::function<void(Json&)> edit;
  const char* check;  // expected in a "violation [<check>]" line
};

TEST(Replay, EveryTamperedPlanIsCaughtByItsCheck) {
  const std::vector<Tamper> cases = {
      {"shifted joint angle", [](Json& d) { d["samples"][10]["q"][0] = d["samples"][10]["q"][0].get<double>() + 1e-3; },
       "fingertip"},
      {"force outside its cone",
       [](Json& d) {
         // f1's inward normal is +x; mu = 0.8: a tangential force of twice the normal one.
         d["samples"][20]["contact_forces"][0]["force"] = {5.0, 10.0};
       },
       "friction_cone"},
      {"wrong mu_T", [](Json& d) { d["samples"][30]["mu_T"] = d["samples"][30]["mu_T"].get<double>() * 1.01; }, "mu_T"},
      {"contact moved off the surface",
       [](Json& d) {
         d["phases"][1]["contacts"][1] = {-0.45, 0.85};  // 5 cm inside the box
         d["events"][0]["contact"] = {-0.45, 0.85};
       },
       "boundary"},
      {"torque changed", [](Json& d) { d["samples"][40]["tau"][3] = d["samples"][40]["tau"][3].get<double>() + 0.01; },
       "finger_dynamics"},
      {"force breaks the equation of motion",
       [](Json& d) {
         auto& f = d["samples"][60]["contact_forces"][0]["force"];
         f[1] = f[1].get<double>() + 0.05;  // still inside the cone
       },
       "object_dynamics"},
      {"event not at the phase boundary", [](Json& d) { d["events"][0]["t"] = 0.98; }, "schedule"},
      {"event mu_T wrong", [](Json& d) { d["events"][0]["mu_T_after"] = 0.5; }, "event_mu_T"},
      {"joint limit exceeded",
       [](Json& d) { d["task"]["hand"]["fingers"][0]["joint_limits"] = {{-3.0, 2.2}, {-3.0, 3.0}}; },  // q1 starts at 2.29
       "joint_limits"},
      {"a whole turn from sample 50 on (the same configurations: only joint_motion sees the jump)",
       [](Json& d) {
         for (std::size_t k = 50; k < d["samples"].size(); ++k)
           d["samples"][k]["q"][0] = d["samples"][k]["q"][0].get<double>() + 2.0 * 3.14159265358979323846;
       },
       "joint_motion"},
      {"torque limit exceeded",
       [](Json& d) { d["task"]["hand"]["fingers"][1]["torque_limits"] = {15.0, 15.0}; },  // tau1 starts at 17.98
       "torque_limits"},
  };
  for (const Tamper& c : cases) {
    ScratchDir dir;
    Json doc = fixture_doc();
    c.edit(doc);
    const CommandResult r = replay(doc, dir);
    EXPECT_NE(r.code, 0) << c.what << "\n" << r.out;
    EXPECT_NE(r.out.find(std::string("violation [") + c.check + "]"), std::string::npos) << c.what << "\n" << r.out;
    EXPECT_NE(r.err.find(c.check), std::string::npos) << c.what << "\n" << r.err;
    EXPECT_NE(r.out.find("verify: FAILED"), std::string::npos) << c.what;
  }
}

// Violations are listed with their sample index and time, capped per check, and counted.
TEST(Replay, ViolationsNameSampleTimeAndSizeAndAreCapped) {
  ScratchDir dir;
  Json doc = fixture_doc();
  for (auto& s : doc["samples"]) s["mu_T"] = s["mu_T"].get<double>() * 2.0;
  const CommandResult r = replay(doc, dir);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.out.find("violation [mu_T] sample 0 (t = 0 s)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("violation [mu_T] sample 19 (t = 0.38 s)"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("violation [mu_T] sample 20 "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("... and 81 more [mu_T] violations"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("relative error = 1 > 1e-06"), std::string::npos) << r.out;  // |2 mu - mu| / mu
}

// A reordered time stamp never reaches the checks from a file: the strict reader refuses it with
// the JSON path. In memory, the verifier's own `time` check catches it.
TEST(Replay, ReorderedTimeIsRefusedAtLoadAndCaughtInMemory) {
  ScratchDir dir;
  Json doc = fixture_doc();
  std::swap(doc["samples"][5]["t"], doc["samples"][6]["t"]);
  const CommandResult r = replay(doc, dir);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("samples[5].t: "), std::string::npos) << r.err;  // the first spacing that breaks

  regrasp::Plan plan = regrasp::io::read_plan_file(kFixture);
  std::swap(plan.samples[5].t, plan.samples[6].t);
  const regrasp::VerifyReport rep = regrasp::verify_plan(plan);
  EXPECT_FALSE(rep.ok());
  EXPECT_GT(check(rep, "time").violations, 0);
  EXPECT_EQ(check(rep, "time").listed.at(0).sample, 6);
}

// A file cannot hold a NaN as JSON: a literal NaN or an overflowing 1e999 is a parse error (with
// its line and column) and nothing is written. A non-finite number that does reach a document
// (e.g. a plan built in memory) is refused with its JSON path.
TEST(Replay, NonFiniteNumberIsRefusedAtLoad) {
  ScratchDir dir;
  Json doc = fixture_doc();
  doc["samples"][12]["tau"][2] = 123456.5;
  std::string text = doc.dump();
  const auto at = text.find("123456.5");
  ASSERT_NE(at, std::string::npos);
  const std::string f = dir.file("bad.json"), html = dir.file("v.html");
  for (const char* bad : {"NaN", "1e999", "-Infinity"}) {
    std::string t = text;
    t.replace(at, 8, bad);
    { std::ofstream(f) << t; }
    const CommandResult r = run_regrasp("replay " + q(f) + " --html " + q(html));
    EXPECT_NE(r.code, 0) << bad;
    EXPECT_NE(r.err.find("malformed JSON"), std::string::npos) << bad << ": " << r.err;
    EXPECT_FALSE(fs::exists(html)) << bad;
  }
  doc["samples"][12]["tau"][2] = std::numeric_limits<double>::quiet_NaN();
  try {
    (void)regrasp::io::plan_from_json(doc);
    ADD_FAILURE() << "NaN accepted";
  } catch (const regrasp::io::InputError& e) {
    EXPECT_EQ(e.path, "samples[12].tau[2]") << e.what();
  }
}

// Verification failure still writes the requested outputs (they show what is wrong) but exits
// non-zero; --no-verify writes them without the check.
TEST(Replay, FailedVerificationStillWritesOutputs) {
  ScratchDir dir;
  Json doc = fixture_doc();
  doc["samples"][30]["mu_T"] = 0.9;
  const std::string html = dir.file("v.html"), figs = dir.file("figs"), rep = dir.file("r.json");
  const CommandResult r = replay(doc, dir, "--html " + q(html) + " --figures " + q(figs) + " --report " + q(rep));
  EXPECT_NE(r.code, 0);
  EXPECT_TRUE(fs::exists(html));
  EXPECT_TRUE(fs::exists(figs + "/mu_T.png"));
  EXPECT_EQ(Json::parse(read_text(rep))["ok"], false);
  const CommandResult nv = replay(doc, dir, "--no-verify --html " + q(dir.file("w.html")));
  EXPECT_EQ(nv.code, 0) << nv.err;
  EXPECT_TRUE(fs::exists(dir.file("w.html")));
}

namespace {

void expect_figures(const std::string& dir) {
  for (const char* name : {"strobe", "mu_T", "schedule"}) {
    const std::string png = read_text(dir + "/" + name + ".png");
    const std::string svg = read_text(dir + "/" + name + ".svg");
    ASSERT_GT(png.size(), 1000u) << name;
    EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << name;
    ASSERT_GT(svg.size(), 1000u) << name;
    const auto root = svg.find("<svg");
    EXPECT_NE(root, std::string::npos) << name;
    EXPECT_NE(svg.find("</svg>", root), std::string::npos) << name;
  }
}

}  // namespace

// --html, --figures and --report in one run, with the verification.
TEST(Replay, HtmlFiguresAndReportInOneRun) {
  ScratchDir dir;
  const std::string html = dir.file("view.html"), figs = dir.file("figures"), rep = dir.file("report.json");
  const CommandResult r = run_regrasp("replay " + q(kFixture) + " --html " + q(html) + " --figures " + q(figs) +
                                      " --report " + q(rep));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("verify: passed"), std::string::npos);
  EXPECT_GT(read_text(html).size(), 1000u);
  EXPECT_EQ(Json::parse(read_text(rep))["ok"], true);
  expect_figures(figs);
  // Kept for inspection: <build>/tests/figures/peg_regrasp/.
  const fs::path keep = fs::path(REGRASP_BINARY_DIR) / "tests" / "figures" / "peg_regrasp";
  fs::create_directories(keep);
  for (const char* f : {"strobe.png", "strobe.svg", "mu_T.png", "mu_T.svg", "schedule.png", "schedule.svg"})
    fs::copy_file(fs::path(figs) / f, keep / f, fs::copy_options::overwrite_existing);
}

TEST(Replay, BatonPlanPassesAndTamperedCopiesFail) {
  ScratchDir dir;
  const std::string plan = baton_plan(dir);
  if (plan.empty()) GTEST_SKIP() << "regrasp plan cannot plan " << kBatonTask << " yet";
  const std::string figs = dir.file("figures");
  const CommandResult r = run_regrasp("replay " + q(plan) + " --figures " + q(figs));
  EXPECT_EQ(r.code, 0) << r.out << r.err;
  expect_figures(figs);
  const fs::path keep = fs::path(REGRASP_BINARY_DIR) / "tests" / "figures" / "baton_twirl";
  fs::create_directories(keep);
  for (const char* f : {"strobe.png", "strobe.svg", "mu_T.png", "mu_T.svg", "schedule.png", "schedule.svg"})
    fs::copy_file(fs::path(figs) / f, keep / f, fs::copy_options::overwrite_existing);

  const Json good = regrasp::io::read_file_strict(plan);
  const std::size_t mid = good["samples"].size() / 2;
  // The first joint of a finger that holds at that sample (a free finger's angles have no contact
  // to check).
  const std::string holder = good["samples"][mid]["contact_forces"][0]["finger"];
  std::size_t joint = 0;
  while (good["joint_names"][joint].get<std::string>().rfind(holder + "/", 0) != 0) ++joint;
  const std::vector<Tamper> cases = {
      {"shifted joint angle",
       [&](Json& d) { d["samples"][mid]["q"][joint] = d["samples"][mid]["q"][joint].get<double>() + 1e-3; }, "fingertip"},
      {"force outside its cone",
       [&](Json& d) {
         auto& cf = d["samples"][mid]["contact_forces"][0];
         const double nx = cf["normal"][0], ny = cf["normal"][1];
         cf["force"] = {nx - 5.0 * ny, ny + 5.0 * nx};  // 1 N normal, 5 N tangential
       },
       "friction_cone"},
      {"wrong mu_T", [&](Json& d) { d["samples"][mid]["mu_T"] = d["samples"][mid]["mu_T"].get<double>() * 1.01; }, "mu_T"},
  };
  for (const Tamper& c : cases) {
    ScratchDir d2;
    Json doc = good;
    c.edit(doc);
    const CommandResult t = replay(doc, d2);
    EXPECT_NE(t.code, 0) << c.what;
    EXPECT_NE(t.out.find(std::string("violation [") + c.check + "]"), std::string::npos) << c.what << "\n" << t.out;
  }
}

// --band recomputes the mu_T band of a plan that has none (planner/mu_band.hpp), prints it per
// phase and draws it in the figures and the viewer; the plan file stays as it was. Band options
// need --band.
TEST(Replay, BandIsRecomputedPrintedAndDrawn) {
  ScratchDir dir;
  const std::string figs = dir.file("figures"), html = dir.file("view.html");
  const std::string before = read_text(kFixture);
  const CommandResult r = run_regrasp("replay " + q(kFixture) + " --band --band-delta 0.01 --figures " + q(figs) +
                                      " --html " + q(html));
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("mu_T band: contacts +-0.01 m along the surface (3 offsets each)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  phase 0 ("), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  phase 1 ("), std::string::npos) << r.out;
  expect_figures(figs);
  EXPECT_NE(read_text(figs + "/mu_T.svg").find("band: contacts +-10 mm"), std::string::npos);
  EXPECT_NE(read_text(html).find("\"mu_T_band\""), std::string::npos);
  EXPECT_EQ(read_text(kFixture), before);
  const fs::path keep = fs::path(REGRASP_BINARY_DIR) / "tests" / "figures" / "peg_regrasp_band";
  fs::create_directories(keep);
  for (const char* f : {"mu_T.png", "mu_T.svg"}) fs::copy_file(fs::path(figs) / f, keep / f, fs::copy_options::overwrite_existing);

  const CommandResult no = run_regrasp("replay " + q(kFixture) + " --band-grid 5");
  EXPECT_NE(no.code, 0);
  EXPECT_NE(no.err.find("--band"), std::string::npos) << no.err;
  const CommandResult bad = run_regrasp("replay " + q(kFixture) + " --band --band-grid 2");
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.err.rfind("regrasp: --band-grid: expected an odd number", 0), 0u) << bad.err;
  EXPECT_EQ(bad.out, "");  // before anything runs
}
