// `regrasp export` (tools/cmd_export.cpp): the ROS JointTrajectory JSON, the CSV and the contact
// schedule, checked against the plan they come from; bad plans leave no output.
#include "cli_runner.hpp"
#include "core/io/plan_io.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace fs = std::filesystem;
using regrasp::io::Json;

namespace {

using TempDir = regrasp::test::ScratchDir;
const std::string& kRegrasp = regrasp::test::kRegraspExe;
const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";

struct Result {
  int code;
  std::string err;
};

// Runs the CLI with `args`, capturing stderr.
Result run(const std::string& args, const TempDir& dir) {
  const std::string err = dir.file("stderr.txt");
  const int status = std::system((kRegrasp + " " + args + " 2> '" + err + "'").c_str());
  Result r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, regrasp::test::read_text(err)};
  fs::remove(err);
  return r;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out = split(text, '\n');
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

}  // namespace

TEST(Export, JointTrajectoryFollowsTheControllerRules) {
  TempDir dir;
  const regrasp::Plan plan = regrasp::io::read_plan_file(kFixture);
  const Result r = run("export '" + kFixture + "' --format joint-trajectory -o '" + dir.file("traj.json") + "'", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(r.err, "");
  const Json traj = regrasp::io::read_file_strict(dir.file("traj.json"));
  ASSERT_TRUE(traj.at("header").at("frame_id").is_string());
  EXPECT_EQ(traj.at("joint_names").get<std::vector<std::string>>(), plan.joint_names);
  const Json& points = traj.at("points");
  ASSERT_EQ(points.size(), plan.samples.size());
  const std::size_t nj = plan.joint_names.size();
  long long prev_ns = -1;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Json& p = points[i];
    for (const char* field : {"positions", "velocities", "accelerations", "effort"})
      ASSERT_EQ(p.at(field).size(), nj) << "points[" << i << "]." << field;
    const long long sec = p.at("time_from_start").at("sec").get<long long>();
    const long long ns = p.at("time_from_start").at("nanosec").get<long long>();
    ASSERT_GE(ns, 0);
    ASSERT_LT(ns, 1000000000LL);
    const long long total = sec * 1000000000LL + ns;
    ASSERT_GT(total, prev_ns) << "time_from_start must strictly increase at points[" << i << "]";
    prev_ns = total;
    EXPECT_NEAR(static_cast<double>(total), plan.samples[i].t * 1e9, 0.5);
    for (std::size_t k = 0; k < nj; ++k) {
      const auto kk = static_cast<Eigen::Index>(k);
      EXPECT_EQ(p["positions"][k].get<double>(), plan.samples[i].q[kk]);
      EXPECT_EQ(p["velocities"][k].get<double>(), plan.samples[i].qd[kk]);
      EXPECT_EQ(p["accelerations"][k].get<double>(), plan.samples[i].qdd[kk]);
      EXPECT_EQ(p["effort"][k].get<double>(), plan.samples[i].tau[kk]);
    }
  }
  // The contact schedule: who holds where, from when to when (from the plan's phases).
  const Json c = regrasp::io::read_file_strict(dir.file("traj.contacts.json"));
  EXPECT_EQ(c.at("format"), "regrasp-contacts/1");
  const Json& holds = c.at("holds");
  ASSERT_EQ(holds.size(), 3u);  // f1 [0, 1], f2 [0, 2] (kept through the regrasp), f3 [1, 2]
  EXPECT_EQ(holds[0].at("finger"), "f1");
  EXPECT_EQ(holds[0].at("t_end").get<double>(), 1.0);
  EXPECT_EQ(holds[1].at("finger"), "f2");
  EXPECT_EQ(holds[1].at("t_start").get<double>(), 0.0);
  EXPECT_EQ(holds[1].at("t_end").get<double>(), 2.0);
  EXPECT_EQ(holds[2].at("finger"), "f3");
  EXPECT_EQ(holds[2].at("point").get<std::vector<double>>(), (std::vector<double>{-0.5, 0.85}));
  ASSERT_EQ(c.at("transits").size(), 2u);
  EXPECT_EQ(c.at("transits")[0].at("finger"), "f3");
  EXPECT_EQ(c.at("transits")[1].at("finger"), "f1");
  EXPECT_EQ(c.at("events").size(), 1u);
}

