// The search of a transit's middle piece (planner/transit.hpp, "middle"): OMPL's RRTConnect in
// (q, t) space with the timed motion validator (time increases, every joint speed at most
// kTransitJointSpeed, the executed segment blend clear of the object and the other fingers every
// kTransitCheckStep), the complete time-expanded grid fallback of a two-joint finger
// (grid_path), PathSimplifier's vertex reduction and shortcuts and the re-timing of the
// waypoints in proportion to their joint travel (retime_path). Iterations decide; the wall
// clock (TransitRequest::time_limit) is a safeguard whose cap is an error.
#include "planner/transit_internal.hpp"

#include "core/build_info.hpp"
#include "core/constants.hpp"

#include <ompl/base/MotionValidator.h>
#include <ompl/base/PlannerTerminationCondition.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/goals/GoalState.h>
#include <ompl/base/goals/GoalStates.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/terminationconditions/IterationTerminationCondition.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

namespace regrasp::planner::transit_internal {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

class TimedMotionValidator : public ob::MotionValidator {
 public:
  // The middle piece's ends: a motion that starts at the start state (time t_first) is a first
  // segment, one that ends at the goal state (t_last) a last one (segment_state's Hermite terms).
  struct Ends {
    double t_first = 0.0, t_last = 0.0;
    FingerVec v0 = FingerVec::Zero(), a0 = FingerVec::Zero(), v1 = FingerVec::Zero(), a1 = FingerVec::Zero();
  };
  TimedMotionValidator(const ob::SpaceInformationPtr& si, const Environment* env, int dofs, const Ends& ends)
      : ob::MotionValidator(si), env_(env), dofs_(dofs), ends_(ends) {}
  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    const auto* a = s1->as<ob::RealVectorStateSpace::StateType>();
    const auto* b = s2->as<ob::RealVectorStateSpace::StateType>();
    const double ta = a->values[dofs_], tb = b->values[dofs_];
    const double dt = tb - ta;
    if (!(dt > 0.0)) return false;
    FingerVec qa = FingerVec::Zero(), qb = FingerVec::Zero();
    for (int j = 0; j < dofs_; ++j) {
      if (std::abs(b->values[j] - a->values[j]) > kTransitJointSpeed * dt) return false;
      qa[j] = a->values[j];
      qb[j] = b->values[j];
    }
    const bool first = ta == ends_.t_first, last = tb == ends_.t_last;
    const int n = std::max(1, static_cast<int>(std::ceil(dt / kTransitCheckStep)));
    JointState js;
    for (int i = 1; i <= n; ++i) {
      const double t = ta + dt * static_cast<double>(i) / n;
      segment_state(qa, ta, qb, tb, first ? &ends_.v0 : nullptr, first ? &ends_.a0 : nullptr, last ? &ends_.v1 : nullptr,
                    last ? &ends_.a1 : nullptr, t, js);
      if (env_->clearance_at(js.q, t) <= env_->min_clearance) {
        ++invalid_;
        return false;
      }
    }
    ++valid_;
    return true;
  }
  bool checkMotion(const ob::State* s1, const ob::State* s2, std::pair<ob::State*, double>& last) const override {
    const bool ok = checkMotion(s1, s2);
    if (!ok) {
      if (last.first) si_->copyState(last.first, s1);
      last.second = 0.0;
    }
    return ok;
  }

 private:
  const Environment* env_;
  int dofs_;
  Ends ends_;
};

// The fallback of a two-joint finger's middle piece when RRTConnect finds no path: a search of
// the time-expanded grid of its joint box, complete at its resolution (RRTConnect is not, and
// misses paths that must detour through a narrow gap in the time left). Cells of kGridCells per
// joint; time layers dt' = (t1 - t0) / K apart with K the most layers for which a move to a
// neighbouring cell stays within kTransitJointSpeed. Layer k + 1 holds the cells within one cell
// of a reached cell of layer k whose centre is clear at t_k+1 and from which q1 can still be
// reached in time; the starts and the goals are exact configurations (any start, any goal: a free
// end of a transit has several candidates, plan_transit). The path found is checked
// segment by segment with the exact motion validator (the executed quintic, every
// kTransitCheckStep); a failing segment's end cell is dropped from its layer and the search runs
// again. Work budget: kGridEvaluations clearance evaluations in all (repeatable).
constexpr int kGridCells = 48;
constexpr int kGridEvaluations = 40000;
constexpr int kGridRounds = 24;

