// regrasp plan TASK.json -o PLAN.json: the regrasp sequence (OMPL RRT* over grasps, contacts by
// the contact optimiser), the free fingers' transits and the time-indexed plan.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "planner/schedule.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/transit.hpp"
#include "tools/cli.hpp"
#include "tools/eval_error.hpp"

#include <chrono>
#include <tuple>
#include <iostream>

namespace regrasp::cli {
namespace {

// Searches re-run after a failed transit before the task is reported infeasible.
constexpr int kMaxTransitRepairs = 8;

using namespace regrasp::planner;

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

nlohmann::json sequence_json(const Task& task, const SequenceResult& r) {
  nlohmann::json j;
  j["status"] = r.ok() ? "solved" : "infeasible";
  if (!r.ok()) {
    j["message"] = r.message;
    return j;
  }
  nlohmann::json phases = nlohmann::json::array();
  for (std::size_t p = 0; p < r.grasps.size(); ++p) {
    nlohmann::json names = nlohmann::json::array();
    for (int i = 0; i < r.grasps[p].count; ++i) names.push_back(task.scene.fingers[r.grasps[p].finger[i]].name);
    phases.push_back({{"fingers", names}, {"mu_T_start", r.mu_start[p]}, {"mu_T_min", r.mu_min[p]}});
  }
  j["phases"] = phases;
  j["cost"] = r.cost;
  j["score"] = r.score;
  return j;
}

// The paper's Fig. 7 order for three fingers: 1-2, then 2-3, 3-1, 1-2 (finger 1 releases first).
FixedSequence paper_sequence(const Task& task) {
  FixedSequence s;
  const int n = static_cast<int>(task.scene.fingers.size());
  s.initial = {0, 1};
  int a = 0, b = 1;  // holders, a releases next
  for (std::size_t k = 1; k < task.phases.size(); ++k) {
    const int free = 3 - a - b;
    s.swaps.emplace_back(a, free);
    a = b;
    b = free;
  }
  (void)n;
  return s;
}

void setup_plan(CLI::App& sub) {
  struct Options {
    std::string task_file, out;
    bool compare_paper = false;
    bool no_timing = false;
    std::string objective;
  };
  auto o = std::make_shared<Options>();
  sub.add_option("TASK", o->task_file, "task file (FORMATS.md)")->required();
  sub.add_option("-o,--output", o->out, "plan file to write");
  sub.add_flag("--compare-paper", o->compare_paper,
               "also evaluate the paper's fixed sequence (fingers 1-2, 2-3, 3-1, 1-2) and print both objectives");
  sub.add_flag("--no-timing", o->no_timing, "write planning_seconds = 0 (byte-identical reruns)");
  sub.add_option("--objective", o->objective, "override planner.objective: paper | min_mu");
  sub.callback([o]() {
    const auto t0 = std::chrono::steady_clock::now();
    const nlohmann::json doc = load_or_fail([&] { return io::read_file_strict(o->task_file); });
    Task task = load_or_fail([&] { return io::parse_task(doc); });
    if (!o->objective.empty()) {
      if (o->objective != "paper" && o->objective != "min_mu")
        throw Failure("--objective: expected \"paper\" or \"min_mu\", found \"" + o->objective + "\"");
      task.planner.objective = o->objective;
    }
    if (task.scene.dimension != 2) throw Failure("dimension: regrasp plan supports planar tasks (dimension 2) only");
    if (o->out.empty() && !o->compare_paper) throw Failure("-o: expected an output plan file");
    seed_ompl(task.planner.seed);

    SequenceOptions opt;
    opt.objective = task.planner.objective == "min_mu" ? SequenceObjectiveKind::MinMu : SequenceObjectiveKind::Paper;
    opt.face_windows = task.planner.cells_per_face;
    opt.require_improvement = task.planner.require_improvement;
    // The search runs on the contact lattice (cell centres, cheap to check); the contact
    // optimiser then places every contact of the found sequence within its cell.
    auto model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
    auto refine = std::make_shared<SequenceModel>(task, opt, PlaceContacts());
    SearchSettings settings;
    settings.iterations = static_cast<unsigned>(task.planner.iterations);
    settings.time_limit = task.planner.time_limit;
    settings.informed = true;
    PolishStats polish;
    auto search = [&] {
      polish = PolishStats();
      const SequenceResult found = plan_sequence(model, settings);
      SequenceResult r = polish_sequence(model, refine, found, &polish);
      r.iterations = found.iterations;
      r.tree_states = found.tree_states;
      r.time_capped = found.time_capped;
      r.seconds = found.seconds;
      return std::make_pair(found, r);
    };
    auto [lattice_seq, seq] = search();

    if (o->compare_paper) {
      nlohmann::json cmp;
      cmp["objective"] = task.planner.objective;
      cmp["found"] = sequence_json(task, seq);
      if (task.scene.fingers.size() == 3 && task.grasp_size == 2) {
        const SequenceResult paper = polish_sequence(model, refine, evaluate_sequence(model, paper_sequence(task)));
        cmp["paper"] = sequence_json(task, paper);
      } else {
        cmp["paper"] = {{"status", "not applicable (needs 3 fingers, grasp_size 2)"}};
      }
      std::cout << cmp.dump(2) << "\n";
    }
    if (!seq.ok()) throw Failure("plan: " + seq.message, 2);
    if (o->out.empty()) return;

    // Lazy validation of the transits (as in LazyPRM): when a free finger cannot make its
    // transit, that regrasp is removed from the search and the search runs again.
    std::vector<GraspPhase> phases = grasp_phases(task, *model, seq);
    TransitPlan transits = plan_transits(task, phases, opt.feasibility.min_clearance);
    int repairs = 0;
    for (; !transits.ok && transits.blame_phase > 0 && repairs < kMaxTransitRepairs; ++repairs) {
      const auto b = static_cast<std::size_t>(transits.blame_phase);
      model->forbid(lattice_seq.grasps[b - 1], lattice_seq.grasps[b]);
      std::tie(lattice_seq, seq) = search();
      if (!seq.ok()) throw Failure("plan: " + seq.message + " (after removing " + std::to_string(repairs + 1) +
                                   " regrasps whose transit failed; last: " + transits.error + ")", 2);
      phases = grasp_phases(task, *model, seq);
      transits = plan_transits(task, phases, opt.feasibility.min_clearance);
    }
    if (!transits.ok) throw Failure("plan: " + transits.error, 2);

    ScheduleInput in;
    in.task = &task;
    in.task_json = doc;
    in.phases = phases;
    in.free_motions = transits.motions;
    in.rest = transits.rest;
    in.feasibility = opt.feasibility;
    ScheduleResult sched = build_schedule(in);
    if (!sched.ok) throw Failure(sched.error, 2);
    Plan& plan = sched.plan;
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    plan.summary.planning_seconds = o->no_timing ? 0.0 : seconds;
    plan.summary.status = "solved";
    plan.summary.planner = nlohmann::json{{"sequence", "RRTstar"},
                                          {"transit", "RRTConnect"},
                                          {"objective", task.planner.objective},
                                          {"cost", seq.cost},
                                          {"score", seq.score},
                                          {"seed", task.planner.seed},
                                          {"iterations", seq.iterations},
                                          {"tree_states", seq.tree_states},
                                          {"placements", seq.placements},
                                          {"cells_per_face", opt.face_windows},
                                          {"optimised_contacts", polish.accepted},
                                          {"optimiser_calls", polish.attempted},
                                          {"grasp_checks", seq.checks},
                                          {"time_capped", seq.time_capped},
                                          {"transit_repairs", repairs}};
    try {
      io::write_plan_file(plan, o->out);
    } catch (const std::exception& e) {
      throw Failure(std::string("-o: ") + e.what());
    }
    std::cout << "plan: " << plan.events.size() << " regrasps, min mu_T " << plan.summary.min_mu_T << ", "
              << plan.samples.size() << " samples -> " << o->out << "\n";
  });
}

const bool registered = add_command("plan", "plan a regrasp sequence and its time-indexed motion", setup_plan);

}  // namespace
}  // namespace regrasp::cli
