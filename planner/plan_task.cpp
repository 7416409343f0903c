// The planning pipeline (planner/plan_task.hpp).
#include "planner/plan_task.hpp"

#include "core/build_info.hpp"
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/io/scene_writer.hpp"
#include "core/kinematics.hpp"
#include "core/shape.hpp"
#include "core/verify.hpp"
#include "planner/schedule.hpp"
#include "planner/transit.hpp"

#include <algorithm>
#include <chrono>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <unordered_map>

namespace regrasp::planner {

namespace {

std::vector<GraspPhase> grasp_phases(const Task& task, const SequenceModel& model, const SequenceResult& r,
                                     const std::vector<bool>& inserted) {
  std::vector<GraspPhase> out;
  for (std::size_t p = 0; p < r.grasps.size(); ++p) {
    GraspPhase g;
    g.from = model.node_from(r.grasps[p]);
    g.to = model.node_to(r.grasps[p]);
    g.weights = task.phases[p].weights;
    g.contacts = r.grasps[p].contacts();
    g.inserted = p < inserted.size() && inserted[p];
    if (p > 0) g.handover_half = model.handover_half_width(static_cast<int>(p));
    out.push_back(g);
  }
  return out;
}

// One attempt: the search on `task` (the user's task, or one with inserted regrasps), lazy
// transit repair, the schedule.
struct Attempt {
  Task task;
  std::vector<bool> inserted;  // per phase of `task`: its switch was inserted by the planner
  PlanTaskResult result;
  std::vector<GraspPhase> phases;
  TransitPlan transits;
  SequenceStatus status = SequenceStatus::InvalidTask;
};

// The plan of a sequence whose transits succeeded, read back and verified. On a verifier
// violation, `blame` is the switch to blame (the last one at or before the violation, >= 1), or
// 0 when the violation lies before the first window.
bool build_and_check(Attempt& at, const nlohmann::json& task_json, const SequenceOptions& opt, int& blame) {
  PlanTaskResult& out = at.result;
  blame = 0;
  ScheduleInput in;
  in.task = &at.task;
  in.task_json = task_json;
  in.phases = at.phases;
  in.free_motions = at.transits.motions;
  in.rest = at.transits.rest;
  in.feasibility = opt.feasibility;
  ScheduleResult sched = build_schedule(in);
  if (!sched.ok) {
    out.error = sched.error;
    return false;
  }
  Plan plan = std::move(sched.plan);
  // The planner never hands out a plan its own reader or verifier refuses.
  try {
    io::plan_from_json(io::plan_to_json(plan));
  } catch (const std::exception& e) {
    out.error = std::string("plan: internal error: the planned schedule does not read back: ") + e.what();
    return false;
  }
  VerifyReport report;
  try {
    report = verify_plan(plan);
  } catch (const std::exception& e) {
    out.error = std::string("plan: the plan cannot be verified: task_json: ") + e.what();
    return false;
  }
  if (!report.ok()) {
    std::string first;
    double t = 0.0;
    for (const CheckResult& c : report.checks)
      if (c.violations > 0 && first.empty()) {
        first = c.name + (c.listed.empty() ? std::string() : ": " + c.listed.front().message);
        t = c.listed.empty() ? c.worst_t : c.listed.front().t;
      }
    out.error = "plan: the planned schedule fails verification (" + first + ")";
    for (std::size_t e = 0; e < plan.events.size(); ++e) {
      const double start = plan.events[e].t_contact ? *plan.events[e].t_contact : plan.events[e].t;
      if (start <= t + 1e-9) blame = static_cast<int>(e) + 1;
    }
    return false;
  }
  out.plan = std::move(plan);
  return true;
}

// The class (SequenceModel::transit_classes) of the transit that failed in `tp`, on the lattice
// sequence `g`; empty when no regrasp determines it.
std::string failed_transit_class(const SequenceModel& model, const std::vector<GraspNode>& g, const TransitPlan& tp) {
  const int n = static_cast<int>(g.size());
  const int p = tp.failed_from, q = tp.failed_to;
  if (tp.failed_finger < 0 || p < 0 || q <= p || q > n) return {};
  const auto at = [&](int i) -> const GraspNode& { return g[static_cast<std::size_t>(i)]; };
  if (tp.start_blocked && p > 0) return model.transit_class('R', at(p - 1), at(p));
  if (tp.goal_blocked && !tp.start_blocked && q < n) return model.transit_class('A', at(q - 1), at(q));
  if (p > 0 && q == p + 1 && q < n) {
    const GraspNode& before = at(p - 1);
    for (int i = 0; i < before.count; ++i)
      if (before.finger[static_cast<std::size_t>(i)] == tp.failed_finger)
        return model.transit_class('C', at(p), at(q), &before.point[static_cast<std::size_t>(i)]);
  }
  if (p == 0 && q < n) return model.transit_class('I', at(q - 1), at(q));
  if (p > 0) return model.transit_class('O', at(p - 1), at(p));  // free to the end, or for several phases
  return {};
}

using Clock = std::chrono::steady_clock;

void search_attempt(Attempt& at, int placement_budget, Clock::time_point deadline, const nlohmann::json& task_json,
                    const PlanProgress& progress, const std::string& stage,
                    const std::shared_ptr<SharedPlacements>& shared) {
  PlanTaskResult& out = at.result;
  const Task& task = at.task;
  SequenceOptions opt = sequence_options(task);
  opt.max_placements = std::max(0, placement_budget);
  out.model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  out.model->share(shared);
  out.refine = std::make_shared<SequenceModel>(task, opt, PlaceContacts());
  SearchSettings settings;
  settings.iterations = static_cast<unsigned>(task.planner.iterations);
  settings.time_limit = task.planner.time_limit;
  settings.deadline = deadline;  // the limit covers the whole call, not each search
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
  if (progress) progress(stage + ": search");
  search();
  std::unordered_map<std::string, int> class_failures;
  // Lazy validation: a regrasp whose transit fails, or after which the finished plan fails the
  // verifier (a check the lattice does not make, e.g. a link near a contact during a retreat), is
  // removed from the lattice and the search runs again, until a sequence plans and verifies,
  // the lattice has no sequence left, or the repair budget is spent.
  // Between the stages of the repair loop (each bounded by its own work budget; the search also
  // stops at the deadline itself), the whole call's wall-clock safeguard.
  const auto out_of_time = [&](const std::string& what) {
    if (Clock::now() <= deadline) return false;
    at.status = SequenceStatus::TimeLimit;
    out.error = "plan: " + time_limit_message(task.planner.time_limit, "the planning before " + what + " (" + stage + ")");
    return true;
  };
  while (out.sequence.ok()) {
    if (out_of_time("the transits of sequence " + std::to_string(out.transit_repairs + 1))) return;
    at.phases = grasp_phases(task, *out.model, out.sequence, at.inserted);
    // Planned in the model's copy of the task: the trajectories refer to its scene, which the
    // result's model keeps alive.
    at.transits = plan_transits(out.model->task(), at.phases, opt.feasibility.min_clearance);
    std::string failure;
    int blame = at.transits.blame_phase;
    if (at.transits.ok) {
      if (out_of_time("building and verifying the plan of sequence " + std::to_string(out.transit_repairs + 1))) return;
      if (build_and_check(at, task_json, opt, blame)) break;
      failure = out.error;
      if (blame <= 0) {
        at.status = SequenceStatus::InvalidTask;
        return;
      }
    } else {
      failure = at.transits.error;
      if (at.transits.time_capped) {
        at.status = SequenceStatus::TimeLimit;
        out.error = "plan: " + failure;
        return;
      }
      if (blame <= 0) {  // no regrasp to blame (a finger that is never used)
        at.status = SequenceStatus::InvalidTask;
        out.error = "plan: " + failure;
        return;
      }
    }
    if (out.transit_repairs >= kMaxTransitRepairs) {
      at.status = SequenceStatus::BudgetExhausted;
      out.error = "plan: " + std::to_string(out.transit_repairs) +
                  " regrasps removed for failed transits or checks, budget exhausted; last: " + failure;
      return;
    }
    const auto b = static_cast<std::size_t>(blame);
    out.model->forbid(out.lattice.grasps[b - 1], out.lattice.grasps[b]);
    if (!at.transits.ok) {
      // The second failure of a transit class removes the whole class (SequenceModel::
      // transit_classes): a heuristic, so a search that then runs out of sequences says so.
      const std::string key = failed_transit_class(*out.model, out.lattice.grasps, at.transits);
      if (!key.empty() && ++class_failures[key] == 2) {
        out.model->forbid_class(key);
        ++out.transit_classes;
      }
    }
    ++out.transit_repairs;
    if (out_of_time("search " + std::to_string(out.transit_repairs + 1))) return;
    if (progress)
      progress(stage + ": repair " + std::to_string(out.transit_repairs) + " of " + std::to_string(kMaxTransitRepairs));
    search();
    if (!out.sequence.ok()) {
      out.sequence.message += " (after removing " + std::to_string(out.transit_repairs) +
                              " regrasps whose transit or check failed" +
                              (out.transit_classes > 0
                                   ? " and " + std::to_string(out.transit_classes) +
                                         " classes of regrasps whose transits failed twice, which is not a proof"
                                   : std::string()) +
                              "; last: " + failure + ")";
    }
  }
  at.status = out.sequence.status;
  if (!out.sequence.ok()) {
    out.error = "plan: " + out.sequence.message;
    if (at.status == SequenceStatus::Infeasible && out.transit_classes > 0)
      out.error = "plan: no sequence is left once the classes of regrasps whose transits failed twice are removed "
                  "(a heuristic, not a proof of infeasibility): " + out.sequence.message;
  } else {
    out.error.clear();
  }
}

// The task with `splits[j]` regrasps inserted inside phase j, at i / (m + 1) of the phase
// (i = 1 .. m), with phase j's weights. Fixed angles: a movable inserted switch would multiply the
// lattice by its grid, and every placement of the insertions is searched anyway.
Task with_inserted(const Task& task, const std::vector<int>& splits, std::vector<bool>& inserted) {
  Task t = task;
  t.phases.clear();
  inserted.clear();
  const double total = std::abs(task.motion.rotate);
  for (std::size_t j = 0; j < task.phases.size(); ++j) {
    t.phases.push_back(task.phases[j]);
    inserted.push_back(false);
    const double a = task.phases[j].from_hi;
    const double b = j + 1 < task.phases.size() ? task.phases[j + 1].from_lo : total;
    const int m = splits[j];
    for (int i = 1; i <= m; ++i) {
      Phase ph = task.phases[j];
      ph.from = ph.from_lo = ph.from_hi = a + (b - a) * i / (m + 1);
      t.phases.push_back(ph);
      inserted.push_back(true);
    }
  }
  return t;
}

// Every way to insert `extra` regrasps into `phases` phases (multisets), those nearest to the
// phase `failing` (where the sequences without insertions die out) first: the distance of a way
// is the sum over its insertions of |phase - failing|, ties in lexicographic order.
std::vector<std::vector<int>> splits_of(int phases, int extra, int failing) {
  std::vector<std::vector<int>> out;
  std::vector<int> s(static_cast<std::size_t>(phases), 0);
  std::function<void(int, int)> rec = [&](int j, int left) {
    if (j == phases - 1) {
      s[static_cast<std::size_t>(j)] = left;
      out.push_back(s);
      return;
    }
    for (int k = left; k >= 0; --k) {
      s[static_cast<std::size_t>(j)] = k;
      rec(j + 1, left - k);
    }
  };
  rec(0, extra);
  auto distance = [&](const std::vector<int>& v) {
    int d = 0;
    for (int j = 0; j < phases; ++j) d += v[static_cast<std::size_t>(j)] * std::abs(j - failing);
    return d;
  };
  std::stable_sort(out.begin(), out.end(),
                   [&](const std::vector<int>& a, const std::vector<int>& b) { return distance(a) < distance(b); });
  return out;
}

// The finest lattice a task file may ask for (core/io/scene_io.cpp), also the cap of the
// refinement in plan_task.
constexpr int kMaxCellsPerFace = 64;

}  // namespace

SequenceOptions sequence_options(const Task& task) {
  SequenceOptions opt;
  opt.objective = task.planner.objective;
  opt.face_windows = task.planner.cells_per_face;
  opt.require_improvement = task.planner.require_improvement;
  opt.feasibility.servo_frequency = task.planner.servo_frequency;
  opt.feasibility.min_stiffness_ratio = task.planner.min_stiffness_ratio;
  opt.feasibility.squeeze_margin = squeeze_margin(task);
  opt.feasibility.friction_margin = task.planner.friction_margin;
  opt.feasibility.mass_margin = task.planner.mass_margin;
  opt.feasibility.measure = task.planner.measure;
  // The look-ahead pays where a regrasp keeps two or more contacts, which the next phase's
  // prefilter often refuses together (random grasp-3 tasks 1 and 9 of tools/random_tasks, two
  // at a time: 17.5 -> 8.7 s and 3.3 -> 0.7 s); with one kept contact it rarely refuses anything
  // and its prefilter calls cost (random grasp-2 task 13, infeasible, alone: 63 -> 71 s), so grasp
  // size 2 goes without it.
  opt.look_ahead = task.grasp_size >= 3;
  return opt;
}

PlanTaskResult plan_task(const Task& task, const PlanProgress& progress) {
  nlohmann::json doc;
  try {
    doc = io::task_to_json(task);
    (void)io::parse_task(doc);
  } catch (const std::exception& e) {  // io::InputError naming the field, or a shape the writer does not know
    PlanTaskResult bad;
    bad.error = std::string("task: ") + e.what();
    return bad;
  }
  return plan_task(task, doc, progress);
}

namespace {

// plan_task with every elbow named: `budget` (placements) and `deadline` are the whole call's.
// elbows_chosen: the elbows are an assignment of plan_task's (no hint to set them "auto").
// `stores`: the placements shared on each lattice (SequenceModel::share), by the attempts of this
// call and of the calls for the other elbow assignments (a placement names its fingers' elbows).
PlanTaskResult plan_named_elbows(const Task& task, const nlohmann::json& task_json, const PlanProgress& progress,
                                 int& budget, Clock::time_point deadline, bool elbows_chosen,
                                 const std::vector<std::shared_ptr<SharedPlacements>>& stores) {
  (void)seed_ompl(task.planner.seed);  // every call from its own seed, whatever ran before
  // On the task's lattice, then (when that admits no sequence) on one twice as fine, since a grasp
  // that only holds near a corner or an edge may have no cell centre there: the task's own
  // switches first; only when they admit no sequence (proved on the lattice), the same with 1,
  // 2, ... max_extra_regrasps regrasps inserted inside phases, in the order of splits_of()
  // (nearest to the phase where the sequences died out first). The first way that plans is taken.
  // Attempts stay where they are built: the schedule is built from their own task.
  std::vector<int> lattices{task.planner.cells_per_face};
  if (task.planner.cells_per_face * 2 <= kMaxCellsPerFace) lattices.push_back(task.planner.cells_per_face * 2);
  const auto at_lattice = [](Task t, int cells) {
    t.planner.cells_per_face = cells;
    return t;
  };
  // One placement budget for the whole call, shared by the attempts in turn, and one wall-clock
  // safeguard (planner.time_limit): reaching it ends the call with TimeLimit, whatever stage it is in.
  std::unique_ptr<Attempt> best_ptr;
  int failing = 0, tried = 0, searched = 0;
  std::size_t tried_lattices = 0;
  const auto settled = [](const Attempt& at) {
    return at.result.sequence.ok() || at.status == SequenceStatus::TimeLimit ||
           at.status == SequenceStatus::BudgetExhausted;
  };
  for (std::size_t li = 0; li < lattices.size(); ++li) {
    tried_lattices = li + 1;
    auto own = std::make_unique<Attempt>();
    own->task = at_lattice(task, lattices[li]);
    own->inserted.assign(task.phases.size(), false);
    const std::string lattice = std::to_string(lattices[li]) + " cells per face";
    // The attempts on one lattice share their placements (SequenceModel::share): an insertion
    // changes one or two phases, and the others are placed once for all the attempts.
    const std::shared_ptr<SharedPlacements>& shared = stores.at(li);
    search_attempt(*own, budget, deadline, task_json, progress, lattice, shared);
    ++searched;
    budget -= own->result.model ? own->result.model->placements() : 0;
    if (li == 0)
      failing = std::clamp(own->result.model ? own->result.model->deepest_phase() : 0, 0,
                           static_cast<int>(task.phases.size()) - 1);
    const bool infeasible = own->status == SequenceStatus::Infeasible;
    if (!best_ptr || !infeasible) best_ptr = std::move(own);
    if (!infeasible) break;
    // The insertions on this lattice; true when they settle the call (a plan, or a budget).
    const auto insertions = [&]() {
      int attempts = 0;
      for (int extra = 1; extra <= task.planner.max_extra_regrasps; ++extra) {
        tried = std::max(tried, extra);
        for (const auto& splits : splits_of(static_cast<int>(task.phases.size()), extra, failing)) {
          if (++attempts > kMaxInsertionAttempts) {
            if (li + 1 < lattices.size()) return false;  // on to the finer lattice
            best_ptr->status = SequenceStatus::BudgetExhausted;
            best_ptr->result.error = "plan: no sequence with the task's switches; the budget of " +
                                     std::to_string(kMaxInsertionAttempts) +
                                     " ways to insert regrasps ran out before every way was tried (" +
                                     best_ptr->result.sequence.message + ")";
            return true;
          }
          auto at = std::make_unique<Attempt>();
          at->task = at_lattice(with_inserted(task, splits, at->inserted), lattices[li]);
          search_attempt(*at, budget, deadline, task_json, progress,
                         lattice + ", " + std::to_string(extra) + " inserted, way " + std::to_string(attempts) + " of " +
                             std::to_string(kMaxInsertionAttempts),
                         shared);
          ++searched;
          budget -= at->result.model ? at->result.model->placements() : 0;
          if (settled(*at)) {
            best_ptr = std::move(at);
            return true;
          }
        }
      }
      return false;
    };
    if (insertions()) break;
  }
  Attempt& best = *best_ptr;
  PlanTaskResult out = std::move(best.result);
  const Task& planned = best.task;
  if (!out.sequence.ok() || best.status != SequenceStatus::Solved || out.plan.samples.empty()) {
    if (out.error.empty()) out.error = "plan: " + out.sequence.message;
    // The placement count in the message is the last attempt's; the budget is the call's.
    if (best.status == SequenceStatus::BudgetExhausted && budget <= 0 && searched > 1)
      out.error += " (the call's budget of " + std::to_string(kPlacementBudget) + " placements spent over " +
                   std::to_string(searched) + " attempts)";
    out.plan = Plan();
    out.status = best.status == SequenceStatus::Solved ? SequenceStatus::InvalidTask : best.status;
    if (best.status == SequenceStatus::Infeasible) {
      out.error += "; with " + std::to_string(task.planner.cells_per_face) +
                   (tried_lattices > 1 ? " and " + std::to_string(lattices.back()) : std::string()) +
                   " cells per face";
      if (tried > 0) out.error += " and up to " + std::to_string(tried) + " inserted regrasps";
      // What would widen the search.
      std::vector<std::string> widen;
      if (task.planner.require_improvement) widen.push_back("planner.require_improvement false");
      if (task.planner.max_extra_regrasps < 8) widen.push_back("a larger planner.max_extra_regrasps");
      bool movable = false;
      for (const Phase& p : task.phases) movable = movable || p.movable();
      if (!movable && task.phases.size() > 1) widen.push_back("switch ranges from_deg [lo, hi]");
      if (lattices.back() < 48) widen.push_back("more planner.cells_per_face");
      if (task.planner.servo_frequency > 0.0) widen.push_back("stiffer servos (planner.servo_frequency)");
      if (!elbows_chosen && task.scene.dimension == 2) widen.push_back("\"elbow\": \"auto\" on the fingers");
      // A transit's pieces last at least 3 samples (planner/transit.hpp): a finer sampling or a
      // slower motion lengthens what the candidates refused as too short can use.
      if (out.error.find(kRejectTransitTooShort) != std::string::npos)
        widen.push_back("a longer motion.duration or a higher planner.sample_rate (transit pieces last at least " +
                        std::to_string(kTransitPieceSamples) + " samples)");
      if (!widen.empty()) {
        out.error += "; might widen it: ";
        for (std::size_t i = 0; i < widen.size(); ++i) out.error += (i ? ", " : "") + widen[i];
      }
    }
    return out;
  }
  out.plan.summary.status = "solved";
  out.inserted = best.inserted;
  out.phases = best.phases;
  out.transits = best.transits;
  out.plan.summary.planner = planner_statistics(planned, out);
  out.status = SequenceStatus::Solved;
  out.ok = true;
  return out;
}

}  // namespace

std::vector<std::vector<int>> elbow_assignments(const Task& task) {
  std::vector<int> autos, preferred;
  const Pose& start = task.motion.start;
  const PlanarShape shape(task.scene.object.shape);
  for (std::size_t i = 0; i < task.scene.fingers.size(); ++i) {
    const Finger& f = task.scene.fingers[i];
    if (!f.elbow_auto) continue;
    autos.push_back(static_cast<int>(i));
    // The branch whose elbow stands farther from the object's centre when the fingertip is at
    // the boundary point nearest the finger's base at the start (pulled within reach): the
    // links then bend away from the object rather than around it.
    const Vec3 base = f.base_position;
    const double reach = f.planar_links[0].length + f.planar_links[1].length;
    const Vec2 local = Eigen::Rotation2Dd(-start.phi) * (base - start.position).head<2>();
    const Vec2 near = shape.eval(shape.project(local)).p;
    Vec3 target = start.position;
    target.head<2>() += Eigen::Rotation2Dd(start.phi) * near;
    const Vec3 d = target - base;
    if (d.norm() > 0.999 * reach) target = base + d * (0.999 * reach / d.norm());
    int best = 1;
    double best_distance = -1.0;
    for (const int e : {1, -1}) {
      Finger g = f;
      g.elbow = e;
      FingerVec q = FingerVec::Zero();
      if (inverse_kinematics(g, 2, target, q) != IkStatus::Ok) continue;
      FingerKinematics fk;
      forward_kinematics(g, q, fk);
      const double distance = (fk.joint_origin[1] - start.position).norm();
      if (distance > best_distance + 1e-12) {
        best = e;
        best_distance = distance;
      }
    }
    preferred.push_back(best);
  }
  // Every assignment, the preferred one first, then by the number of fingers flipped from it,
  // ties by the flipped set (as a binary number, finger order).
  const int n = static_cast<int>(autos.size());
  std::vector<unsigned> masks(std::size_t{1} << n);
  for (unsigned m = 0; m < masks.size(); ++m) masks[m] = m;
  std::stable_sort(masks.begin(), masks.end(), [](unsigned a, unsigned b) {
    return __builtin_popcount(a) < __builtin_popcount(b);
  });
  std::vector<std::vector<int>> out;
  for (const unsigned m : masks) {
    std::vector<int> elbows(task.scene.fingers.size(), 0);
    for (std::size_t i = 0; i < task.scene.fingers.size(); ++i) elbows[i] = task.scene.fingers[i].elbow;
    for (int k = 0; k < n; ++k)
      elbows[static_cast<std::size_t>(autos[static_cast<std::size_t>(k)])] =
          (m >> k) & 1U ? -preferred[static_cast<std::size_t>(k)] : preferred[static_cast<std::size_t>(k)];
    out.push_back(std::move(elbows));
  }
  return out;
}

Task with_elbows(Task task, const std::vector<int>& elbows) {
  if (elbows.size() != task.scene.fingers.size()) throw std::invalid_argument("with_elbows: one elbow per finger");
  for (std::size_t i = 0; i < elbows.size(); ++i) {
    task.scene.fingers[i].elbow = elbows[i] >= 0 ? 1 : -1;
    task.scene.fingers[i].elbow_auto = false;
  }
  return task;
}

PlanTaskResult plan_task(const Task& task, const nlohmann::json& task_json, const PlanProgress& progress) {
  int budget = kPlacementBudget;
  // One store of shared placements per lattice plan_named_elbows searches (the task's, the finer).
  const std::vector<std::shared_ptr<SharedPlacements>> stores{make_shared_placements(), make_shared_placements()};
  const Clock::time_point deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(
                         std::chrono::duration<double>(task.planner.time_limit * kWallClockScale));
  bool any_auto = false;
  for (const Finger& f : task.scene.fingers) any_auto = any_auto || f.elbow_auto;
  if (!any_auto) {
    PlanTaskResult r = plan_named_elbows(task, task_json, progress, budget, deadline, false, stores);
    if (r.ok)
      for (const Finger& f : task.scene.fingers) r.elbows.push_back(f.elbow);
    return r;
  }
  // "elbow": "auto": the task with each assignment of the free branches in turn
  // (elbow_assignments), each from the task's own seed and with a placement budget of its own
  // (the plan is the one the task with those elbows written out would give), the deadline the
  // whole call's; the first that plans is taken, its elbows written into the plan's task.
  const std::vector<std::vector<int>> assignments = elbow_assignments(task);
  PlanTaskResult first;
  int budget_ran_out = 0;  // assignments that ended on a work budget
  const auto names = [&](const std::vector<int>& elbows) {
    std::string s;
    for (std::size_t i = 0; i < elbows.size(); ++i)
      if (task.scene.fingers[i].elbow_auto)
        s += (s.empty() ? "" : ", ") + task.scene.fingers[i].name + (elbows[i] > 0 ? " +1" : " -1");
    return s;
  };
  for (std::size_t k = 0; k < assignments.size(); ++k) {
    budget = kPlacementBudget;  // each assignment is a task of its own
    const Task t = with_elbows(task, assignments[k]);
    nlohmann::json j = task_json;
    for (std::size_t i = 0; i < t.scene.fingers.size(); ++i)
      if (task.scene.fingers[i].elbow_auto) j["hand"]["fingers"][i]["elbow"] = assignments[k][i];
    const std::string label = "elbows " + names(assignments[k]) + " (" + std::to_string(k + 1) + " of " +
                              std::to_string(assignments.size()) + ")";
    PlanProgress inner;
    if (progress) inner = [&](const std::string& stage) { progress(label + ": " + stage); };
    PlanTaskResult r = plan_named_elbows(t, j, inner, budget, deadline, true, stores);
    r.elbow_assignments = static_cast<int>(k + 1);
    if (r.ok) {
      r.elbows = assignments[k];
      if (r.plan.summary.planner) (*r.plan.summary.planner)["elbow_assignments_tried"] = r.elbow_assignments;
      return r;
    }
    if (r.status == SequenceStatus::BudgetExhausted) ++budget_ran_out;
    const bool stop = r.status == SequenceStatus::TimeLimit;
    if (k == 0) first = std::move(r);
    if (stop) {  // the clock: which assignment it stopped, the first one included
      if (k > 0) {
        first.status = r.status;
        first.error = r.error;
      }
      // The limit hit a task that plans its "auto" elbows one assignment at a time: say so, and
      // how to have fewer of them.
      first.error += " (elbow assignment " + std::to_string(k + 1) + " of " + std::to_string(assignments.size()) +
                     "; each \"auto\" elbow doubles the assignments, and naming it, +1 or -1, halves them)";
      return first;
    }
  }
  // None planned: the first (preferred) assignment's reason, and how many were tried; infeasible
  // only when every one was.
  first.elbow_assignments = static_cast<int>(assignments.size());
  const std::string all = std::to_string(assignments.size()) + " assignments of the \"auto\" elbows";
  if (budget_ran_out == 0) {
    first.error += " (elbows " + names(assignments.front()) + "; the same with each of the " + all + ")";
  } else {
    const std::string why = first.error.rfind("plan: ", 0) == 0 ? first.error.substr(6) : first.error;
    first.status = SequenceStatus::BudgetExhausted;
    first.error = "plan: none of the " + all + " planned, " + std::to_string(budget_ran_out) +
                  " of them ending on a work budget; the first (elbows " + names(assignments.front()) + "): " + why;
  }
  return first;
}

nlohmann::json planner_statistics(const Task& task, const PlanTaskResult& r) {
  int inserted = 0;
  for (bool b : r.inserted) inserted += b ? 1 : 0;
  return nlohmann::json{{"sequence", "RRTstar"},
                        {"transit", "RRTConnect"},
                        {"objective", objective_name(task.planner.objective)},
                        {"cost", r.sequence.cost},
                        {"score", r.sequence.score},
                        {"seed", task.planner.seed},
                        {"iterations", r.sequence.iterations},
                        {"tree_states", r.sequence.tree_states},
                        {"placements", r.sequence.placements},
                        {"placements_shared", r.model ? r.model->shared_hits() : 0},
                        {"grasp_checks", r.sequence.checks},
                        {"time_capped", r.sequence.time_capped},
                        {"cells_per_face", task.planner.cells_per_face},
                        {"servo_frequency", task.planner.servo_frequency},
                        {"optimised_contacts", r.polish.accepted},
                        {"optimiser_calls", r.polish.attempted},
                        {"transit_repairs", r.transit_repairs},
                        {"transit_classes", r.transit_classes},
                        {"transits", r.transits.motions.size()},
                        {"transits_smoothed", r.transits.smoothed},
                        {"inserted_regrasps", inserted}};
}

}  // namespace regrasp::planner
