// Plan file reader and writer (FORMATS.md "Plan file"; core/io/plan_io.hpp) and the atomic writer
// (core/io/atomic_write.hpp).
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>

namespace fs = std::filesystem;
using regrasp::Plan;
using regrasp::io::Json;

namespace {

const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";

// A fresh directory per test, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() /
           ("regrasp_plan_io_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string file(const std::string& name) const { return (path / name).string(); }
  std::size_t entries() const {
    return static_cast<std::size_t>(std::distance(fs::directory_iterator(path), fs::directory_iterator()));
  }
};

std::string slurp(const std::string& f) {
  std::ifstream in(f);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Json fixture_doc() { return regrasp::io::read_file_strict(kFixture); }

// A minimal spatial plan: two 3-joint fingers, three samples.
Plan spatial_plan() {
  Plan p;
  p.dimension = 3;
  p.task = Json{{"dimension", 3}};
  p.joint_names = regrasp::plan_joint_names({"a", "b"}, {3, 3});
  for (int k = 0; k < 3; ++k) {
    regrasp::PlanSample s;
    s.t = 0.1 * k;
    s.pose.position = Eigen::Vector3d(0.1, -0.2, 0.3 + 0.01 * k);
    const double c = std::cos(0.05 * k), sn = std::sin(0.05 * k);
    s.pose.quaternion = Eigen::Vector4d(c, 0.0, 0.0, sn);
    s.q = Eigen::VectorXd::LinSpaced(6, 0.1, 0.6 + k);
    s.qd = Eigen::VectorXd::Constant(6, 0.25);
    s.qdd = Eigen::VectorXd::Constant(6, -1.0 / 3.0);
    s.tau = Eigen::VectorXd::LinSpaced(6, -2.0, 2.0);
    regrasp::PlanContactForce f;
    f.finger = "a";
    f.force = Eigen::Vector3d(1.0, 2.0, 3.0);
    f.normal = Eigen::Vector3d(0.0, 0.0, 1.0);
    s.contact_forces.push_back(f);
    s.mu_T = 0.125;
    if (k == 1) s.transit = std::vector<std::string>{"b"};
    p.samples.push_back(s);
  }
  regrasp::PlanPhase ph;
  ph.t_start = 0.0;
  ph.t_end = 0.2;
  ph.fingers = {"a"};
  ph.contacts = {Eigen::Vector3d(0.0, 0.0, -0.05)};
  ph.weights = Eigen::VectorXd::Ones(6);
  p.phases.push_back(ph);
  p.summary.min_mu_T = 0.125;
  p.summary.mean_mu_T = 0.125;
  p.summary.planning_seconds = 1.5;
  p.summary.status = "exact";
  p.summary.planner = Json{{"iterations", 3}};
  return p;
}

// A malformed plan: one mutation of a good document, the JSON path the reader must name and
// part of its one-line message.
struct ReaderCase {
  const char* name;
  std::function<void(Json&)> mutate;
  std::string path;
  std::string cause;
};

void expect_refused(const Json& good, const std::vector<ReaderCase>& cases) {
  ASSERT_NO_THROW(regrasp::io::plan_from_json(good));
  for (const auto& c : cases) {
    Json doc = good;
    c.mutate(doc);
    try {
      regrasp::io::plan_from_json(doc);
      ADD_FAILURE() << c.name << ": accepted";
    } catch (const regrasp::io::InputError& e) {
      EXPECT_EQ(e.path, c.path) << c.name << ": " << e.what();
      EXPECT_NE(std::string(e.what()).find(c.cause), std::string::npos) << c.name << ": " << e.what();
      EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << c.name;
    }
  }
}

}  // namespace

TEST(PlanIo, FixtureRoundTripsExactly) {
  TempDir dir;
  const Plan a = regrasp::io::read_plan_file(kFixture);
  ASSERT_EQ(a.joint_names.size(), 6u);
  ASSERT_EQ(a.samples.size(), 101u);
  ASSERT_EQ(a.events.size(), 1u);
  regrasp::io::write_plan_file(a, dir.file("out.plan.json"));
  const Plan b = regrasp::io::read_plan_file(dir.file("out.plan.json"));
  EXPECT_TRUE(a == b);
  EXPECT_EQ(regrasp::io::plan_to_json(a), regrasp::io::plan_to_json(b));
  // The written document is the fixture's, field for field (17 significant digits round-trip).
  EXPECT_EQ(regrasp::io::plan_to_json(a), fixture_doc());
}

TEST(PlanIo, SpatialPlanRoundTripsExactly) {
  TempDir dir;
  const Plan a = spatial_plan();
  regrasp::io::write_plan_file(a, dir.file("s.json"));
  const Plan b = regrasp::io::read_plan_file(dir.file("s.json"));
  EXPECT_TRUE(a == b);
  ASSERT_TRUE(b.samples[1].transit.has_value());
  EXPECT_EQ((*b.samples[1].transit)[0], "b");
  EXPECT_EQ(b.samples[2].pose.quaternion, a.samples[2].pose.quaternion);
}

TEST(PlanIo, JointNamesFollowTheHand) {
  EXPECT_EQ(regrasp::plan_joint_names({"f1", "f2"}, {2, 2}),
            (std::vector<std::string>{"f1/q1", "f1/q2", "f2/q1", "f2/q2"}));
  const Plan p = regrasp::io::read_plan_file(kFixture);
  EXPECT_EQ(p.finger_names(), (std::vector<std::string>{"f1", "f2", "f3"}));
}

// FORMATS.md: "No NaN or infinity anywhere; the writer refuses to write one."
TEST(PlanIo, WriterRefusesNonFiniteAndLeavesNoFile) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Case {
    std::function<void(Plan&)> poison;
    std::string path;
  };
  const std::vector<Case> cases = {
      {[&](Plan& p) { p.samples[5].tau[2] = nan; }, "samples[5].tau[2]"},
      {[&](Plan& p) { p.samples[0].pose.phi = inf; }, "samples[0].pose[2]"},
      {[&](Plan& p) { p.samples[7].contact_forces[1].force[0] = -inf; }, "samples[7].contact_forces[1].force[0]"},
      {[&](Plan& p) { p.events[0].mu_T_after = nan; }, "events[0].mu_T_after"},
      {[&](Plan& p) { p.summary.planning_seconds = inf; }, "summary.planning_seconds"},
      {[&](Plan& p) { p.phases[1].contacts[0][1] = nan; }, "phases[1].contacts[0][1]"},
  };
  for (const auto& c : cases) {
    TempDir dir;
    Plan p = regrasp::io::read_plan_file(kFixture);
    c.poison(p);
    const std::string out = dir.file("out.json");
    try {
      regrasp::io::write_plan_file(p, out);
      ADD_FAILURE() << "wrote a plan with a non-finite " << c.path;
    } catch (const regrasp::io::OutputError& e) {
      EXPECT_EQ(e.path, c.path);
      EXPECT_NE(std::string(e.what()).find(c.path + ": refusing to write a non-finite number"), std::string::npos)
          << e.what();
    }
    EXPECT_EQ(dir.entries(), 0u) << "a file (or temporary file) was left behind for " << c.path;
  }
}

