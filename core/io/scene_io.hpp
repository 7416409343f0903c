// Readers for the grasp file and for the manipulation task of a task file (FORMATS.md; the whole
// task file, planner block included, is planner/task_io.hpp's). Every reader validates the whole
// input before anything is computed and throws io::InputError naming the JSON path and the cause.
#pragma once

#include "core/io/json_reader.hpp"
#include "core/model.hpp"

#include <string>

namespace regrasp::io {

// Top-level keys of the shared blocks (dimension, gravity, hand, object, weights, output_point).
inline constexpr const char* kSceneKeys[] = {"dimension", "gravity", "hand", "object", "weights",
                                             "output_point", "description"};

// Reads the shared blocks of `root` (an object; the caller checks for unknown top-level keys).
// `weights_required`: grasp files need `weights`; task files carry them per phase.
// elbow_auto_allowed: a planar finger's "elbow" may be "auto" (task files; Finger::elbow_auto).
Scene read_scene(const Node& root, bool weights_required, bool elbow_auto_allowed);
// A plan's task names every elbow (+1 or -1): the planner wrote the branches it chose. Throws
// InputError at "<root_path>.hand.fingers[i].elbow" for an "auto" one.
void require_named_elbows(const Scene& scene, const std::string& root_path);

// Object pose: planar [x, y, phi]; spatial {position, quaternion [w, x, y, z]} or {position, rpy}.
Pose read_pose(const Node& node, int dimension);

// Weights: the diagonal of T, one per component of x_O, all > 0.
Eigen::VectorXd read_weights(const Node& node, int dimension);

// One contact {finger, point}; the point must lie on the object's boundary within
// kContactOnBoundaryTolerance. `used` tracks fingers already in contact (duplicates rejected).
inline constexpr double kContactOnBoundaryTolerance = 1e-6;
Contact read_contact(const Node& node, const Scene& scene, std::vector<bool>& used);
// Body-fixed point of the object (planar [x, y], spatial [x, y, z]).
Vec3 read_point(const Node& node, int dimension);
// A measure's name, "raw" or "time_normalised" (task files' planner.measure, the optimiser file's
// measure); the time-normalised one needs the scene's gravity (core/measure.hpp).
MeasureScale read_measure_scale(const Node& node, const Scene& scene);

struct GraspFile {
  Scene scene;
  Grasp grasp;
};

// Grasp file: shared blocks plus `pose` and `contacts`.
GraspFile parse_grasp(const Json& doc);
GraspFile read_grasp_file(const std::string& filename);

// The manipulation task of a task file: shared blocks plus `motion`, `phases`, `grasp_size` and
// `initial_fingers`. The file's `planner` block is accepted when it is an object and left to the
// planner's reader (planner/task_io.hpp io::parse_task, which reads the whole file).
ManipulationTask read_manipulation_task(const Node& root);
ManipulationTask parse_manipulation_task(const Json& doc);
// parse_manipulation_task of a document that sits at `root_path` in an enclosing one (a plan's
// embedded task: "task"): every error's path starts with it.
ManipulationTask parse_manipulation_task_at(const Json& doc, const std::string& root_path);

}  // namespace regrasp::io
