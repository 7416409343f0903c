// The whole planning pipeline of `regrasp plan`, as a library call: the sequence search on the
// contact lattice (sequence_planner.hpp), the placement of every contact within its cell by the
// contact optimiser, the free fingers' transits with lazy repair, and the time-indexed plan
// (schedule.hpp).
//
// Lazy validation of the transits (as in LazyPRM): when a free finger cannot make its transit,
// the regrasp to blame (TransitPlan::blame_phase) is removed from the search and the search runs
// again, up to kMaxTransitRepairs times.
#pragma once

#include "core/model.hpp"
#include "core/plan.hpp"
#include "planner/sequence_planner.hpp"

#include <nlohmann/json.hpp>

#include <memory>
#include <string>

namespace regrasp::planner {

inline constexpr int kMaxTransitRepairs = 8;

// The sequence options a task asks for (objective, cells per face, require_improvement).
SequenceOptions sequence_options(const Task& task);

struct PlanTaskResult {
  bool ok = false;
  std::string error;                  // one line when not ok
  Plan plan;                          // when ok; summary.planning_seconds left 0
  SequenceResult lattice;             // the search's sequence (cell centres)
  SequenceResult sequence;            // with every contact placed in its cell
  PolishStats polish;
  int transit_repairs = 0;
  std::shared_ptr<SequenceModel> model;   // the lattice model (for evaluate_sequence)
  std::shared_ptr<SequenceModel> refine;  // the optimiser model
};

// Plans `task` (planar). `task_json` is embedded in the plan verbatim. Needs seed_ompl().
[[nodiscard]] PlanTaskResult plan_task(const Task& task, const nlohmann::json& task_json);

// A plan summary's free-form planner statistics.
nlohmann::json planner_statistics(const Task& task, const PlanTaskResult& r);

}  // namespace regrasp::planner