TEST(PlanIo, FailedWriteKeepsThePreviousFile) {
  TempDir dir;
  const std::string out = dir.file("out.json");
  { std::ofstream(out) << "previous"; }
  Plan p = regrasp::io::read_plan_file(kFixture);
  p.samples[3].q[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(regrasp::io::write_plan_file(p, out), regrasp::io::OutputError);
  EXPECT_EQ(slurp(out), "previous");
  EXPECT_EQ(dir.entries(), 1u);
}

// Each kind of malformed plan is rejected with the JSON path of the offending value.
TEST(PlanIo, ReaderRejectsMalformedPlansWithThePath) {
  const std::vector<ReaderCase> cases = {
      {"unknown top-level field", [](Json& d) { d["extra"] = 1; }, "extra", "unknown field"},
      {"unknown sample field", [](Json& d) { d["samples"][3]["qddd"] = Json::array(); }, "samples[3].qddd", "unknown field"},
      {"unknown summary field", [](Json& d) { d["summary"]["min_mu"] = 0.1; }, "summary.min_mu", "unknown field"},
      {"wrong format", [](Json& d) { d["format"] = "regrasp-plan/2"; }, "format", "expected \"regrasp-plan/1\""},
      {"missing summary", [](Json& d) { d.erase("summary"); }, "summary", "missing required field"},
      {"wrong type", [](Json& d) { d["samples"][2]["q"] = "abc"; }, "samples[2].q", "expected an array"},
      {"string for a number", [](Json& d) { d["samples"][2]["q"][1] = "1.0"; }, "samples[2].q[1]", "expected a number"},
      {"task not an object", [](Json& d) { d["task"] = Json::array(); }, "task", "expected an object"},
      {"bad dimension", [](Json& d) { d["task"]["dimension"] = 4; }, "task.dimension", "expected 2 or 3"},
      {"tau too short", [](Json& d) { d["samples"][3]["tau"].erase(5); }, "samples[3].tau", "expected an array of 6 elements, found 5"},
      {"qd too long", [](Json& d) { d["samples"][0]["qd"].push_back(0.0); }, "samples[0].qd", "expected an array of 6 elements, found 7"},
      {"planar pose length", [](Json& d) { d["samples"][1]["pose"].push_back(0.0); }, "samples[1].pose", "expected an array of 3 elements"},
      {"force length", [](Json& d) { d["samples"][1]["contact_forces"][0]["force"].push_back(0.0); }, "samples[1].contact_forces[0].force", "expected an array of 2 elements"},
      {"time not increasing", [](Json& d) { d["samples"][10]["t"] = d["samples"][9]["t"]; }, "samples[10].t", "expected a time > the previous sample's"},
      {"time going back", [](Json& d) { d["samples"][10]["t"] = 0.1; }, "samples[10].t", "expected a time > the previous sample's"},
      {"not a fixed rate", [](Json& d) { d["samples"][10]["t"] = d["samples"][10]["t"].get<double>() + 0.001; }, "samples[10].t", "fixed sample rate"},
      {"negative time", [](Json& d) { d["samples"][0]["t"] = -0.02; }, "samples[0].t", "expected a number >= 0"},
      {"no samples", [](Json& d) { d["samples"] = Json::array(); }, "samples", "at least one sample"},
      {"joint order", [](Json& d) { std::swap(d["joint_names"][0], d["joint_names"][1]); }, "joint_names", "expected the hand's joints in hand order"},
      {"joint listed twice", [](Json& d) { d["joint_names"][1] = "f1/q1"; }, "joint_names[1]", "listed twice"},
      {"unknown finger", [](Json& d) { d["samples"][0]["contact_forces"][0]["finger"] = "f9"; }, "samples[0].contact_forces[0].finger", "expected a finger of joint_names"},
      {"finger in contact twice", [](Json& d) { d["samples"][0]["contact_forces"][1]["finger"] = "f1"; }, "samples[0].contact_forces[1].finger", "listed twice"},
      {"normal not unit", [](Json& d) { d["samples"][4]["contact_forces"][0]["normal"] = {2.0, 0.0}; }, "samples[4].contact_forces[0].normal", "unit vector"},
      {"mu_T above 1", [](Json& d) { d["samples"][0]["mu_T"] = 1.5; }, "samples[0].mu_T", "expected a number in [0, 1]"},
      {"transit while in contact", [](Json& d) { d["samples"][20]["transit"] = {"f1"}; }, "samples[20].transit[0]", "cannot be in transit"},
      {"phase contacts count", [](Json& d) { d["phases"][1]["contacts"].erase(1); }, "phases[1].contacts", "expected an array of 2 elements"},
      {"phase ends before it starts", [](Json& d) { d["phases"][0]["t_end"] = 0.0; }, "phases[0].t_end", "expected a time > t_start"},
      {"phases overlap", [](Json& d) { d["phases"][1]["t_start"] = 0.5; }, "phases[1].t_start", "previous phase's t_end"},
      {"weight not positive", [](Json& d) { d["phases"][0]["weights"][1] = 0.0; }, "phases[0].weights[1]", "expected a number > 0"},
      {"weights length", [](Json& d) { d["phases"][0]["weights"].erase(2); }, "phases[0].weights", "expected an array of 3 elements"},
      {"release equals regrasp", [](Json& d) { d["events"][0]["regrasp"] = "f1"; }, "events[0].regrasp", "other than the released"},
      {"event contact length", [](Json& d) { d["events"][0]["contact"] = {0.1}; }, "events[0].contact", "expected an array of 2 elements"},
      {"events not increasing", [](Json& d) { d["events"].push_back(d["events"][0]); }, "events[1].t", "previous event's"},
      {"summary type", [](Json& d) { d["summary"]["regrasps"] = 1.5; }, "summary.regrasps", "expected an integer"},
      {"spatial pose of a planar plan", [](Json& d) { d["samples"][0]["pose"] = {{"position", {0, 0, 0}}, {"quaternion", {1, 0, 0, 0}}}; }, "samples[0].pose", "expected an array"},
  };
  expect_refused(fixture_doc(), cases);
}

// The handover window (events[].t_contact, t_release) and `inserted` are optional: they
// round-trip exactly, and a plan without them reads as before.
TEST(PlanIo, EventWindowsRoundTripExactly) {
  Plan p = regrasp::io::read_plan_file(kFixture);
  ASSERT_EQ(p.events.size(), 1u);
  EXPECT_FALSE(p.events[0].t_contact || p.events[0].t_release || p.events[0].inserted);
  EXPECT_EQ(p.events[0].window_start(), p.events[0].t);
  EXPECT_EQ(p.events[0].window_end(), p.events[0].t);
  p.events[0].t_contact = p.events[0].t - 0.1;
  p.events[0].t_release = p.events[0].t + 0.1;
  p.events[0].inserted = true;
  const Json doc = regrasp::io::plan_to_json(p);
  EXPECT_EQ(doc["events"][0]["t_contact"].get<double>(), *p.events[0].t_contact);
  EXPECT_TRUE(doc["events"][0]["inserted"].get<bool>());
  const Plan back = regrasp::io::plan_from_json(doc);
  EXPECT_EQ(back, p);
  EXPECT_EQ(back.events[0].window_start(), *p.events[0].t_contact);
  // A window that is the instant itself is allowed (an instantaneous regrasp that says so).
  p.events[0].t_contact = p.events[0].t;
  p.events[0].t_release = p.events[0].t;
  EXPECT_EQ(regrasp::io::plan_from_json(regrasp::io::plan_to_json(p)), p);
}

TEST(PlanIo, ReaderRejectsBadWindowsWithThePath) {
  const auto window = [](Json& e, double before, double after) {
    e["t_contact"] = e["t"].get<double>() - before;
    e["t_release"] = e["t"].get<double>() + after;
  };
  // A second event at t = 1.5 s (the reader checks event times, not their consistency with the
  // phases, which is the verifier's), so that two windows can overlap.
  const auto two_events = [&](Json& d, double first_after, double second_before) {
    Json second = d["events"][0];
    second["t"] = 1.5;
    window(d["events"][0], 0.1, first_after);
    window(second, second_before, 0.1);
    d["events"].push_back(second);
  };
  const std::vector<ReaderCase> cases = {
      {"contact after the switch", [&](Json& d) { window(d["events"][0], -0.05, 0.1); }, "events[0].t_contact", "expected a time <= the event's t"},
      {"release before the switch", [&](Json& d) { window(d["events"][0], 0.1, -0.05); }, "events[0].t_release", "expected a time >= the event's t"},
      {"contact without release", [](Json& d) { d["events"][0]["t_contact"] = 0.9; }, "events[0].t_contact", "expected t_release with t_contact"},
      {"release without contact", [](Json& d) { d["events"][0]["t_release"] = 1.1; }, "events[0].t_release", "expected t_contact with t_release"},
      {"negative contact", [&](Json& d) { window(d["events"][0], 2.0, 0.1); }, "events[0].t_contact", "expected a number >= 0"},
      {"windows overlap", [&](Json& d) { two_events(d, 0.3, 0.3); }, "events[1].t_contact", "previous event's window ends"},
      {"window over an instant", [&](Json& d) { two_events(d, 0.6, 0.0); d["events"][1].erase("t_contact"); d["events"][1].erase("t_release"); }, "events[1].t", "previous event's window ends"},
      {"inserted not a boolean", [](Json& d) { d["events"][0]["inserted"] = 1; }, "events[0].inserted", "expected a boolean"},
      {"unknown event field", [](Json& d) { d["events"][0]["t_handover"] = 0.1; }, "events[0].t_handover", "unknown field"},
  };
  Json good = fixture_doc();
  two_events(good, 0.2, 0.2);  // touching windows are allowed: [0.9, 1.2], [1.3, 1.6]
  ASSERT_NO_THROW(regrasp::io::plan_from_json(good));
  expect_refused(fixture_doc(), cases);
}

// The mu_T band (samples[].mu_T_band / band_issues, phases[].mu_T_band, summary.mu_T_band) is
// optional: it round-trips exactly, and the fixture, which has none, reads as before.
Plan banded_fixture() {
  Plan p = regrasp::io::read_plan_file(kFixture);
  EXPECT_FALSE(p.summary.mu_T_band);
  for (const auto& s : p.samples) EXPECT_FALSE(s.mu_T_band || s.band_issues);
  for (auto& s : p.samples) s.mu_T_band = Eigen::Vector2d(0.9 * s.mu_T, std::min(1.0, 1.05 * s.mu_T));
  p.samples[3].band_issues = regrasp::PlanBandIssues{1, 0, 0, 2, 3};
  regrasp::PlanPhaseBand b;
  b.lo = 0.01;
  b.hi = 0.2;
  b.worst_ratio = 0.9;
  b.t_worst = p.samples[3].t;
  b.samples = 12;
  b.combinations = 9;
  b.refined = 7;
  b.min_holding_margin = -0.5;
  b.issues = *p.samples[3].band_issues;
  p.phases[0].mu_T_band = b;
  p.summary.mu_T_band = regrasp::PlanBandSettings{0.005, 0.2, 3, 1, 0.25, true};
  return p;
}

TEST(PlanIo, MuTBandRoundTripsExactly) {
  const Plan p = banded_fixture();
  const Json doc = regrasp::io::plan_to_json(p);
  EXPECT_EQ(doc["samples"][3]["band_issues"], (Json{{"off_face", 1}, {"joint_limit", 2}, {"not_holding", 3}}));
  EXPECT_FALSE(doc["samples"][4].contains("band_issues"));  // only non-zero counts, only where any
  EXPECT_FALSE(doc["phases"][1].contains("mu_T_band"));
  EXPECT_EQ(doc["summary"]["mu_T_band"]["grid"], 3);
  EXPECT_EQ(regrasp::io::plan_from_json(doc), p);
  TempDir dir;
  regrasp::io::write_plan_file(p, dir.file("banded.json"));
  EXPECT_EQ(regrasp::io::read_plan_file(dir.file("banded.json")), p);
}

TEST(PlanIo, ReaderRejectsBadBandsWithThePath) {
  const std::vector<ReaderCase> cases = {
      {"band hi below lo", [](Json& d) { d["samples"][2]["mu_T_band"][1] = d["samples"][2]["mu_T_band"][0].get<double>() * 0.99; }, "samples[2].mu_T_band[1]", "expected a number >= lo"},
      {"band above 1", [](Json& d) { d["samples"][2]["mu_T_band"][1] = 1.5; }, "samples[2].mu_T_band[1]", "expected a number in [0, 1]"},
      {"band length", [](Json& d) { d["samples"][2]["mu_T_band"].push_back(0.1); }, "samples[2].mu_T_band", "expected an array of 2 elements"},
      {"issues without band", [](Json& d) { d["samples"][3].erase("mu_T_band"); }, "samples[3].band_issues", "expected mu_T_band with band_issues"},
      {"negative issue count", [](Json& d) { d["samples"][3]["band_issues"]["off_face"] = -1; }, "samples[3].band_issues.off_face", "expected"},
      {"unknown issue", [](Json& d) { d["samples"][3]["band_issues"]["slipped"] = 1; }, "samples[3].band_issues.slipped", "unknown field"},
      {"phase band hi below lo", [](Json& d) { d["phases"][0]["mu_T_band"]["hi"] = 0.001; }, "phases[0].mu_T_band.hi", "expected a number >= lo"},
      {"phase ratio above 1", [](Json& d) { d["phases"][0]["mu_T_band"]["worst_ratio"] = 1.2; }, "phases[0].mu_T_band.worst_ratio", "expected a number in [0, 1]"},
      {"no combinations", [](Json& d) { d["phases"][0]["mu_T_band"]["combinations"] = 0; }, "phases[0].mu_T_band.combinations", "expected a count >= 1"},
      {"refine not a boolean", [](Json& d) { d["summary"]["mu_T_band"]["refine"] = 1; }, "summary.mu_T_band.refine", "expected a boolean"},
      {"even grid", [](Json& d) { d["summary"]["mu_T_band"]["grid"] = 4; }, "summary.mu_T_band.grid", "expected an odd integer >= 3"},
      {"friction fraction 1", [](Json& d) { d["summary"]["mu_T_band"]["friction_fraction"] = 1.0; }, "summary.mu_T_band.friction_fraction", "expected a fraction in [0, 1)"},
      {"negative delta", [](Json& d) { d["summary"]["mu_T_band"]["delta"] = -0.001; }, "summary.mu_T_band.delta", "expected a number >= 0"},
      {"band without settings", [](Json& d) { d["summary"].erase("mu_T_band"); }, "samples[0].mu_T_band", "expected summary.mu_T_band"},
      {"phase band without settings", [](Json& d) { d["summary"].erase("mu_T_band"); for (auto& s : d["samples"]) { s.erase("mu_T_band"); s.erase("band_issues"); } }, "phases[0].mu_T_band", "expected summary.mu_T_band"},
  };
  expect_refused(regrasp::io::plan_to_json(banded_fixture()), cases);
}

TEST(PlanIo, ReaderRejectsSpatialQuaternionThatIsNotUnit) {
  Json doc = regrasp::io::plan_to_json(spatial_plan());
  doc["samples"][1]["pose"]["quaternion"] = {1.0, 0.1, 0.0, 0.0};
  try {
    regrasp::io::plan_from_json(doc);
    FAIL() << "accepted";
  } catch (const regrasp::io::InputError& e) {
    EXPECT_EQ(e.path, "samples[1].pose.quaternion");
  }
}

TEST(PlanIo, ReaderRejectsNonFiniteText) {
  TempDir dir;
  std::string text = slurp(kFixture);
  const auto at = text.find("\"mu_T\": ");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 8, "\"mu_T\": NaN, \"x\": ");
  { std::ofstream(dir.file("nan.json")) << text; }
  EXPECT_THROW(regrasp::io::read_plan_file(dir.file("nan.json")), regrasp::io::InputError);
  { std::ofstream(dir.file("big.json")) << "{\"format\": 1e999}"; }
  EXPECT_THROW(regrasp::io::read_plan_file(dir.file("big.json")), regrasp::io::InputError);
}

