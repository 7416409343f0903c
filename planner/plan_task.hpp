// The whole planning pipeline of `regrasp plan`, as a library call: the sequence search on the
// contact lattice (sequence_planner.hpp), the placement of every contact within its cell by the
// contact optimiser, the free fingers' transits with lazy repair, and the time-indexed plan
// (schedule.hpp).
//
// Lazy validation of the transits (as in LazyPRM): when a free finger cannot make its transit,
// the regrasp to blame (TransitPlan::blame_phase) is removed from the search and the search runs
// again, up to kMaxTransitRepairs times. A second failure in the same transit class (the
// finger, the switch, the faces of its ends and of the holding fingers; SequenceModel::
// transit_classes) removes the whole class: the search would otherwise offer the same regrasp a
// few centimetres away, where a finger boxed in by the others' links fails again. That is a
// heuristic: a search that runs out of sequences after it says so, and never calls the task
// infeasible.
//
// Completeness on the lattice: when the task's switches admit no sequence (the continuation
// analysis is exhaustive), the planner tries again with 1 .. planner.max_extra_regrasps regrasps
// inserted inside phases (each a movable switch with the phase's weights), over every way to
// place them, and keeps the best. "Infeasible" then means no such sequence on the lattice with
// working transits; the error names the rejection causes and what would widen the search. A plan
// is returned only when the project's plan reader and verifier accept it.
#pragma once

#include "planner/task_io.hpp"
#include "core/model.hpp"
#include "core/plan.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/transit.hpp"

#include <nlohmann/json.hpp>

#include <functional>
#include <memory>
#include <string>

namespace regrasp::planner {

// Work budget of the lazy transit repair: regrasps removed before the planner gives up with
// "budget exhausted" (never "infeasible": the lattice may still hold a sequence).
inline constexpr int kMaxTransitRepairs = 12;
// Work budget of the insertion of regrasps: ways to insert them tried on each lattice before the
// planner gives up with "budget ran out". 64 covers every way to insert up to 2 regrasps into up
// to 9 phases (9 + 45 ways), so that a task with the default max_extra_regrasps ends "infeasible"
// or plans rather than running out; the placement budget below still bounds the work.
inline constexpr int kMaxInsertionAttempts = 64;
// Work budget of one plan_task call: lattice placements (each a full grasp check across a phase)
// computed over all its attempts, on the task's lattice and on the finer one. The attempts on one
// lattice share their placements (SequenceModel::share), across the assignments of "auto" elbows
// too: a placement an earlier attempt computed for the same phase content and the same elbows
// of its fingers is taken over and not counted again. The baton takes about 1,000;
// proving a 3-finger box task infeasible on both lattices with its insertions takes tens of
// thousands.
inline constexpr int kPlacementBudget = 160000;

// The sequence options a task asks for (objective, cells per face, require_improvement).
SequenceOptions sequence_options(const Task& task);

struct PlanTaskResult {
  bool ok = false;
  // Solved (ok); Infeasible: no sequence on the lattices searched (with transit_classes > 0 the
  // claim rests on removing classes of regrasps, a heuristic, and error says so);
  // BudgetExhausted: a work budget ended the search first; TimeLimit: the wall-clock safeguard;
  // InvalidTask: the task was refused (a bad field, or no plan the verifier accepts can be built).
  SequenceStatus status = SequenceStatus::InvalidTask;
  std::string error;                  // one line when not ok
  Plan plan;                          // when ok; summary.planning_seconds left 0
  SequenceResult lattice;             // the search's sequence (cell centres)
  SequenceResult sequence;            // with every contact placed in its cell
  PolishStats polish;
  int transit_repairs = 0;
  int transit_classes = 0;            // classes of regrasps removed after two failed transits
  int elbow_assignments = 0;          // "elbow": "auto": the assignments tried (0: none is free)
  std::vector<int> elbows;            // every finger's elbow in the plan (with_elbows), when ok
  std::shared_ptr<SequenceModel> model;   // the lattice model (for evaluate_sequence)
  std::shared_ptr<SequenceModel> refine;  // the optimiser model
  // Per phase of the planned sequence: whether its switch was inserted by the planner inside a
  // task phase (planner.max_extra_regrasps); the model's task then has those extra phases.
  std::vector<bool> inserted;
  // The grasps and the free fingers' transits the plan was built from (when ok); the transits'
  // trajectories refer to model's task, so they live as long as `model`.
  std::vector<GraspPhase> phases;
  TransitPlan transits;
};

// Where a plan_task call is, for a progress line: called at the start of each search attempt
// (lattice, inserted regrasps) and of each transit repair, on the calling thread.
using PlanProgress = std::function<void(const std::string& stage)>;

// Plans `task` (planar). `task_json` is embedded in the plan verbatim. Seeds OMPL with the task's
// planner.seed first (seed_ompl), so every call is deterministic per its own seed; calls from
// several threads at once are not (one process-wide generator of seeds).
[[nodiscard]] PlanTaskResult plan_task(const Task& task, const nlohmann::json& task_json,
                                       const PlanProgress& progress = {});
// Plans a task built in memory: checked as a task file is (io::validate; a bad field gives
// ok = false and the reader's one-line error naming it, and nothing is planned) and embedded in
// the plan as io::task_to_json writes it.
[[nodiscard]] PlanTaskResult plan_task(const Task& task, const PlanProgress& progress = {});

// The assignments of the planar fingers' elbows that plan_task tries, in order, for a task whose
// fingers have "elbow": "auto" (Finger::elbow_auto; the others keep theirs): first, each free
// finger on the branch whose elbow stands farther from the object's centre when its fingertip
// is at the object's boundary point nearest its base at the start pose (pulled within reach),
// so that its links bend away from the object; then the assignments that flip one free finger
// from that, then two, and so on, ties in finger order.
// Each is a vector of every finger's elbow (+1 / -1). One assignment (every finger's own) when
// none is free.
std::vector<std::vector<int>> elbow_assignments(const Task& task);
// `task` with every finger's elbow set from `elbows` (one per finger) and none left "auto": the
// task a plan of plan_task was made for is with_elbows(task, result.elbows) (for add_plan_band).
Task with_elbows(Task task, const std::vector<int>& elbows);

// A plan summary's free-form planner statistics.
nlohmann::json planner_statistics(const Task& task, const PlanTaskResult& r);

}  // namespace regrasp::planner