TEST(Export, CsvHasOneColumnPerJointQuantityAndOneRowPerSample) {
  TempDir dir;
  const regrasp::Plan plan = regrasp::io::read_plan_file(kFixture);
  const Result r = run("export '" + kFixture + "' --format csv -o '" + dir.file("traj.csv") + "'", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto rows = lines(regrasp::test::read_text(dir.file("traj.csv")));
  ASSERT_EQ(rows.size(), plan.samples.size() + 1);
  const auto header = split(rows[0], ',');
  const std::size_t nj = plan.joint_names.size();
  ASSERT_EQ(header.size(), 1 + 4 * nj);
  EXPECT_EQ(header[0], "t");
  EXPECT_EQ(header[1], "f1/q1");
  EXPECT_EQ(header[1 + nj], "f1/qd1");
  EXPECT_EQ(header[1 + 2 * nj + 3], "f2/qdd2");
  EXPECT_EQ(header.back(), "f3/tau2");
  double prev = -1.0;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto cells = split(rows[i], ',');
    ASSERT_EQ(cells.size(), header.size()) << "row " << i;
    const double t = std::stod(cells[0]);
    EXPECT_GT(t, prev);
    prev = t;
    EXPECT_EQ(t, plan.samples[i - 1].t);
    EXPECT_EQ(std::stod(cells[1 + 3 * nj + 5]), plan.samples[i - 1].tau[5]);
  }
  const auto crows = lines(regrasp::test::read_text(dir.file("traj.contacts.csv")));
  ASSERT_EQ(crows.size(), 1u + 3u + 2u);  // header, 3 holds, 2 transits
  EXPECT_EQ(crows[0], "finger,mode,t_start,t_end,point_x,point_y");
  for (std::size_t i = 1; i < crows.size(); ++i) EXPECT_EQ(split(crows[i], ',').size(), 6u) << crows[i];
}

