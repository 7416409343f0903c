// The task and grasp writers (core/io/scene_writer.hpp, planner/task_io.hpp) against the
// readers: every shipped task and grasp file, read, written and read again, gives the same task
// (angles to the rounding of the degree conversion); validate() refuses what the reader refuses,
// with the same path.
#include "core/io/scene_io.hpp"
#include "core/io/scene_writer.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

namespace regrasp::io {
namespace {

namespace fs = std::filesystem;

std::vector<fs::path> files_under(const std::string& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::recursive_directory_iterator(fs::path(REGRASP_SOURCE_DIR) / dir))
    if (e.is_regular_file() && e.path().extension() == ".json") out.push_back(e.path());
  return out;
}

bool is_task(const Json& doc) { return doc.is_object() && doc.contains("motion") && doc.contains("phases"); }

void expect_same_task(const Task& a, const Task& b, const std::string& what) {
  EXPECT_EQ(a.scene.fingers.size(), b.scene.fingers.size()) << what;
  for (std::size_t i = 0; i < a.scene.fingers.size() && i < b.scene.fingers.size(); ++i) {
    const Finger &fa = a.scene.fingers[i], &fb = b.scene.fingers[i];
    EXPECT_EQ(fa.name, fb.name) << what;
    EXPECT_EQ(fa.elbow, fb.elbow) << what;
    EXPECT_EQ(fa.base, fb.base) << what;
    EXPECT_EQ(fa.base_position, fb.base_position) << what;
    EXPECT_EQ(fa.joint_limits.size(), fb.joint_limits.size()) << what;
    EXPECT_EQ(fa.torque_limits, fb.torque_limits) << what;
    EXPECT_EQ(fa.link_radius, fb.link_radius) << what;
  }
  EXPECT_EQ(a.scene.object.mass, b.scene.object.mass) << what;
  EXPECT_EQ(a.scene.object.inertia_planar, b.scene.object.inertia_planar) << what;
  EXPECT_EQ(a.scene.object.friction, b.scene.object.friction) << what;
  EXPECT_EQ(a.scene.object.shape.type, b.scene.object.shape.type) << what;
  EXPECT_EQ(a.scene.object.shape.size, b.scene.object.shape.size) << what;
  EXPECT_EQ(a.scene.object.shape.radius, b.scene.object.shape.radius) << what;
  EXPECT_EQ(a.scene.object.shape.vertices.size(), b.scene.object.shape.vertices.size()) << what;
  EXPECT_EQ(a.scene.gravity, b.scene.gravity) << what;
  EXPECT_EQ(a.motion.start.position, b.motion.start.position) << what;
  EXPECT_EQ(a.motion.start.phi, b.motion.start.phi) << what;
  EXPECT_NEAR(a.motion.rotate, b.motion.rotate, 1e-12) << what;
  EXPECT_EQ(a.motion.duration, b.motion.duration) << what;
  ASSERT_EQ(a.phases.size(), b.phases.size()) << what;
  for (std::size_t i = 0; i < a.phases.size(); ++i) {
    EXPECT_NEAR(a.phases[i].from, b.phases[i].from, 1e-12) << what << " phase " << i;
    EXPECT_NEAR(a.phases[i].from_lo, b.phases[i].from_lo, 1e-12) << what << " phase " << i;
    EXPECT_NEAR(a.phases[i].from_hi, b.phases[i].from_hi, 1e-12) << what << " phase " << i;
    EXPECT_EQ(a.phases[i].movable(), b.phases[i].movable()) << what << " phase " << i;
    EXPECT_EQ(a.phases[i].weights, b.phases[i].weights) << what << " phase " << i;
  }
  EXPECT_EQ(a.grasp_size, b.grasp_size) << what;
  EXPECT_EQ(a.initial_fingers, b.initial_fingers) << what;
  const PlannerSettings &p = a.planner, &q = b.planner;
  EXPECT_EQ(p.seed, q.seed) << what;
  EXPECT_EQ(p.time_limit, q.time_limit) << what;
  EXPECT_EQ(p.iterations, q.iterations) << what;
  EXPECT_EQ(p.sample_rate, q.sample_rate) << what;
  EXPECT_EQ(p.objective, q.objective) << what;
  EXPECT_EQ(p.measure, q.measure) << what;
  EXPECT_EQ(p.cells_per_face, q.cells_per_face) << what;
  EXPECT_EQ(p.require_improvement, q.require_improvement) << what;
  EXPECT_EQ(p.servo_frequency, q.servo_frequency) << what;
  EXPECT_EQ(p.min_stiffness_ratio, q.min_stiffness_ratio) << what;
  EXPECT_EQ(p.squeeze_margin, q.squeeze_margin) << what;
  EXPECT_EQ(p.friction_margin, q.friction_margin) << what;
  EXPECT_EQ(p.mass_margin, q.mass_margin) << what;
  EXPECT_EQ(p.handover_time, q.handover_time) << what;
  EXPECT_EQ(p.max_extra_regrasps, q.max_extra_regrasps) << what;
}

TEST(SceneWriter, EveryShippedTaskReadsBackToItself) {
  int tasks = 0;
  for (const fs::path& f : files_under("tasks")) {
    const Json doc = read_file_strict(f.string());
    if (!is_task(doc)) continue;
    const Task t = parse_task(doc);
    const Json written = task_to_json(t);
    Task back;
    ASSERT_NO_THROW(back = parse_task(written)) << f;
    expect_same_task(t, back, f.string());
    EXPECT_NO_THROW(validate(t)) << f;
    ++tasks;
  }
  EXPECT_GE(tasks, 20);
}

TEST(SceneWriter, SettingsThatTheFilesLeaveOutRoundTrip) {
  Task t = read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json");
  t.motion.rotate = -t.motion.rotate;  // clockwise: written as magnitudes with a negative rotate_deg
  t.phases[2].from_lo = t.phases[2].from - 0.1;
  t.phases[2].from_hi = t.phases[2].from + 0.1;
  t.planner.squeeze_margin.reset();
  t.planner.friction_margin = 0.3;
  t.planner.mass_margin = 0.05;
  t.planner.handover_time = 0.2;
  t.planner.max_extra_regrasps = 0;
  t.planner.measure = MeasureScale::TimeNormalised;
  t.initial_fingers = {0, 2};
  const Json written = task_to_json(t);
  EXPECT_LT(written.at("motion").at("rotate_deg").get<double>(), 0.0);
  EXPECT_TRUE(written.at("phases").at(2).at("from_deg").is_array());
  EXPECT_FALSE(written.at("planner").contains("squeeze_margin"));
  const Task back = parse_task(written);
  expect_same_task(t, back, "edited baton");
}

// validate() gives the reader's one-line error with the JSON path of the bad field.
TEST(SceneWriter, ValidateNamesTheBadField) {
  const Task good = read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json");
  const auto refused = [](const Task& t) -> std::string {
    try {
      validate(t);
    } catch (const InputError& e) {
      return e.what();
    }
    return {};
  };
  EXPECT_EQ(refused(good), "");
  Task t = good;
  t.planner.cells_per_face = 0;
  EXPECT_EQ(refused(t), "planner.cells_per_face: expected a count from 1 to 64, found 0");
  t = good;
  t.phases[1].from = t.phases[1].from_lo = t.phases[1].from_hi = 4.0;  // beyond the 180 deg motion
  EXPECT_EQ(refused(t).rfind("phases[1].from_deg: switch angle", 0), 0u) << refused(t);
  t = good;
  t.scene.object.friction = -1.0;
  EXPECT_EQ(refused(t).rfind("object.friction:", 0), 0u) << refused(t);
  t = good;
  t.initial_fingers = {0, 7};
  EXPECT_EQ(refused(t), "initial_fingers[1]: unknown finger \"?\"");
  t = good;
  t.planner.cells_per_face = 65;
  EXPECT_EQ(refused(t), "planner.cells_per_face: expected a count from 1 to 64, found 65");
}

// The core reads the manipulation task of a task file and leaves the planner block to the
// planner's reader: a setting the planner does not know is refused there, not by the core, whose
// task (what the verifier checks a plan against) is the same with or without the block.
TEST(SceneWriter, TheCoreReadsTheManipulationTaskAndThePlannerItsSettings) {
  const Json baton = read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json");
  const Task whole = parse_task(baton);
  Json bad = baton;
  bad["planner"]["sead"] = 3;
  ManipulationTask core;
  ASSERT_NO_THROW(core = parse_manipulation_task(bad));
  try {
    (void)parse_task(bad);
    ADD_FAILURE() << "the planner reader accepted planner.sead";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("planner.sead: unknown field", 0), 0u) << e.what();
  }
  Json without = baton;
  without.erase("planner");
  const ManipulationTask bare = parse_manipulation_task(without);
  EXPECT_EQ(manipulation_task_to_json(core), manipulation_task_to_json(bare));
  EXPECT_EQ(manipulation_task_to_json(core), manipulation_task_to_json(whole));
  EXPECT_FALSE(manipulation_task_to_json(whole).contains("planner"));
  EXPECT_TRUE(task_to_json(whole).contains("planner"));
  // The block must still be an object for the core, at its path.
  Json not_object = baton;
  not_object["planner"] = 3;
  for (const auto& read : {std::function<void()>([&] { (void)parse_manipulation_task_at(not_object, "task"); }),
                           std::function<void()>([&] { (void)parse_task_at(not_object, "task"); })}) {
    try {
      read();
      ADD_FAILURE() << "a planner block that is a number was accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).rfind("task.planner: expected an object", 0), 0u) << e.what();
    }
  }
}

TEST(SceneWriter, EveryShippedGraspReadsBackToItself) {
  int grasps = 0;
  for (const fs::path& f : files_under("tasks")) {
    const Json doc = read_file_strict(f.string());
    if (!doc.is_object() || !doc.contains("contacts") || doc.contains("optimizer")) continue;
    const GraspFile g = parse_grasp(doc);
    GraspFile back;
    ASSERT_NO_THROW(back = parse_grasp(grasp_to_json(g))) << f;
    ASSERT_EQ(g.grasp.contacts.size(), back.grasp.contacts.size()) << f;
    for (std::size_t i = 0; i < g.grasp.contacts.size(); ++i) {
      EXPECT_EQ(g.grasp.contacts[i].finger, back.grasp.contacts[i].finger) << f;
      EXPECT_EQ(g.grasp.contacts[i].p_OC, back.grasp.contacts[i].p_OC) << f;
    }
    EXPECT_EQ(g.scene.weights, back.scene.weights) << f;
    ++grasps;
  }
  EXPECT_GE(grasps, 2);
}

}  // namespace
}  // namespace regrasp::io