bool grid_path(const Environment& env, const ob::SpaceInformationPtr& si, const ob::RealVectorBounds& bounds,
               const std::vector<FingerVec>& q0s, double t0, const std::vector<FingerVec>& q1s, double t1,
               og::PathGeometric& path) {
  const int N = kGridCells;
  double h[2], lo[2];
  for (int j = 0; j < 2; ++j) {
    lo[j] = bounds.low[static_cast<std::size_t>(j)];
    h[j] = (bounds.high[static_cast<std::size_t>(j)] - lo[j]) / N;
  }
  const int K = static_cast<int>(std::floor((t1 - t0) * kTransitJointSpeed / std::max(h[0], h[1])));
  if (K < 2) return false;
  const double dt = (t1 - t0) / K;
  const double step = kTransitJointSpeed * dt;  // >= one cell in each joint
  const auto centre = [&](int c) {
    FingerVec q = FingerVec::Zero();
    q[0] = lo[0] + (c / N + 0.5) * h[0];
    q[1] = lo[1] + (c % N + 0.5) * h[1];
    return q;
  };
  const auto within = [&](const FingerVec& a, const FingerVec& b, double d) {
    return std::abs(a[0] - b[0]) <= d && std::abs(a[1] - b[1]) <= d;
  };
  const auto within_any = [&](const FingerVec& a, const std::vector<FingerVec>& bs, double d) {
    return std::any_of(bs.begin(), bs.end(), [&](const FingerVec& b) { return within(a, b, d); });
  };
  // valid[k][c]: -1 unknown, 0 blocked (or dropped), 1 clear.
  std::vector<std::vector<signed char>> valid(static_cast<std::size_t>(K), std::vector<signed char>(N * N, -1));
  int evaluations = 0;
  for (int round = 0; round < kGridRounds; ++round) {
    std::vector<std::vector<int>> parent(static_cast<std::size_t>(K), std::vector<int>(N * N, -2));
    std::vector<int> layer;  // reached cells of layer k (k >= 1)
    int goal_parent = -1;
    std::size_t goal = 0;
    for (int k = 1; k < K && goal_parent < 0; ++k) {
      const double t = t0 + k * dt;
      std::vector<int> next;
      const auto consider = [&](int c, int from) {
        auto& pk = parent[static_cast<std::size_t>(k)];
        if (pk[static_cast<std::size_t>(c)] != -2) return;
        const FingerVec q = centre(c);
        if (!within_any(q, q1s, kTransitJointSpeed * (t1 - t) + 1e-12)) return;  // no goal in reach in time
        auto& v = valid[static_cast<std::size_t>(k)][static_cast<std::size_t>(c)];
        if (v < 0) {
          if (evaluations >= kGridEvaluations) return;
          ++evaluations;
          v = env.clearance_at(q, t) > env.min_clearance ? 1 : 0;
        }
        if (v == 0) return;
        pk[static_cast<std::size_t>(c)] = from;
        next.push_back(c);
      };
      if (k == 1) {
        // Parent -1 - i: reached from start i.
        for (std::size_t i = 0; i < q0s.size(); ++i) {
          const FingerVec& q0 = q0s[i];
          const int a0 = std::clamp(static_cast<int>((q0[0] - lo[0]) / h[0]), 0, N - 1);
          const int b0 = std::clamp(static_cast<int>((q0[1] - lo[1]) / h[1]), 0, N - 1);
          for (int da = -1; da <= 1; ++da)
            for (int db = -1; db <= 1; ++db) {
              const int a = a0 + da, b = b0 + db;
              if (a < 0 || b < 0 || a >= N || b >= N) continue;
              if (within(centre(a * N + b), q0, step)) consider(a * N + b, -1 - static_cast<int>(i));
            }
        }
      } else {
        for (const int c : layer)
          for (int da = -1; da <= 1; ++da)
            for (int db = -1; db <= 1; ++db) {
              const int a = c / N + da, b = c % N + db;
              if (a < 0 || b < 0 || a >= N || b >= N) continue;
              consider(a * N + b, c);
            }
      }
      layer.swap(next);
      if (k == K - 1)
        for (const int c : layer) {
          for (std::size_t i = 0; i < q1s.size() && goal_parent < 0; ++i)
            if (within(centre(c), q1s[i], step)) {
              goal_parent = c;
              goal = i;
            }
          if (goal_parent >= 0) break;
        }
      if (layer.empty()) break;
    }
    if (goal_parent < 0) return false;
    // The waypoints, start to goal.
    std::vector<std::pair<int, int>> cells;  // (layer, cell)
    int c = goal_parent;
    for (int k = K - 1; k >= 1; --k) {
      cells.emplace_back(k, c);
      c = parent[static_cast<std::size_t>(k)][static_cast<std::size_t>(c)];
    }
    const FingerVec& q0 = q0s[static_cast<std::size_t>(-1 - c)];
    const FingerVec& q1 = q1s[goal];
    std::reverse(cells.begin(), cells.end());
    const auto make = [&](const FingerVec& q, double t) {
      ob::State* st = si->allocState();
      auto* v = st->as<ob::RealVectorStateSpace::StateType>();
      v->values[0] = q[0];
      v->values[1] = q[1];
      v->values[2] = t;
      return st;
    };
    std::vector<ob::State*> states{make(q0, t0)};
    for (const auto& [k, c] : cells) states.push_back(make(centre(c), t0 + k * dt));
    states.push_back(make(q1, t1));
    int bad = -1;
    for (std::size_t i = 0; i + 1 < states.size() && bad < 0; ++i)
      if (!si->checkMotion(states[i], states[i + 1])) bad = static_cast<int>(i);
    if (bad < 0) {
      path.clear();
      for (ob::State* st : states) {
        path.append(st);
        si->freeState(st);
      }
      return true;
    }
    for (ob::State* st : states) si->freeState(st);
    // Drop the failing segment's end cell (the goal's segment: its start cell) and search again.
    const std::size_t drop = static_cast<std::size_t>(bad) < cells.size() ? static_cast<std::size_t>(bad)
                                                                          : cells.size() - 1;
    valid[static_cast<std::size_t>(cells[drop].first)][static_cast<std::size_t>(cells[drop].second)] = 0;
  }
  return false;
}

