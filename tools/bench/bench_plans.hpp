// Plans the physics benchmarks replay: the example plan of the tests, and the plan file named by
// REGRASP_PHYSICS_PLAN (e.g. the baton twirl's, which the build does not plan).
#pragma once

#include "core/io/plan_io.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <optional>
#include <string>

namespace regrasp::bench {

inline const Plan& example_plan() {
  static const Plan plan = io::read_plan_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json");
  return plan;
}

// The plan of REGRASP_PHYSICS_PLAN; when it is not set, the benchmark is skipped with an error.
inline std::optional<Plan> env_plan(benchmark::State& state) {
  const char* file = std::getenv("REGRASP_PHYSICS_PLAN");
  if (!file || !*file) {
    state.SkipWithError("set REGRASP_PHYSICS_PLAN to a plan file");
    for (auto _ : state) {
    }
    return std::nullopt;
  }
  return io::read_plan_file(file);
}

}  // namespace regrasp::bench