TEST(AtomicWrite, ReplacesAtomicallyAndCleansUp) {
  TempDir dir;
  const std::string out = dir.file("a.txt");
  regrasp::io::write_file_atomic(out, "one");
  regrasp::io::write_file_atomic(out, "two");
  EXPECT_EQ(slurp(out), "two");
  EXPECT_EQ(dir.entries(), 1u);
  struct stat st {};
  ASSERT_EQ(::stat(out.c_str(), &st), 0);
  const mode_t mask = ::umask(0);
  ::umask(mask);
  EXPECT_EQ(st.st_mode & 0777, 0666 & ~mask) << "permissions of a plain new file, not mkstemp's 0600";
}

TEST(AtomicWrite, OneBadDestinationWritesNothing) {
  TempDir dir;
  const std::string good = dir.file("good.txt");
  const std::string bad = dir.file("missing/dir/bad.txt");
  EXPECT_THROW(regrasp::io::write_files_atomic({{good, "g"}, {bad, "b"}}), regrasp::io::OutputError);
  EXPECT_FALSE(fs::exists(good));
  EXPECT_EQ(dir.entries(), 0u);
  EXPECT_THROW(regrasp::io::write_file_atomic(dir.file(""), "x"), regrasp::io::OutputError);
}

TEST(AtomicWrite, CheckFiniteNamesThePath) {
  Json j = {{"a", {1.0, 2.0, {{"b", std::numeric_limits<double>::infinity()}}}}};
  try {
    regrasp::io::check_finite(j);
    FAIL() << "accepted infinity";
  } catch (const regrasp::io::OutputError& e) {
    EXPECT_EQ(e.path, "a[2].b");
  }
  EXPECT_NO_THROW(regrasp::io::check_finite(Json{{"a", {1, 2.5, "x", nullptr}}}));
}