// The planners place a path's waypoints at whatever times they sampled, and each segment is a
// rest-to-rest quintic, so a segment of a few milliseconds means accelerations of 1e4 rad/s^2.
// Re-spaced in time in proportion to each segment's joint travel (the largest joint's), the
// path keeps its start and end times and its joint speed bound (every segment then moves at the
// path's mean speed); it is kept only when every re-timed segment passes the motion validator
// (the object has moved on at the new times). Returns whether it was re-timed.
bool retime_path(const ob::SpaceInformationPtr& si, int dofs, og::PathGeometric& path) {
  const std::size_t n = path.getStateCount();
  if (n < 3) return false;
  const auto values = [&](std::size_t i) { return path.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values; };
  const double t0 = values(0)[dofs], t1 = values(n - 1)[dofs];
  std::vector<double> travel(n - 1, 0.0);
  double total = 0.0;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    for (int j = 0; j < dofs; ++j) travel[i] = std::max(travel[i], std::abs(values(i + 1)[j] - values(i)[j]));
    total += travel[i];
  }
  if (!(total > 0.0)) return false;
  og::PathGeometric trial(path);
  double acc = 0.0;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    acc += travel[i - 1];
    trial.getState(i)->as<ob::RealVectorStateSpace::StateType>()->values[dofs] = t0 + (t1 - t0) * acc / total;
  }
  for (std::size_t i = 0; i + 1 < n; ++i)
    if (!si->checkMotion(trial.getState(i), trial.getState(i + 1))) return false;
  path = trial;
  return true;
}

}  // namespace

