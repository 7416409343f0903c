// Reading and writing plan files (FORMATS.md "Plan file", format "regrasp-plan/1"; the fields are
// documented in core/plan.hpp).
//
// The reader is strict: unknown fields, wrong types, non-finite numbers, times that do not
// strictly increase, arrays whose length does not match joint_names (or the dimension), unknown
// finger names, a non-fixed sample rate and a sample that no phase covers are io::InputError
// with the JSON path, e.g.
//   samples[12].tau: expected an array of 4 elements, found 3
// The writer refuses any NaN or infinity (io::OutputError naming the path) and writes atomically.
#pragma once

#include "core/io/json_reader.hpp"
#include "core/plan.hpp"

#include <string>

namespace regrasp::io {

// Parses and validates a plan document; `root_path` prefixes every error path.
Plan plan_from_json(const Json& doc, const std::string& root_path = {});
Plan read_plan_file(const std::string& filename);

// Validates a Plan built in memory (e.g. by the planner) with the same rules as the reader.
void validate_plan(const Plan& plan);

// The plan as a JSON document. Throws OutputError on a non-finite number (with its path).
Json plan_to_json(const Plan& plan);
// plan_to_json, validated, written atomically (temp file + rename); no file on failure.
void write_plan_file(const Plan& plan, const std::string& filename);

// Fixed-rate check tolerance: consecutive sample spacings may differ by this much (s). Times are
// written with 17 significant digits, so a planner's k * dt grid is exact to ~1e-15 s; 1e-9 s
// leaves room for a grid computed as t0 + k * dt in a different order of operations.
inline constexpr double kSampleRateTolerance = 1e-9;

}  // namespace regrasp::io
