// The sequence search (RRT* on SequenceStateSpace), the exhaustive reference and fixed sequences.
#include "planner/sequence_planner.hpp"
#include "core/build_info.hpp"

#include "planner/nearest_neighbors_internal.hpp"
#include "planner/sequence_space_ompl.hpp"

#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>

#include <algorithm>
#include <cstdio>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

namespace regrasp::planner {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

double binomial(int n, int k) {
  double r = 1.0;
  for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
  return r;
}

// Fills the per-phase figures of a result from its grasps.
void finish(SequenceModel& model, SequenceResult& r) {
  r.mu_start.clear();
  r.mu_min.clear();
  double cost = 0.0, sum = 0.0, mn = std::numeric_limits<double>::infinity();
  for (const GraspNode& g : r.grasps) {
    const auto& ni = model.info(g);
    r.mu_start.push_back(ni.mu_start);
    r.mu_min.push_back(ni.mu_min);
    cost = model.combine(cost, model.edge_cost(g));
    sum += ni.mu_start;
    mn = std::min(mn, ni.mu_min);
  }
  r.cost = cost;
  r.score = model.options().objective == SequenceObjectiveKind::Paper ? sum : mn;
  r.placements = model.placements();
  r.checks = model.checks();
}

std::string degrees_free(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string degrees_text(double rad) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", rad * 180.0 / kPi);
  return b;
}

std::string infeasible_message(const SequenceModel& model) {
  if (model.budget_exhausted())
    return "work budget exhausted: " + std::to_string(model.placements()) +
           " placements on the contact lattice without settling whether a sequence exists (fewer "
           "planner.cells_per_face, or fewer fingers or switches, make the lattice smaller)";
  const int next = model.deepest_phase() + 1;
  std::string m = model.deepest_phase() < 0 ? "infeasible: no valid initial grasp"
                  : next >= model.phase_count()
                      ? "infeasible: no complete sequence"
                      : "infeasible: no valid grasp for phase " + std::to_string(model.deepest_phase() + 1) +
                            " (from " + degrees_text(model.task().phases[model.deepest_phase() + 1].from) + " deg)";
  // Why the phase that could not be reached rejected its candidates (for "no complete
  // sequence": the last phase's).
  const int failing = std::min(next, model.phase_count() - 1);
  const std::string why = model.rejection_summary(failing);
  if (!why.empty()) m += "; phase " + std::to_string(failing) + " candidates rejected: " + why;
  else if (!model.last_failure().empty()) m += "; last failure: " + model.last_failure();
  return m;
}

}  // namespace

std::string time_limit_message(double time_limit, const std::string& stopped) {
  return "the wall-clock limit planner.time_limit = " + degrees_free(time_limit) + " s stopped " + stopped +
         "; raise planner.time_limit (the result does not depend on it otherwise)";
}

bool seed_ompl(unsigned seed) {
  // OMPL keeps one generator of seeds per process; every ompl::RNG takes its seed from it when it
  // is constructed. Re-seeding it restarts that sequence (OMPL logs an error about it, silenced
  // here), and the planners, samplers and state spaces of a plan are all constructed afresh.
  silence_ompl();
  ompl::RNG::setSeed(seed == 0 ? 1u : seed);
  return true;
}

void silence_ompl() { ompl::msg::setLogLevel(ompl::msg::LOG_NONE); }

double sequence_count(const Task& task) {
  const int n = static_cast<int>(task.scene.fingers.size());
  const int g = task.grasp_size;
  const double initial = task.initial_fingers.empty() ? binomial(n, g) : 1.0;
  return initial * std::pow(static_cast<double>(g) * (n - g), static_cast<double>(task.phases.size()) - 1.0);
}

unsigned default_iterations(const Task& task) {
  // About 40 iterations per grasp of the sequence tree (the baton's tree has 45 grasps), at
  // least 500 and at most 4000 (large tasks are searched, not covered).
  const int n = static_cast<int>(task.scene.fingers.size());
  const int g = task.grasp_size;
  const double initial = task.initial_fingers.empty() ? binomial(n, g) : 1.0;
  double nodes = 0.0, level = initial;
  for (std::size_t p = 0; p < task.phases.size() && nodes < 1e6; ++p) {
    nodes += level;
    level *= static_cast<double>(g) * (n - g);
  }
  return static_cast<unsigned>(std::clamp(40.0 * nodes, 500.0, 4000.0));
}

