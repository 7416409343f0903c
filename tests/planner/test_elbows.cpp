// "elbow": "auto" (planner/plan_task.hpp, elbow_assignments and plan_task): the assignments the
// planner tries, against forward kinematics and counting; and a suite task whose written elbows
// admit no sequence, planned with them left to the planner. The plan is checked against the
// task with the chosen elbows written out (the same plan), against every assignment tried before
// it (each planned alone: none plans), and by the verifier through the plan's own task; and a
// task infeasible with every assignment, checked by exhaustive enumeration of each.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "core/shape.hpp"
#include "core/verify.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>
#include <vector>

namespace regrasp::planner {
namespace {

using Json = nlohmann::json;

Json suite_json(const std::string& name) {
  return io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/suite/" + name + ".json");
}
Json baton_json() { return io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json"); }

// The elbow joint's position of `finger` with its tip at `target` on branch `elbow`.
Vec3 elbow_point(Finger finger, int elbow, const Vec3& target) {
  finger.elbow = elbow;
  finger.elbow_auto = false;
  FingerVec q = FingerVec::Zero();
  EXPECT_EQ(inverse_kinematics(finger, 2, target, q), IkStatus::Ok);
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  return fk.joint_origin[1];
}

int flips(const std::vector<int>& a, const std::vector<int>& b) {
  int n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i] ? 1 : 0;
  return n;
}

}  // namespace

// Two of the baton's three fingers free: the four assignments of their elbows, each once, the
// third finger's as written; first the branches whose elbows stand farther from the baton's
// start (forward kinematics here), then the others by the number of fingers flipped.
TEST(ElbowAssignments, EveryAssignmentOnceThePreferredFirst) {
  Json j = baton_json();
  j["hand"]["fingers"][0]["elbow"] = "auto";
  j["hand"]["fingers"][2]["elbow"] = "auto";
  const Task task = io::parse_task(j);
  ASSERT_TRUE(task.scene.fingers[0].elbow_auto && !task.scene.fingers[1].elbow_auto && task.scene.fingers[2].elbow_auto);
  const std::vector<std::vector<int>> all = elbow_assignments(task);
  ASSERT_EQ(all.size(), 4u);
  std::set<std::vector<int>> distinct(all.begin(), all.end());
  EXPECT_EQ(distinct.size(), 4u);
  for (const std::vector<int>& a : all) {
    ASSERT_EQ(a.size(), 3u);
    EXPECT_EQ(a[1], task.scene.fingers[1].elbow);
    for (const int e : a) EXPECT_TRUE(e == 1 || e == -1);
  }
  // The fingertip at the boundary point nearest the base (the start pose turns the object; the
  // baton's points are within reach).
  const Pose& start = task.motion.start;
  const Vec3 centre = start.position;
  const PlanarShape shape(task.scene.object.shape);
  for (const int i : {0, 2}) {
    const Finger& f = task.scene.fingers[static_cast<std::size_t>(i)];
    const Vec2 local = Eigen::Rotation2Dd(-start.phi) * (f.base - centre.head<2>());
    Vec3 tip = centre;
    tip.head<2>() += Eigen::Rotation2Dd(start.phi) * shape.eval(shape.project(local)).p;
    const int e = all.front()[static_cast<std::size_t>(i)];
    EXPECT_GT((elbow_point(f, e, tip) - centre).norm(), (elbow_point(f, -e, tip) - centre).norm() + 1e-6)
        << f.name << ": the first assignment bends its links away from the object";
  }
  for (std::size_t k = 1; k < all.size(); ++k)
    EXPECT_LE(flips(all[k - 1], all.front()), flips(all[k], all.front())) << k;
  // No free finger: the task's own elbows, once.
  const Task fixed = io::parse_task(baton_json());
  const std::vector<std::vector<int>> one = elbow_assignments(fixed);
  ASSERT_EQ(one.size(), 1u);
  for (std::size_t i = 0; i < fixed.scene.fingers.size(); ++i) EXPECT_EQ(one[0][i], fixed.scene.fingers[i].elbow);
}

// A task with "auto" elbows is written back as such, and what needs a branch refuses one left
// open: the sequence model and the mu_T band (plan_task and with_elbows choose it first).
TEST(ElbowAssignments, AutoRoundTripsAndAnOpenBranchIsRefused) {
  Json j = baton_json();
  j["hand"]["fingers"][1]["elbow"] = "auto";
  const Task task = io::parse_task(j);
  const Json written = io::task_to_json(task);
  EXPECT_EQ(written["hand"]["fingers"][1]["elbow"], "auto");
  EXPECT_TRUE(io::parse_task(written).scene.fingers[1].elbow_auto);
  EXPECT_THROW((void)SequenceModel(task, sequence_options(task), place_at_cell_centres), std::invalid_argument);
  EXPECT_THROW(io::require_named_elbows(task.scene, "task"), io::InputError);
  const Task named = with_elbows(task, {1, -1, 1});
  EXPECT_FALSE(named.scene.fingers[1].elbow_auto);
  EXPECT_EQ(named.scene.fingers[1].elbow, -1);
  EXPECT_NO_THROW(io::require_named_elbows(named.scene, "task"));
}

// tasks/suite/box_cw_magnitude_120: with the elbows it was first written with (-1, +1, +1) no
// grasp holds its second phase; with "auto" it plans. The plan's task names the elbows chosen,
// the plan verifies, it is the plan of the task with those elbows written out, and every
// assignment before it in elbow_assignments' order fails alone.
TEST(ElbowAuto, PlansWhereTheWrittenElbowsDoNot) {
  const Json doc = suite_json("box_cw_magnitude_120");
  const Task task = io::parse_task(doc);
  for (const Finger& f : task.scene.fingers) ASSERT_TRUE(f.elbow_auto) << f.name;

  Json written = doc;
  const std::vector<int> original{-1, 1, 1};
  for (std::size_t i = 0; i < original.size(); ++i) written["hand"]["fingers"][i]["elbow"] = original[i];
  const PlanTaskResult fixed = plan_task(io::parse_task(written), written);
  EXPECT_FALSE(fixed.ok);
  EXPECT_EQ(fixed.status, SequenceStatus::Infeasible) << fixed.error;
  EXPECT_NE(fixed.error.find("\"elbow\": \"auto\""), std::string::npos) << "the hint: " << fixed.error;

  const PlanTaskResult r = plan_task(task, doc);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_EQ(r.elbows.size(), task.scene.fingers.size());
  for (std::size_t i = 0; i < r.elbows.size(); ++i) EXPECT_EQ(r.plan.task["hand"]["fingers"][i]["elbow"], r.elbows[i]);
  EXPECT_NE(r.elbows, original);
  const VerifyReport report = verify_plan(r.plan);
  EXPECT_TRUE(report.ok()) << format_report(report);

  const std::vector<std::vector<int>> all = elbow_assignments(task);
  ASSERT_GE(r.elbow_assignments, 1);
  ASSERT_LE(static_cast<std::size_t>(r.elbow_assignments), all.size());
  EXPECT_EQ(all[static_cast<std::size_t>(r.elbow_assignments - 1)], r.elbows);
  const auto written_out = [&](const std::vector<int>& elbows) {
    Json w = doc;
    for (std::size_t i = 0; i < elbows.size(); ++i) w["hand"]["fingers"][i]["elbow"] = elbows[i];
    return w;
  };
  for (int k = 0; k + 1 < r.elbow_assignments; ++k) {
    const Json w = written_out(all[static_cast<std::size_t>(k)]);
    const PlanTaskResult before = plan_task(io::parse_task(w), w);
    EXPECT_FALSE(before.ok) << "assignment " << k + 1 << " plans, yet a later one was taken";
  }
  const Json w = written_out(r.elbows);
  const PlanTaskResult same = plan_task(io::parse_task(w), w);
  ASSERT_TRUE(same.ok) << same.error;
  EXPECT_EQ(io::plan_to_json(same.plan)["samples"], io::plan_to_json(r.plan)["samples"]);
  EXPECT_EQ(io::plan_to_json(same.plan)["events"], io::plan_to_json(r.plan)["events"]);
  EXPECT_EQ(same.plan.task, r.plan.task);
}


// tasks/suite/circle_ccw_180_row3 with its elbows left open: no assignment plans, the status is
// infeasible and the line says how many were tried; exhaustive enumeration on both lattices,
// with each assignment written out here, finds no sequence either.
TEST(ElbowAuto, InfeasibleOnlyWhenEveryAssignmentIs) {
  Json doc = suite_json("circle_ccw_180_row3");
  for (auto& f : doc["hand"]["fingers"]) f["elbow"] = "auto";
  const Task task = io::parse_task(doc);
  const PlanTaskResult r = plan_task(task, doc);
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.status, SequenceStatus::Infeasible) << r.error;
  EXPECT_EQ(r.error.rfind("plan: infeasible", 0), 0u) << r.error;
  EXPECT_NE(r.error.find("the same with each of the 8 assignments of the \"auto\" elbows"), std::string::npos) << r.error;
  EXPECT_EQ(r.error.find("might widen it: \"elbow\""), std::string::npos) << "no hint to do what was done: " << r.error;
  EXPECT_EQ(r.elbow_assignments, 8);
  for (unsigned mask = 0; mask < 8; ++mask) {
    Task t = task;
    for (std::size_t i = 0; i < 3; ++i) {
      t.scene.fingers[i].elbow = (mask >> i) & 1U ? -1 : 1;
      t.scene.fingers[i].elbow_auto = false;
    }
    for (const int cells : {task.planner.cells_per_face, 2 * task.planner.cells_per_face}) {
      t.planner.cells_per_face = cells;
      auto model = std::make_shared<SequenceModel>(t, sequence_options(t), place_at_cell_centres);
      EXPECT_EQ(enumerate_sequences(model).status, SequenceStatus::Infeasible) << "assignment " << mask << ", " << cells;
    }
  }
}

}  // namespace regrasp::planner