// phase_at: the phase that covers t, a switch (within tol) belonging to the later phase; times
// outside the phases or in a gap between two give -1, or with clamp the nearest phase.
TEST(PlanPhaseAt, CoversEachTimeOnce) {
  std::vector<regrasp::PlanPhase> phases(3);
  const double bounds[] = {0.0, 1.0, 2.5, 4.0};
  for (int i = 0; i < 3; ++i) {
    phases[static_cast<std::size_t>(i)].t_start = bounds[i];
    phases[static_cast<std::size_t>(i)].t_end = bounds[i + 1];
  }
  using regrasp::phase_at;
  EXPECT_EQ(phase_at(phases, 0.0), 0);
  EXPECT_EQ(phase_at(phases, 0.999), 0);
  EXPECT_EQ(phase_at(phases, 1.0), 1);
  EXPECT_EQ(phase_at(phases, 0.999, 0.01), 1);  // within tol of the switch: the later phase
  EXPECT_EQ(phase_at(phases, 3.0), 2);
  EXPECT_EQ(phase_at(phases, 4.0), 2);
  EXPECT_EQ(phase_at(phases, 4.005, 0.01), 2);
  EXPECT_EQ(phase_at(phases, 4.02, 0.01), -1);
  EXPECT_EQ(phase_at(phases, -0.02, 0.01), -1);
  EXPECT_EQ(phase_at(phases, -0.02, 0.01, true), 0);
  EXPECT_EQ(phase_at(phases, 9.0, 0.0, true), 2);
  EXPECT_EQ(phase_at({}, 1.0), -1);
  EXPECT_EQ(phase_at({}, 1.0, 0.0, true), 0);
  phases[1].t_end = 2.0;  // a gap [2, 2.5) that no phase covers
  EXPECT_EQ(phase_at(phases, 2.2), -1);
  EXPECT_EQ(phase_at(phases, 2.2, 0.0, true), 1);
  EXPECT_EQ(phase_at(phases, 2.5), 2);
  // Every time of a dense grid is covered by exactly the phase whose interval holds it.
  phases[1].t_end = 2.5;
  for (int k = 0; k <= 400; ++k) {
    const double t = 4.0 * k / 400.0;
    int expect = -1;
    for (int i = 0; i < 3; ++i)
      if (t >= bounds[i] && (t < bounds[i + 1] || i == 2)) { expect = i; break; }
    EXPECT_EQ(phase_at(phases, t), expect) << "t = " << t;
  }
}
