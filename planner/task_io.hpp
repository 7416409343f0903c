// The task file as a whole (core/io/FORMATS.md "Task file"): the manipulation task, read and
// written by the core (core/io/scene_io.hpp read_manipulation_task, core/io/scene_writer.hpp
// manipulation_task_to_json), and the `planner` block of the planner's settings (planner/task.hpp
// PlannerSettings), read and written here. Every reader validates the whole input before
// anything is computed and throws io::InputError naming the JSON path and the cause.
#pragma once

#include "core/io/json_reader.hpp"
#include "planner/task.hpp"

#include <string>

namespace regrasp::io {

// The most samples a task's plan may hold (motion.duration x planner.sample_rate): 100,000, e.g.
// 100 s at 1 kHz; beyond it the task is refused (at planner.sample_rate when given, else at
// motion.duration) before anything is allocated.
inline constexpr double kMaxPlanSamples = 1e5;

// A task file: the manipulation task and its `planner` block (every setting optional).
Task read_task(const Node& root);
Task parse_task(const Json& doc);
// parse_task of a document that sits at `root_path` in an enclosing one (a plan's embedded task:
// "task"): every error's path starts with it.
Task parse_task_at(const Json& doc, const std::string& root_path);
// A plan's embedded task (Plan::task, errors under "task."): parse_task_at with every elbow
// named (require_named_elbows; the planner writes the branches it chose).
Task parse_embedded_task(const Json& doc);
Task read_task_file(const std::string& filename);

// A task file (the manipulation task, then every planner setting written out, so that the
// document says exactly what the planner uses; an unset squeeze margin stays unset).
Json task_to_json(const Task& task);

// Checks a task built in memory as the task-file reader checks a file: throws io::InputError
// with the reader's one-line message and JSON path (e.g. "planner.cells_per_face: expected a
// count from 1 to 64, found 0") when a field is out of its range, a finger name is unknown, a
// switch lies outside the motion, and so on. A task that passes is one a file could hold.
void validate(const Task& task);

}  // namespace regrasp::io