// The object stream: per sample the plan's pose, its central-difference velocity and the contact
// forces; the schedule's holds say when each fingertip touches and leaves (no handover windows in
// the fixture: t_contact = t_start, t_release = t_end).
TEST(Export, ObjectStreamCarriesPosesVelocitiesAndForces) {
  TempDir dir;
  const regrasp::Plan plan = regrasp::io::read_plan_file(kFixture);
  const Result r = run("export '" + kFixture + "' -o '" + dir.file("traj.json") + "'", dir);
  ASSERT_EQ(r.code, 0) << r.err;
  const Json o = regrasp::io::read_file_strict(dir.file("traj.object.json"));
  EXPECT_EQ(o.at("format"), "regrasp-object/1");
  const Json& samples = o.at("samples");
  ASSERT_EQ(samples.size(), plan.samples.size());
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const regrasp::PlanSample& s = plan.samples[i];
    EXPECT_EQ(samples[i].at("t").get<double>(), s.t);
    EXPECT_EQ(samples[i].at("pose")[2].get<double>(), s.pose.phi);
    ASSERT_EQ(samples[i].at("contact_forces").size(), s.contact_forces.size());
    for (std::size_t c = 0; c < s.contact_forces.size(); ++c) {
      EXPECT_EQ(samples[i].at("contact_forces")[c].at("finger"), s.contact_forces[c].finger);
      EXPECT_EQ(samples[i].at("contact_forces")[c].at("force")[1].get<double>(), s.contact_forces[c].force[1]);
    }
    if (i > 0 && i + 1 < samples.size()) {
      const double v = (plan.samples[i + 1].pose.phi - plan.samples[i - 1].pose.phi) / (plan.samples[i + 1].t - plan.samples[i - 1].t);
      EXPECT_NEAR(samples[i].at("velocity")[2].get<double>(), v, 1e-12);
    }
  }
  const Json c = regrasp::io::read_file_strict(dir.file("traj.contacts.json"));
  for (const Json& h : c.at("holds")) {
    EXPECT_EQ(h.at("t_contact").get<double>(), h.at("t_start").get<double>());
    EXPECT_EQ(h.at("t_release").get<double>(), h.at("t_end").get<double>());
  }
  // CSV: one row per sample, empty force cells for a finger that does not hold.
  const Result rc = run("export '" + kFixture + "' --format csv -o '" + dir.file("t.csv") + "' --object '" + dir.file("obj.csv") + "'", dir);
  ASSERT_EQ(rc.code, 0) << rc.err;
  EXPECT_FALSE(fs::exists(dir.file("t.object.csv")));
  const auto rows = lines(regrasp::test::read_text(dir.file("obj.csv")));
  ASSERT_EQ(rows.size(), plan.samples.size() + 1);
  EXPECT_EQ(rows[0], "t,x,y,phi,xd,yd,phid,f1/fx,f1/fy,f2/fx,f2/fy,f3/fx,f3/fy");
  const auto first = split(rows[1], ',');
  ASSERT_EQ(first.size(), 13u);
  EXPECT_EQ(first[11], "");  // f3 does not hold at t = 0
  EXPECT_EQ(std::stod(first[7]), plan.samples[0].contact_forces[0].force[0]);
  // The object stream may not overwrite another output.
  EXPECT_NE(run("export '" + kFixture + "' -o '" + dir.file("a.json") + "' --object '" + dir.file("a.json") + "'", dir).code, 0);
}

TEST(Export, BadPlanIsOneLineWithThePathAndNoOutput) {
  TempDir dir;
  Json doc = regrasp::io::read_file_strict(kFixture);
  doc["samples"][3]["tau"].erase(0);
  { std::ofstream(dir.file("bad.json")) << doc.dump(); }
  { std::ofstream(dir.file("keep.json")) << "previous"; }
  for (const char* format : {"joint-trajectory", "csv"}) {
    const Result r = run("export '" + dir.file("bad.json") + "' --format " + format + " -o '" + dir.file("out.x") + "'", dir);
    EXPECT_NE(r.code, 0);
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.err.rfind("regrasp: ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("samples[3].tau: expected an array of 6 elements, found 5"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.file("out.x")));
    EXPECT_FALSE(fs::exists(dir.file("out.contacts.json")));
    EXPECT_FALSE(fs::exists(dir.file("out.contacts.csv")));
    EXPECT_FALSE(fs::exists(dir.file("out.object.json")));
    EXPECT_FALSE(fs::exists(dir.file("out.object.csv")));
  }
  const Result r = run("export '" + dir.file("bad.json") + "' -o '" + dir.file("keep.json") + "'", dir);
  EXPECT_NE(r.code, 0);
  EXPECT_EQ(regrasp::test::read_text(dir.file("keep.json")), "previous");
  const Result missing = run("export '" + dir.file("nope.json") + "' -o '" + dir.file("o.json") + "'", dir);
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("cannot read file"), std::string::npos) << missing.err;
  EXPECT_FALSE(fs::exists(dir.file("o.json")));
}

TEST(Export, UnwritableDestinationFailsWithoutPartialFiles) {
  TempDir dir;
  const Result r = run("export '" + kFixture + "' -o '" + dir.file("no/such/dir/t.json") + "' --contacts '" +
                           dir.file("c.json") + "'",
                       dir);
  EXPECT_NE(r.code, 0);
  EXPECT_NE(r.err.find("cannot write"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.file("c.json")));
}
