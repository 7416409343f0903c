// Writers for the grasp and task files (FORMATS.md): the inverse of scene_io.hpp's readers, for
// tasks and grasps built in memory (from C++ or Python) that must be embedded in a plan, saved,
// or checked like a file.
//
// Every optional field is written out, so that the document says exactly what the planner uses;
// an unset squeeze margin stays unset (it then follows the object's weight, planner/task.hpp).
// Angles are stored in radians and written in degrees (rotate_deg, from_deg; a switch range as
// [lo, hi]; switch angles as magnitudes): reading the document back gives the same task up to the
// rounding of that conversion (about 1e-16 rad).
#pragma once

#include "core/io/json_reader.hpp"
#include "core/io/scene_io.hpp"
#include "core/model.hpp"

namespace regrasp::io {

// The shared blocks (dimension, gravity, hand, object, weights when set, output_point).
Json scene_to_json(const Scene& scene);
// An object pose: planar [x, y, phi]; spatial {position, quaternion [w, x, y, z]}.
Json pose_to_json(const Pose& pose, int dimension);
// A grasp file.
Json grasp_to_json(const GraspFile& grasp);
// The manipulation task's part of a task file (the shared blocks, motion, phases, grasp_size,
// initial_fingers when set); planner/task_io.hpp io::task_to_json adds the planner block.
Json manipulation_task_to_json(const ManipulationTask& task);

}  // namespace regrasp::io