SequenceResult plan_sequence(const std::shared_ptr<SequenceModel>& model, const SearchSettings& settings) {
  const auto t0 = std::chrono::steady_clock::now();
  silence_ompl();
  SequenceResult result;
  // The wall-clock safeguard covers the whole call, the continuation analysis included: a
  // placement after the deadline fails uncached and the call ends with TimeLimit.
  const auto deadline = settings.deadline ? *settings.deadline
                                          : t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                                     std::chrono::duration<double>(settings.time_limit * kWallClockScale));
  struct ClearDeadline {
    SequenceModel& m;
    ~ClearDeadline() { m.set_deadline(std::nullopt); }
  } clear_deadline{*model};
  model->set_deadline(deadline);
  const auto limit_reached = [&](const std::string& stage) {
    result.status = SequenceStatus::TimeLimit;
    result.time_capped = true;
    result.message = time_limit_message(settings.time_limit, stage);
    result.placements = model->placements();
    result.checks = model->checks();
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  };
  if (settings.informed && !model->analysed()) model->analyse();
  result.analysis_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (model->time_capped())
    return limit_reached("the continuation analysis after " + std::to_string(model->placements()) + " placements");
  if (model->analysed() && model->continuable_nodes(0).empty()) {
    // No initial grasp starts a complete sequence: nothing to search.
    result.status = model->budget_exhausted() ? SequenceStatus::BudgetExhausted : SequenceStatus::Infeasible;
    result.message = infeasible_message(*model);
    result.placements = model->placements();
    result.checks = model->checks();
    result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return result;
  }
  auto space = std::make_shared<SequenceStateSpace>(model);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker(std::make_shared<SequenceValidityChecker>(si, model));
  si->setMotionValidator(std::make_shared<SequenceMotionValidator>(si, model));
  si->setup();

  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<SequenceStateSpace> root(space);
  root->node = GraspNode();
  root->node.phase = -1;
  pdef->addStartState(root);
  pdef->setGoal(std::make_shared<SequenceGoal>(si, model));
  pdef->setOptimizationObjective(std::make_shared<SequenceObjective>(si, model));

  auto planner = std::make_shared<og::RRTstar>(si);
  planner->setNearestNeighbors<NearestNeighborsLinearOnce>();
  // The range is the largest distance between grasps (SequenceStateSpace::distance): OMPL's
  // k-nearest RRT* only chooses parents and rewires among neighbours closer than the range. A
  // raw sample (uniform, not a grasp) is farther than that from everything, so RRT* always steers
  // toward it (interpolate: one regrasp from the nearest grasp); a grasp sample (from the
  // continuation analysis) is connected directly when it is one regrasp from its nearest state.
  planner->setRange(space->getMaximumExtent());
  planner->setGoalBias(0.0);
  planner->setKNearest(true);
  // Choosing the parent and rewiring must reach the predecessors and successors of a new grasp,
  // which the directed distance puts behind the grasps of its own phase: ten times OMPL's
  // default k (k = 10 (e + e / dim) log n).
  planner->setRewireFactor(10.0);
  planner->setProblemDefinition(pdef);
  planner->setup();

  unsigned iterations = settings.iterations > 0 ? settings.iterations : default_iterations(model->task());
  if (settings.iterations == 0 && model->analysed()) {
    // Informed: the sampler draws only grasps on complete sequences, so the work scales with
    // their number (about 20 iterations each), not with the whole sequence tree.
    double n = 0.0;
    for (int p = 0; p < model->phase_count(); ++p) n += static_cast<double>(model->continuable_nodes(p).size());
    iterations = static_cast<unsigned>(std::clamp(20.0 * n, 200.0, 4000.0));
  }
  ob::IterationTerminationCondition iter(iterations);
  bool capped = false;
  ob::PlannerTerminationCondition ptc([&iter, &capped, deadline] {
    if (iter.eval()) return true;
    if (std::chrono::steady_clock::now() > deadline) {
      capped = true;
      return true;
    }
    return false;
  });
  const ob::PlannerStatus status = planner->solve(ptc);
  result.iterations = iter.getTimesCalled();
  result.time_capped = capped;
  ompl::base::PlannerData data(si);
  planner->getPlannerData(data);
  result.tree_states = data.numVertices();

  if (capped || model->time_capped()) {
    // A placement the deadline refused may have changed the search even when the iterations
    // ended it: an error either way, never that search's result.
    return limit_reached("the search after " + std::to_string(result.iterations) + " of its " +
                         std::to_string(iterations) + " iterations");
  } else if (status == ob::PlannerStatus::EXACT_SOLUTION && pdef->hasExactSolution()) {
    const auto path = pdef->getSolutionPath()->as<og::PathGeometric>();
    for (std::size_t i = 0; i < path->getStateCount(); ++i) {
      const GraspNode& n = SequenceStateSpace::node(path->getState(i));
      if (n.phase >= 0) result.grasps.push_back(n);
    }
    if (static_cast<int>(result.grasps.size()) == model->phase_count()) {
      result.status = SequenceStatus::Solved;
      finish(*model, result);
    } else {
      result.status = SequenceStatus::Infeasible;
      result.message = "the planner returned an incomplete sequence";
    }
  } else {
    // The analysis found complete sequences, so the sampler draws grasps on them; a search that
    // ends without one ran out of iterations.
    result.status = model->budget_exhausted() ? SequenceStatus::BudgetExhausted : SequenceStatus::Infeasible;
    result.message = model->analysed() ? "the search's " + std::to_string(iterations) +
                                             " iterations found no sequence although the lattice has one "
                                             "(raise planner.iterations)"
                                       : infeasible_message(*model);
    result.placements = model->placements();
    result.checks = model->checks();
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

SequenceResult enumerate_sequences(const std::shared_ptr<SequenceModel>& model, long max_leaves) {
  const auto t0 = std::chrono::steady_clock::now();
  SequenceResult best;
  best.status = SequenceStatus::Infeasible;
  best.cost = std::numeric_limits<double>::infinity();
  SequenceModel& m = *model;
  long leaves = 0;
  bool exceeded = false;
  std::vector<GraspNode> path;

  std::function<void(const GraspNode&, double)> visit = [&](const GraspNode& node, double cost) {
    if (exceeded) return;
    if (node.phase == m.phase_count() - 1) {
      if (max_leaves > 0 && ++leaves > max_leaves) {
        exceeded = true;
        return;
      }
      // Strictly better only: ties keep the first in enumeration order.
      if (cost < best.cost) {
        best.cost = cost;
        best.grasps = path;
        best.status = SequenceStatus::Solved;
      }
      return;
    }
    for (int i = 0; i < node.count; ++i)
      for (int g = 0; g < m.finger_count(); ++g) {
        if (node.holds(g)) continue;
        for (int cand : m.successor_candidates(node, node.finger[i], g)) {
          GraspNode next;
          // continuable() is exact (exhaustive and memoised), so pruning with it drops only
          // grasps that no complete sequence goes through.
          if (!m.successor(node, node.finger[i], g, next, cand) || !m.continuable(next)) continue;
          path.push_back(next);
          visit(next, m.combine(cost, m.edge_cost(next)));
          path.pop_back();
        }
      }
  };

  const std::vector<std::vector<int>> initials = m.initial_finger_sets();
  for (const auto& fingers : initials)
    for (int cand : m.initial_candidates(fingers)) {
      GraspNode first;
      if (!m.initial(fingers, first, cand)) continue;
      path.assign(1, first);
      visit(first, m.edge_cost(first));
    }
  if (m.budget_exhausted()) {
    best = SequenceResult();
    best.status = SequenceStatus::BudgetExhausted;
    best.message = infeasible_message(m);
  } else if (exceeded) {
    best = SequenceResult();
    best.status = SequenceStatus::InvalidTask;
    best.message = "enumeration exceeds " + std::to_string(max_leaves) + " sequences";
  } else if (best.ok()) {
    finish(m, best);
  } else {
    best.message = infeasible_message(m);
    best.cost = 0.0;
  }
  best.placements = m.placements();
  best.checks = m.checks();
  best.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return best;
}

SequenceResult evaluate_sequence(const std::shared_ptr<SequenceModel>& model, const FixedSequence& seq) {
  SequenceResult r;
  SequenceModel& m = *model;
  if (static_cast<int>(seq.swaps.size()) + 1 != m.phase_count()) {
    r.status = SequenceStatus::InvalidTask;
    r.message = "the sequence has " + std::to_string(seq.swaps.size()) + " switches, the task " +
                std::to_string(m.phase_count() - 1);
    return r;
  }
  // The finger order is fixed; the contacts are the best over the model's candidates (cells),
  // found depth first like enumerate_sequences.
  double best = std::numeric_limits<double>::infinity();
  std::vector<GraspNode> path, best_path;
  int deepest = -1;
  std::function<void(const GraspNode&, double)> visit = [&](const GraspNode& node, double cost) {
    deepest = std::max(deepest, node.phase);
    if (node.phase == m.phase_count() - 1) {
      if (cost < best) {
        best = cost;
        best_path = path;
      }
      return;
    }
    const auto& swap = seq.swaps[static_cast<std::size_t>(node.phase)];
    for (int cand : m.successor_candidates(node, swap.first, swap.second)) {
      GraspNode next;
      if (!m.successor(node, swap.first, swap.second, next, cand) || !m.continuable(next)) continue;
      path.push_back(next);
      visit(next, m.combine(cost, m.edge_cost(next)));
      path.pop_back();
    }
  };
  for (int cand : m.initial_candidates(seq.initial)) {
    GraspNode first;
    if (!m.initial(seq.initial, first, cand) || !m.info(first).valid) continue;
    path.assign(1, first);
    visit(first, m.edge_cost(first));
  }
  if (best_path.empty()) {
    r.status = SequenceStatus::Infeasible;
    r.message = deepest < 0 ? "infeasible initial grasp: " + m.last_failure()
                            : "infeasible regrasp at switch " + std::to_string(deepest + 1) + ": " + m.last_failure();
    return r;
  }
  r.grasps = best_path;
  r.status = SequenceStatus::Solved;
  finish(m, r);
  return r;
}

namespace {

// Cost of a sequence under the model's objective; infinity when a grasp is invalid, a regrasp is
// not a transition or a switch does not clear.
double chain_cost(SequenceModel& m, const std::vector<GraspNode>& chain) {
  double cost = 0.0;
  for (std::size_t p = 0; p < chain.size(); ++p) {
    if (!m.info(chain[p]).valid) return std::numeric_limits<double>::infinity();
    if (p > 0 && (!m.is_transition(chain[p - 1], chain[p]) || !m.switch_clear(chain[p - 1], chain[p]) ||
                  !m.regrasp_in_time(chain[p - 1], chain[p]) || !m.improves(chain[p - 1], chain[p])))
      return std::numeric_limits<double>::infinity();
    cost = m.combine(cost, m.edge_cost(chain[p]));
  }
  return cost;
}

// Replaces finger f's contact by `c` (point and cell) in chain[from..] while f keeps holding, and
// as the released contact of the grasp that follows.
void substitute(std::vector<GraspNode>& chain, std::size_t from, int f, const Vec3& point, int cell) {
  for (std::size_t q = from; q < chain.size(); ++q) {
    bool held = false;
    for (int i = 0; i < chain[q].count; ++i)
      if (chain[q].finger[i] == f) {
        chain[q].point[i] = point;
        chain[q].cell[i] = cell;
        held = true;
      }
    if (!held) {
      if (chain[q].released == f) chain[q].released_point = point;
      return;
    }
  }
}

}  // namespace

SequenceResult polish_sequence(const std::shared_ptr<SequenceModel>& lattice,
                               const std::shared_ptr<SequenceModel>& refine, const SequenceResult& sequence,
                               PolishStats* stats) {
  SequenceResult out = sequence;
  if (!sequence.ok()) return out;
  SequenceModel& m = *lattice;
  std::vector<GraspNode> chain = sequence.grasps;
  double cost = chain_cost(m, chain);
  for (std::size_t p = 0; p < chain.size(); ++p) {
    GraspNode placed;
    bool ok = false;
    if (p == 0) {
      const int cand = m.initial_candidate_of(chain[0]);
      std::vector<int> fingers(chain[0].finger.begin(), chain[0].finger.begin() + chain[0].count);
      ok = cand >= 0 && refine->initial(fingers, placed, cand);
    } else {
      int release = -1, regrasp = -1;
      for (int i = 0; i < chain[p - 1].count; ++i)
        if (!chain[p].holds(chain[p - 1].finger[i])) release = chain[p - 1].finger[i];
      for (int j = 0; j < chain[p].count; ++j)
        if (!chain[p - 1].holds(chain[p].finger[j])) regrasp = chain[p].finger[j];
      const int cand = regrasp >= 0 ? m.successor_candidate_of(chain[p], regrasp) : -1;
      ok = release >= 0 && cand >= 0 && refine->successor(chain[p - 1], release, regrasp, placed, cand);
    }
    if (stats) ++stats->attempted;
    if (!ok) continue;
    std::vector<GraspNode> trial = chain;
    for (int i = 0; i < placed.count; ++i) substitute(trial, p, placed.finger[i], placed.point[i], placed.cell[i]);
    const double c = chain_cost(m, trial);
    if (c <= cost) {
      if (stats) ++stats->accepted;
      chain.swap(trial);
      cost = c;
    }
  }
  out.grasps = chain;
  finish(m, out);
  out.placements = sequence.placements + refine->placements();
  return out;
}

}  // namespace regrasp::planner
