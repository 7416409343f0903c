// regrasp plan TASK.json -o PLAN.json: the regrasp sequence (OMPL RRT* over grasps, contacts by
// the contact optimiser), the free fingers' transits and the time-indexed plan, and, unless
// --no-band, the band of mu_T under contact-placement errors at every sample (planner/
// mu_band.hpp; options in tools/band_cli.hpp), printed one line per phase.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "planner/mu_band.hpp"
#include "planner/plan_task.hpp"
#include "tools/band_cli.hpp"
#include "tools/cli.hpp"
#include "tools/eval_error.hpp"
#include "tools/progress.hpp"
#include "planner/task_io.hpp"

#include <algorithm>
#include <chrono>
#include <iostream>
#include <optional>

namespace regrasp::cli {
namespace {

using namespace regrasp::planner;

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
    std::optional<unsigned> seed;
    bool no_band = false;
    BandCli band;
  };
  auto o = std::make_shared<Options>();
  sub.add_option("TASK", o->task_file, "task file (core/io/FORMATS.md)")->required();
  sub.add_option("-o,--output", o->out, "plan file to write");
  sub.add_flag("--compare-paper", o->compare_paper,
               "also evaluate the paper's fixed sequence (fingers 1-2, 2-3, 3-1, 1-2) and print both objectives");
  sub.add_flag("--no-timing", o->no_timing, "write planning_seconds = 0 and the band's seconds = 0 (byte-identical reruns)");
  sub.add_option("--objective", o->objective, "override planner.objective: paper | min_mu");
  sub.add_option("--seed", o->seed, "override planner.seed (recorded in the plan's embedded task)");
  auto* no_band = sub.add_flag("--no-band", o->no_band,
                               "do not compute the mu_T band under contact errors (planner/mu_band.hpp)");
  o->band.add(sub);
  for (const char* name : {"--band-delta", "--band-friction", "--band-grid", "--band-every"})
    sub.get_option(name)->excludes(no_band);
  sub.callback([o]() {
    const auto t0 = std::chrono::steady_clock::now();
    nlohmann::json doc = load_or_fail([&] { return io::read_file_strict(o->task_file); });
    if (o->seed) {
      if (doc.is_object() && (!doc.contains("planner") || doc["planner"].is_object())) doc["planner"]["seed"] = *o->seed;
    }
    Task task = load_or_fail([&] { return io::parse_task(doc); });
    if (!o->objective.empty()) {
      const std::optional<Objective> objective = objective_from_name(o->objective);
      if (!objective) throw Failure("--objective: expected \"paper\" or \"min_mu\", found \"" + o->objective + "\"");
      task.planner.objective = *objective;
    }
    if (task.scene.dimension != 2) throw Failure("dimension: regrasp plan supports planar tasks (dimension 2) only");
    if (o->out.empty() && !o->compare_paper) throw Failure("-o: expected an output plan file");
    const BandOptions band = o->band.options();

    PlanTaskResult r;
    {
      ProgressLine line;
      r = plan_task(task, doc, [&](const std::string& stage) { line.show("plan: " + stage); });
    }
    if (o->compare_paper) {
      nlohmann::json cmp;
      cmp["objective"] = objective_name(task.planner.objective);
      cmp["found"] = sequence_json(task, r.sequence);
      if (task.scene.fingers.size() == 3 && task.grasp_size == 2) {
        const SequenceResult paper = polish_sequence(r.model, r.refine, evaluate_sequence(r.model, paper_sequence(task)));
        cmp["paper"] = sequence_json(task, paper);
      } else {
        cmp["paper"] = {{"status", "not applicable (needs 3 fingers, grasp_size 2)"}};
      }
      std::cout << cmp.dump(2) << "\n";
    }
    if (!r.ok) throw Failure(r.error, 2);
    if (o->out.empty()) return;
    Plan& plan = r.plan;
    if (!o->no_band) {
      try {
        add_plan_band(with_elbows(task, r.elbows), plan, band);
      } catch (const std::invalid_argument& e) {
        throw Failure(std::string("mu_T band: ") + e.what(), 2);
      }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    plan.summary.planning_seconds = o->no_timing ? 0.0 : seconds;
    if (o->no_timing && plan.summary.mu_T_band) plan.summary.mu_T_band->seconds = 0.0;
    try {
      io::write_plan_file(plan, o->out);
    } catch (const std::exception& e) {
      throw Failure(std::string("-o: ") + e.what());
    }
    std::cout << "plan: " << plan.events.size() << " regrasps, min mu_T " << plan.summary.min_mu_T;
    if (task.planner.measure == MeasureScale::TimeNormalised) {  // the value the planner maximised
      double lo = 1.0;
      for (const PlanSample& s : plan.samples)
        if (s.mu_T_normalised) lo = std::min(lo, *s.mu_T_normalised);
      std::cout << " (time-normalised " << lo << ")";
    }
    std::cout << ", " << plan.samples.size() << " samples -> " << o->out << "\n";
    if (r.elbow_assignments > 0) {  // "elbow": "auto" (planner/plan_task.hpp elbow_assignments)
      std::cout << "elbows:";
      for (std::size_t i = 0; i < task.scene.fingers.size(); ++i)
        if (task.scene.fingers[i].elbow_auto)
          std::cout << " " << task.scene.fingers[i].name << (r.elbows[i] > 0 ? " +1" : " -1");
      std::cout << " (assignment " << r.elbow_assignments << " of " << elbow_assignments(task).size()
                << " of the \"auto\" elbows)\n";
    }
    if (plan.summary.mu_T_band) {
      const PlanBandSettings& b = *plan.summary.mu_T_band;
      std::cout << "mu_T band: contacts +-" << b.delta << " m along the surface (" << b.grid << " offsets each), holding at "
                << 100.0 * (1.0 - b.friction_fraction) << " % of mu, " << b.seconds << " s\n";
      for (const std::string& line : band_report(plan)) std::cout << "  " << line << "\n";
    }
  });
}

const bool registered = add_command("plan", "plan a regrasp sequence and its time-indexed motion", setup_plan);

}  // namespace
}  // namespace regrasp::cli