bool search_middle(const Environment& env, const TransitRequest& req, std::vector<FingerVec>& starts,
                   std::vector<FingerVec>& goals, const JointState& s0, const JointState& s1, Trajectory& traj,
                   TransitResult& res) {
  const Finger& f = req.scene->fingers[req.finger];
  const int dofs = f.dofs();
  auto space = std::make_shared<ob::RealVectorStateSpace>(dofs + 1);
  ob::RealVectorBounds bounds(dofs + 1);
  FingerVec lo, hi;
  joint_box(f, lo, hi);
  for (int j = 0; j < dofs; ++j) {
    bounds.setLow(j, lo[j]);
    bounds.setHigh(j, hi[j]);
  }
  bounds.setLow(dofs, traj.retreat_end);
  bounds.setHigh(dofs, traj.approach_start);
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  si->setStateValidityChecker([&env, dofs](const ob::State* s) {
    const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
    FingerVec q = FingerVec::Zero();
    for (int j = 0; j < dofs; ++j) q[j] = v->values[j];
    return env.clearance_at(q, v->values[dofs]) > env.min_clearance;
  });
  TimedMotionValidator::Ends ends;
  ends.t_first = traj.retreat_end;
  ends.t_last = traj.approach_start;
  if (req.from_contact) {
    ends.v0 = s0.qd;
    ends.a0 = s0.qdd;
  }
  if (req.to_contact) {
    ends.v1 = s1.qd;
    ends.a1 = s1.qdd;
  }
  si->setMotionValidator(std::make_shared<TimedMotionValidator>(si, &env, dofs, ends));
  si->setup();
  // Only ends that are within bounds and clear; a blocked contact end fails at once
  // (RRTConnect would otherwise wait for a valid goal, sleeping between termination checks
  // until the iterations run out).
  const auto state_at = [&](const FingerVec& q, double t) {
    ob::ScopedState<ob::RealVectorStateSpace> st(space);
    for (int j = 0; j < dofs; ++j) st[j] = q[j];
    st[dofs] = t;
    return st;
  };
  const auto usable = [&](std::vector<FingerVec>& qs, double t) {
    std::vector<FingerVec> kept;
    for (const FingerVec& q : qs) {
      const auto st = state_at(q, t);
      if (si->satisfiesBounds(st.get()) && si->isValid(st.get())) kept.push_back(q);
    }
    qs.swap(kept);
    return !qs.empty();
  };
  const bool start_valid = usable(starts, traj.retreat_end);
  const bool goal_valid = usable(goals, traj.approach_start);
  if (!start_valid || !goal_valid) {
    blocked_ends(res, f.name, start_valid, " (its start configuration is in collision or out of bounds)", goal_valid,
                 " (its goal configuration is in collision or out of bounds)");
    return false;
  }
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  for (const FingerVec& q : starts) pdef->addStartState(state_at(q, traj.retreat_end));
  auto goal_states = std::make_shared<ob::GoalStates>(si);
  for (const FingerVec& q : goals) goal_states->addState(state_at(q, traj.approach_start));
  pdef->setGoal(goal_states);
  auto rrt = std::make_shared<og::RRTConnect>(si);
  rrt->setProblemDefinition(pdef);
  rrt->setup();
  ob::IterationTerminationCondition iter(req.max_iterations);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(req.time_limit * kWallClockScale);
  bool capped = false;
  ob::PlannerTerminationCondition ptc([&iter, &capped, deadline] {
    if (iter.eval()) return true;
    capped = std::chrono::steady_clock::now() > deadline;
    return capped;
  });
  const ob::PlannerStatus st = rrt->solve(ptc);
  if (st != ob::PlannerStatus::EXACT_SOLUTION && capped) {
    // The iterations decide; a query the wall clock stopped first is an error, never a failed
    // transit (that would change the plan with the machine's load).
    res.time_capped = true;
    res.error = "finger \"" + f.name + "\": the transit query reached its wall-clock limit of " +
                std::to_string(req.time_limit) + " s before its " + std::to_string(req.max_iterations) +
                " iterations";
    return false;
  }
  og::PathGeometric grid(si);
  og::PathGeometric* path = nullptr;
  if (st == ob::PlannerStatus::EXACT_SOLUTION) {
    path = pdef->getSolutionPath()->as<og::PathGeometric>();
  } else if (dofs == 2 && grid_path(env, si, bounds, starts, traj.retreat_end, goals, traj.approach_start, grid)) {
    path = &grid;  // both ends valid (checked above); RRTConnect missed a path the grid has
    res.grid = true;
  } else {
    res.error = "finger \"" + f.name + "\": no collision-free transit found";
    return false;
  }
  og::PathSimplifier simplifier(si);
  simplifier.reduceVertices(*path);
  simplifier.shortcutPath(*path);
  (void)retime_path(si, dofs, *path);
  for (std::size_t i = 0; i < path->getStateCount(); ++i) {
    const auto* v = path->getState(i)->as<ob::RealVectorStateSpace::StateType>();
    FingerVec q = FingerVec::Zero();
    for (int j = 0; j < dofs; ++j) q[j] = v->values[j];
    traj.wq.push_back(q);
    traj.wt.push_back(v->values[dofs]);
  }
  return true;
}

}  // namespace regrasp::planner::transit_internal
