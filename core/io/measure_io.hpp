// `regrasp measure`'s result as JSON (core/io/FORMATS.md), shared by the command line and the
// Python bindings (tools/python).
#pragma once

#include "core/dynamics.hpp"
#include "core/measure.hpp"
#include "core/model.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace regrasp::io {

// {mu_T, singular_values (descending), directions {most_accurate, least_accurate},
// joint_angles {finger: [q...]} (contacts in the grasp's order), weights, time_normalised}, in that
// key order. time_normalised is {mu_T, tau, singular_values, directions} of the time-normalised
// measure (core/measure.hpp), or null where the grasp has no time scale (no gravity).
nlohmann::ordered_json measure_to_json(const Scene& scene, const Grasp& grasp, const MeasureReport& report);

// The one-line message of a failed evaluation: "<contacts_path>[i]: <cause>" for a status that
// names a contact, "<contacts_path>: <cause>" otherwise.
std::string eval_error_message(const EvalStatus& status, const std::string& contacts_path);

}  // namespace regrasp::io
