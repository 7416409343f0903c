// The planning pipeline (planner/plan_task.hpp).
#include "planner/plan_task.hpp"

#include "planner/schedule.hpp"
#include "planner/transit.hpp"

namespace regrasp::planner {

namespace {

std::vector<GraspPhase> grasp_phases(const Task& task, const SequenceModel& model, const SequenceResult& r) {
  std::vector<GraspPhase> out;
  for (std::size_t p = 0; p < r.grasps.size(); ++p) {
    GraspPhase g;
    g.from = model.phase_from(static_cast<int>(p));
    g.to = model.phase_to(static_cast<int>(p));
    g.weights = task.phases[p].weights;
    g.contacts = r.grasps[p].contacts();
    out.push_back(g);
  }
  return out;
}

}  // namespace

SequenceOptions sequence_options(const Task& task) {
  SequenceOptions opt;
  opt.objective = task.planner.objective == "min_mu" ? SequenceObjectiveKind::MinMu : SequenceObjectiveKind::Paper;
  opt.face_windows = task.planner.cells_per_face;
  opt.require_improvement = task.planner.require_improvement;
  opt.feasibility.servo_frequency = task.planner.servo_frequency;
  opt.feasibility.min_stiffness_ratio = task.planner.min_stiffness_ratio;
  opt.feasibility.squeeze_margin = task.planner.squeeze_margin;
  return opt;
}

PlanTaskResult plan_task(const Task& task, const nlohmann::json& task_json) {
  PlanTaskResult out;
  const SequenceOptions opt = sequence_options(task);
  // The search runs on the contact lattice (cell centres, cheap to check); the contact
  // optimiser then places every contact of the found sequence within its cell.
  out.model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  out.refine = std::make_shared<SequenceModel>(task, opt, PlaceContacts());
  SearchSettings settings;
  settings.iterations = static_cast<unsigned>(task.planner.iterations);
  settings.time_limit = task.planner.time_limit;
  settings.informed = true;
  auto search = [&] {
    out.polish = PolishStats();
    out.lattice = plan_sequence(out.model, settings);
    out.sequence = polish_sequence(out.model, out.refine, out.lattice, &out.polish);
    out.sequence.iterations = out.lattice.iterations;
    out.sequence.tree_states = out.lattice.tree_states;
    out.sequence.time_capped = out.lattice.time_capped;
    out.sequence.seconds = out.lattice.seconds;
  };
  search();
  if (!out.sequence.ok()) {
    out.error = "plan: " + out.sequence.message;
    return out;
  }
  std::vector<GraspPhase> phases = grasp_phases(task, *out.model, out.sequence);
  TransitPlan transits = plan_transits(task, phases, opt.feasibility.min_clearance);
  for (; !transits.ok && transits.blame_phase > 0 && out.transit_repairs < kMaxTransitRepairs; ++out.transit_repairs) {
    const auto b = static_cast<std::size_t>(transits.blame_phase);
    out.model->forbid(out.lattice.grasps[b - 1], out.lattice.grasps[b]);
    search();
    if (!out.sequence.ok()) {
      out.error = "plan: " + out.sequence.message + " (after removing " + std::to_string(out.transit_repairs + 1) +
                  " regrasps whose transit failed; last: " + transits.error + ")";
      return out;
    }
    phases = grasp_phases(task, *out.model, out.sequence);
    transits = plan_transits(task, phases, opt.feasibility.min_clearance);
  }
  if (!transits.ok) {
    out.error = "plan: " + transits.error;
    return out;
  }
  ScheduleInput in;
  in.task = &task;
  in.task_json = task_json;
  in.phases = phases;
  in.free_motions = transits.motions;
  in.rest = transits.rest;
  in.feasibility = opt.feasibility;
  ScheduleResult sched = build_schedule(in);
  if (!sched.ok) {
    out.error = sched.error;
    return out;
  }
  out.plan = std::move(sched.plan);
  out.plan.summary.status = "solved";
  out.plan.summary.planner = planner_statistics(task, out);
  out.ok = true;
  return out;
}

nlohmann::json planner_statistics(const Task& task, const PlanTaskResult& r) {
  return nlohmann::json{{"sequence", "RRTstar"},
                        {"transit", "RRTConnect"},
                        {"objective", task.planner.objective},
                        {"cost", r.sequence.cost},
                        {"score", r.sequence.score},
                        {"seed", task.planner.seed},
                        {"iterations", r.sequence.iterations},
                        {"tree_states", r.sequence.tree_states},
                        {"placements", r.sequence.placements},
                        {"grasp_checks", r.sequence.checks},
                        {"time_capped", r.sequence.time_capped},
                        {"cells_per_face", task.planner.cells_per_face},
                        {"servo_frequency", task.planner.servo_frequency},
                        {"optimised_contacts", r.polish.accepted},
                        {"optimiser_calls", r.polish.attempted},
                        {"transit_repairs", r.transit_repairs}};
}

}  // namespace regrasp::planner
