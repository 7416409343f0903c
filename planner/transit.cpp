// The free finger's transit (see transit.hpp).
#include "planner/transit.hpp"
#include "core/build_info.hpp"

#include "core/collision.hpp"
#include "core/constants.hpp"
#include "core/shape.hpp"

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
#include <limits>
#include <memory>
#include <optional>

namespace regrasp::planner {
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {


double quintic(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double quintic_d(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double quintic_dd(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }

// Quintic Hermite basis on u in [0, 1] (value, d/du, d2/du2): velocity and acceleration at 0
// (H2, H3) and at 1 (H5, H6); all others vanish with their first two derivatives at both ends.
void hermite(int which, double u, double& h, double& hd, double& hdd) {
  const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
  switch (which) {
    case 2: h = u - 6 * u3 + 8 * u4 - 3 * u5; hd = 1 - 18 * u2 + 32 * u3 - 15 * u4; hdd = -36 * u + 96 * u2 - 60 * u3; break;
    case 3: h = 0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5; hd = u - 4.5 * u2 + 6 * u3 - 2.5 * u4; hdd = 1 - 9 * u + 18 * u2 - 10 * u3; break;
    case 5: h = -4 * u3 + 7 * u4 - 3 * u5; hd = -12 * u2 + 28 * u3 - 15 * u4; hdd = -24 * u + 84 * u2 - 60 * u3; break;
    default: h = 0.5 * u3 - u4 + 0.5 * u5; hd = 1.5 * u2 - 4 * u3 + 2.5 * u4; hdd = 3 * u - 12 * u2 + 10 * u3; break;
  }
}

// One segment of the middle piece at time t: the rest-to-rest quintic from (qa, ta) to (qb, tb)
// along the straight joint-space line, plus, on the first segment (v0, a0 given), the quintic
// Hermite terms that start it with the retreat's velocity and acceleration and, on the last
// (v1, a1 given), those that end it with the approach's. The motion validator checks exactly this
// curve, so the planned path and the executed one are the same (a check of the straight (q, t)
// line would not be: the quintic reaches a point of the line at another time than the line does,
// and the object has moved on by then).
void segment_state(const FingerVec& qa, double ta, const FingerVec& qb, double tb, const FingerVec* v0,
                   const FingerVec* a0, const FingerVec* v1, const FingerVec* a1, double t, JointState& js) {
  const double L = tb - ta;
  const double u = std::clamp((t - ta) / L, 0.0, 1.0);
  const FingerVec dq = qb - qa;
  js.q = qa + dq * quintic(u);
  js.qd = dq * quintic_d(u) / L;
  js.qdd = dq * quintic_dd(u) / (L * L);
  double h, hd, hdd;
  if (v0) {
    hermite(2, u, h, hd, hdd);
    js.q += *v0 * L * h; js.qd += *v0 * hd; js.qdd += *v0 * hdd / L;
    hermite(3, u, h, hd, hdd);
    js.q += *a0 * L * L * h; js.qd += *a0 * L * hd; js.qdd += *a0 * hdd;
  }
  if (v1) {
    hermite(5, u, h, hd, hdd);
    js.q += *v1 * L * h; js.qd += *v1 * hd; js.qdd += *v1 * hdd / L;
    hermite(6, u, h, hd, hdd);
    js.q += *a1 * L * L * h; js.qd += *a1 * L * hd; js.qdd += *a1 * hdd;
  }
}

// The trajectory of one transit.
// It outlives plan_transit (FreeMotion::state keeps it), so it owns a copy of the profile; the
// scene must outlive the motion (FreeMotion's contract).
struct Trajectory {
  const Scene* scene = nullptr;
  std::optional<RotationProfile> profile_copy;
  const RotationProfile* profile = nullptr;
  int finger = -1;
  double t_a = 0.0, t_b = 0.0;
  double retreat_end = 0.0, approach_start = 0.0;
  bool from_contact = false, to_contact = false;
  Vec3 p_release = Vec3::Zero(), n_release = Vec3::Zero();
  Vec3 p_regrasp = Vec3::Zero(), n_regrasp = Vec3::Zero();
  // d_off of the retreat and of the approach (the first candidate that works, plan_transit).
  double d_release = kTransitOffset, d_regrasp = kTransitOffset;
  // Middle: waypoints and times, boundary velocity / acceleration.
  std::vector<FingerVec> wq;
  std::vector<double> wt;
  FingerVec v0 = FingerVec::Zero(), a0 = FingerVec::Zero(), v1 = FingerVec::Zero(), a1 = FingerVec::Zero();
  bool has_middle = false;

  // Offset piece: tip at p + d n_out in O, d = d_off * profile.
  bool offset_state(const Vec3& p, const Vec3& n, double d, double dd, double ddd, double t, JointState& js) const {
    return offset_joint_state(*scene, *profile, finger, p, n, d, dd, ddd, t, js);
  }

  bool eval(double t, JointState& js) const {
    t = std::clamp(t, t_a, t_b);
    if (from_contact && t <= retreat_end) {
      const double L = retreat_end - t_a;
      const double u = (t - t_a) / L;
      return offset_state(p_release, n_release, d_release * quintic(u), d_release * quintic_d(u) / L,
                          d_release * quintic_dd(u) / (L * L), t, js);
    }
    if (to_contact && t >= approach_start) {
      const double L = t_b - approach_start;
      const double u = (t - approach_start) / L;
      return offset_state(p_regrasp, n_regrasp, d_regrasp * (1.0 - quintic(u)),
                          -d_regrasp * quintic_d(u) / L, -d_regrasp * quintic_dd(u) / (L * L), t, js);
    }
    if (!has_middle) {
      // Following the object at the offset: of the new contact (free at t = 0) or of the
      // released one (free to the end).
      if (to_contact) return offset_state(p_regrasp, n_regrasp, d_regrasp, 0.0, 0.0, t, js);
      return offset_state(p_release, n_release, d_release, 0.0, 0.0, t, js);
    }
    std::size_t i = 0;
    while (i + 2 < wt.size() && t >= wt[i + 1]) ++i;
    segment_state(wq[i], wt[i], wq[i + 1], wt[i + 1], i == 0 ? &v0 : nullptr, i == 0 ? &a0 : nullptr,
                  i + 2 == wt.size() ? &v1 : nullptr, i + 2 == wt.size() ? &a1 : nullptr, t, js);
    return true;
  }
};

// Collision context: contacting fingers at time t plus the free finger at q.
struct Environment {
  // The context of a transit request: its scene, profile, grasps, finger, clearance, handover
  // time and the other free fingers it must clear.
  explicit Environment(const TransitRequest& req)
      : scene(req.scene),
        profile(req.profile),
        phases(req.phases),
        finger(req.finger),
        min_clearance(req.min_clearance),
        handover_time(req.handover_time),
        others(req.others),
        parked(req.parked) {}

  const Scene* scene = nullptr;
  const RotationProfile* profile = nullptr;
  const std::vector<GraspPhase>* phases = nullptr;
  int finger = -1;
  double min_clearance = 0.0;
  double handover_time = 0.0;
  mutable std::vector<double> starts;  // cache of the phases' start times
  mutable std::vector<HandoverWindow> windows;  // windows[p - 1]: the switch into phase p
  // The other free fingers: transits planned before this one, and parked fingers (never used).
  const std::vector<FreeMotion>* others = nullptr;
  const std::vector<FingerState>* parked = nullptr;

  double clearance_at(const FingerVec& q, double t) const {
    const Finger& f = scene->fingers[finger];
    for (int j = 0; j < f.dofs(); ++j)
      if (!f.joint_limits.empty() && (q[j] < f.joint_limits[j].lo || q[j] > f.joint_limits[j].hi))
        return -1.0;
    // The grasp that holds at t (a sample at a switch belongs to the new grasp); the phases'
    // start times are computed once (time_at is a bisection).
    if (starts.empty()) {
      for (std::size_t i = 0; i < phases->size(); ++i) starts.push_back(profile->time_at((*phases)[i].from));
      windows = phase_windows(*profile, handover_time, *phases);
    }
    int p = 0;
    for (std::size_t i = 1; i < starts.size(); ++i)
      if (t >= starts[i]) p = static_cast<int>(i);
    // Inside a handover window both grasps' fingers hold: the phase's and the other side's.
    std::vector<Contact> holding = (*phases)[static_cast<std::size_t>(p)].contacts;
    const auto add = [&](std::size_t other) {
      for (const Contact& c : (*phases)[other].contacts)
        if (std::none_of(holding.begin(), holding.end(), [&](const Contact& h) { return h.finger == c.finger; }))
          holding.push_back(c);
    };
    if (p > 0 && t <= windows[static_cast<std::size_t>(p) - 1].t_release) add(static_cast<std::size_t>(p) - 1);
    if (static_cast<std::size_t>(p) + 1 < phases->size() && t >= windows[static_cast<std::size_t>(p)].t_contact)
      add(static_cast<std::size_t>(p) + 1);
    std::vector<FingerState> states;
    for (const Contact& c : holding) {
      if (c.finger == finger) continue;
      JointState js;
      if (!contact_joint_state(*scene, *profile, c, t, js)) return -1.0;
      FingerState s;
      s.finger = c.finger;
      s.q = js.q;
      s.in_contact = true;
      states.push_back(s);
    }
    if (others)
      for (const FreeMotion& m : *others)
        if (m.finger != finger && t >= m.t_start && t <= m.t_end) {
          FingerState o;
          o.finger = m.finger;
          o.q = m.state(t).q;
          o.in_contact = false;
          states.push_back(o);
        }
    if (parked)
      for (const FingerState& o : *parked)
        if (o.finger != finger) states.push_back(o);
    FingerState me;
    me.finger = finger;
    me.q = q;
    // Free: near the object its tip is excluded by the collision rule (core/collision.hpp), as in
    // the verifier.
    me.in_contact = false;
    states.push_back(me);
    // Only pairs that involve the free finger matter here: the grasp's own clearance was
    // checked by the grasp check. Compute the free finger against the object and each other.
    double best = std::numeric_limits<double>::infinity();
    {
      const ClearanceResult r = clearance(*scene, profile->pose(t), {me}, CollisionOptions{});
      best = std::min(best, r.clearance);
    }
    for (std::size_t i = 0; i + 1 < states.size(); ++i) {
      FingerState other = states[i];
      CollisionOptions opt;
      opt.finger_finger = true;
      // Pair check: object distances of `other` are not ours; subtract nothing, take the pair.
      const ClearanceResult r = clearance(*scene, profile->pose(t), {other, me}, opt);
      if (r.state_b >= 0 || r.state_a == 1) best = std::min(best, r.clearance);
    }
    return best;
  }
};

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

// Configurations clear of the object and the contacting fingers over [t0, t1]: the tip at
// candidate points near the base (folded finger), in the order tried, those clear at every check
// time (at most `limit` of them).
std::vector<FingerVec> home_candidates(const Environment& env, double t0, double t1, std::size_t limit) {
  std::vector<FingerVec> out;
  const Finger& f = env.scene->fingers[env.finger];
  const Vec3 base = f.base_position;
  const double reach = f.planar_links[0].length + f.planar_links[1].length;
  const double r = 0.45 * reach;
  for (int k = 0; k < 16 && out.size() < limit; ++k) {
    const double ang = kPi / 2 + (k % 2 ? 1 : -1) * (k / 2) * kPi / 8;
    const Vec3 tip = base + r * Vec3(std::cos(ang), std::sin(ang), 0.0);
    FingerVec qq = FingerVec::Zero();
    if (inverse_kinematics(f, env.scene->dimension, tip, qq) != IkStatus::Ok) continue;
    bool clear = true;
    const int n = t1 > t0 ? std::max(2, static_cast<int>(std::ceil((t1 - t0) / 0.01))) : 0;
    for (int i = 0; i <= n && clear; ++i)
      clear = env.clearance_at(qq, n > 0 ? t0 + (t1 - t0) * i / n : t0) > env.min_clearance;
    if (clear) out.push_back(qq);
  }
  return out;
}

bool home_configuration(const Environment& env, double t0, double t1, FingerVec& q) {
  const std::vector<FingerVec> c = home_candidates(env, t0, t1, 1);
  if (c.empty()) return false;
  q = c.front();
  return true;
}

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

Vec3 outward_normal(const Scene& scene, const Vec3& p) {
  return -inward_normal_at(scene.object.shape, 2, p);
}

}  // namespace

std::vector<OffsetCandidate> offset_candidates(const Scene& scene, const RotationProfile& profile, int finger,
                                               const Vec3& p, double t_at) {
  const Vec3 n_out = outward_normal(scene, p);
  // Towards the finger's base, in the object frame at t_at, kept outward of the surface.
  const Pose pose = profile.pose(t_at);
  const Vec3 tip_U = pose.position + pose.R * p;
  Vec3 b = pose.R.transpose() * (scene.fingers[static_cast<std::size_t>(finger)].base_position - tip_U);
  b.z() = 0.0;
  if (b.norm() > 0.0) b.normalize();
  std::vector<Vec3> dirs{n_out};
  for (const double w : {1.0, 3.0}) {
    const Vec3 v = n_out + w * b;
    if (v.norm() > 1e-9 && v.normalized().dot(n_out) > 0.2) dirs.push_back(v.normalized());
  }
  std::vector<OffsetCandidate> out;
  for (const double len : {kTransitOffset, 0.5 * kTransitOffset})
    for (const Vec3& v : dirs) out.push_back({v, len});
  return out;
}

double transit_piece_time(double t_start, double t_end) { return std::min(0.1, (t_end - t_start) / 6.0); }

bool transit_in_time(const Scene& scene, const RotationProfile& profile, int finger, const Vec3& release_point,
                     double t_start, const Vec3& regrasp_point, double t_end) {
  const double span = t_end - t_start;
  if (!(span > 0.0)) return false;
  const double delta = transit_piece_time(t_start, t_end);
  const double budget = kTransitJointSpeed * (span - 2.0 * delta);
  // The configurations at the retreat's end and at the approach's start, for every candidate.
  const auto ends = [&](const Vec3& p, double t_at, double t) {
    std::vector<FingerVec> qs;
    for (const OffsetCandidate& c : offset_candidates(scene, profile, finger, p, t_at)) {
      JointState js;
      if (offset_joint_state(scene, profile, finger, p, c.direction, c.length, 0.0, 0.0, t, js)) qs.push_back(js.q);
    }
    return qs;
  };
  const std::vector<FingerVec> from = ends(release_point, t_start, t_start + delta);
  const std::vector<FingerVec> to = ends(regrasp_point, t_end, t_end - delta);
  const int dofs = scene.fingers[static_cast<std::size_t>(finger)].dofs();
  for (const FingerVec& a : from)
    for (const FingerVec& b : to) {
      double travel = 0.0;
      for (int j = 0; j < dofs; ++j) travel = std::max(travel, std::abs(b[j] - a[j]));
      if (travel <= budget) return true;
    }
  return false;
}

TransitResult plan_transit(const TransitRequest& req) {
  TransitResult res;
  const Scene& scene = *req.scene;
  const Finger& f = scene.fingers[req.finger];
  const int dofs = f.dofs();
  auto traj = std::make_shared<Trajectory>();
  traj->scene = req.scene;
  traj->profile_copy.emplace(*req.profile);
  traj->profile = &*traj->profile_copy;
  traj->finger = req.finger;
  traj->t_a = req.t_start;
  traj->t_b = req.t_end;
  traj->from_contact = req.from_contact;
  traj->to_contact = req.to_contact;
  traj->p_release = req.release_point;
  traj->p_regrasp = req.regrasp_point;
  if (req.from_contact) traj->n_release = outward_normal(scene, req.release_point);
  if (req.to_contact) traj->n_regrasp = outward_normal(scene, req.regrasp_point);
  const double span = req.t_end - req.t_start;
  if (!(span > 0.0)) {
    res.error = "empty transit interval";
    return res;
  }
  const double delta = transit_piece_time(req.t_start, req.t_end);
  traj->retreat_end = req.from_contact ? req.t_start + delta : req.t_start;
  traj->approach_start = req.to_contact ? req.t_end - delta : req.t_end;
  const Environment env(req);

  {
    // The middle piece: RRTConnect in (q, t), from the retreat's end (or the home configuration
    // at rest) to the approach's start (or home). A finger released for good (free from t = 0)
    // first tries to stay at its retreat's (approach's) offset, following the object: no middle.
    JointState s0, s1;
    traj->has_middle = false;
    // The retreat and the approach: the first of a few directions and lengths (transit.hpp)
    // along which the tip leaves (reaches) its contact within reach, clear of the object away
    // from the tip and of the other fingers. A finger stretched at its contact may not reach
    // 5 cm out along the normal, but can back off towards its base.
    const auto piece_clear = [&](double t0, double t1) {
      const int n = std::max(1, static_cast<int>(std::ceil((t1 - t0) / kTransitCheckStep)));
      for (int i = 0; i <= n; ++i) {
        const double t = t0 + (t1 - t0) * static_cast<double>(i) / n;
        JointState js;
        if (!traj->eval(t, js) || env.clearance_at(js.q, t) <= env.min_clearance) return false;
      }
      return true;
    };
    const auto choose = [&](const Vec3& p, double t_at, Vec3& dir, double& d, double t0, double t1) {
      for (const OffsetCandidate& c : offset_candidates(scene, *req.profile, req.finger, p, t_at)) {
        dir = c.direction;
        d = c.length;
        if (piece_clear(t0, t1)) return true;
      }
      dir = outward_normal(scene, p);
      d = kTransitOffset;
      return false;
    };
    const bool retreat_clear =
        !req.from_contact || choose(req.release_point, req.t_start, traj->n_release, traj->d_release, req.t_start,
                                    traj->retreat_end);
    const bool approach_clear =
        !req.to_contact || choose(req.regrasp_point, req.t_end, traj->n_regrasp, traj->d_regrasp,
                                  traj->approach_start, req.t_end);
    if (!retreat_clear || !approach_clear) {
      res.start_blocked = !retreat_clear;
      res.goal_blocked = !approach_clear;
      res.error = "finger \"" + f.name + "\": no collision-free transit found" +
                  (retreat_clear ? std::string() : std::string(" (no retreat from the released contact is reachable and clear)")) +
                  (approach_clear ? std::string() : std::string(" (no approach to the new contact is reachable and clear)"));
      return res;
    }
    const bool follow = req.from_contact != req.to_contact &&
                        (req.from_contact ? piece_clear(traj->retreat_end, req.t_end)
                                          : piece_clear(req.t_start, traj->approach_start));
    if (!follow) {
      // The middle piece's ends. A contact end is the retreat's end (the approach's start). A
      // free end (free from t = 0, or released for good) may be any configuration clear at its
      // time, so it has several candidates and the search takes whichever it reaches: following
      // the object at the other end's offset, standing still where that end's piece ends or
      // begins, and the folded home configurations near the base.
      std::vector<FingerVec> starts, goals;
      if (req.from_contact) {
        if (!traj->eval(traj->retreat_end, s0)) {
          res.error = "retreat unreachable";
          return res;
        }
        starts.push_back(s0.q);
      }
      if (req.to_contact) {
        if (!traj->eval(traj->approach_start, s1)) {
          res.error = "approach unreachable";
          return res;
        }
        goals.push_back(s1.q);
      }
      const auto free_end = [&](double t, const FingerVec* still, std::vector<FingerVec>& out) {
        std::vector<FingerVec> c;
        JointState js;
        // No middle yet: the offset that follows the object.
        if ((req.from_contact || req.to_contact) && traj->eval(t, js)) c.push_back(js.q);
        if (still) c.push_back(*still);
        for (const FingerVec& q : home_candidates(env, t, t, 16)) c.push_back(q);
        for (const FingerVec& q : c)
          if (q.allFinite() && env.clearance_at(q, t) > env.min_clearance) out.push_back(q);
      };
      if (!req.from_contact) free_end(req.t_start, req.to_contact ? &s1.q : nullptr, starts);
      if (!req.to_contact) free_end(req.t_end, req.from_contact ? &s0.q : nullptr, goals);
      if (starts.empty() || goals.empty()) {
        res.start_blocked = starts.empty();
        res.goal_blocked = goals.empty();
        res.error = "finger \"" + f.name + "\": no collision-free " +
                    (starts.empty() ? std::string("start") : std::string("end")) + " configuration";
        return res;
      }
      auto space = std::make_shared<ob::RealVectorStateSpace>(dofs + 1);
      ob::RealVectorBounds bounds(dofs + 1);
      for (int j = 0; j < dofs; ++j) {
        const bool lim = !f.joint_limits.empty();
        bounds.setLow(j, lim ? f.joint_limits[j].lo : -1.5 * kPi);
        bounds.setHigh(j, lim ? f.joint_limits[j].hi : 1.5 * kPi);
      }
      bounds.setLow(dofs, traj->retreat_end);
      bounds.setHigh(dofs, traj->approach_start);
      space->setBounds(bounds);
      auto si = std::make_shared<ob::SpaceInformation>(space);
      si->setStateValidityChecker([&env, dofs](const ob::State* s) {
        const auto* v = s->as<ob::RealVectorStateSpace::StateType>();
        FingerVec q = FingerVec::Zero();
        for (int j = 0; j < dofs; ++j) q[j] = v->values[j];
        return env.clearance_at(q, v->values[dofs]) > env.min_clearance;
      });
      TimedMotionValidator::Ends ends;
      ends.t_first = traj->retreat_end;
      ends.t_last = traj->approach_start;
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
      const bool start_valid = usable(starts, traj->retreat_end);
      const bool goal_valid = usable(goals, traj->approach_start);
      if (!start_valid || !goal_valid) {
        res.start_blocked = !start_valid;
        res.goal_blocked = !goal_valid;
        res.error = "finger \"" + f.name + "\": no collision-free transit found" +
                    (start_valid ? std::string() : std::string(" (its start configuration is in collision or out of bounds)")) +
                    (goal_valid ? std::string() : std::string(" (its goal configuration is in collision or out of bounds)"));
        return res;
      }
      auto pdef = std::make_shared<ob::ProblemDefinition>(si);
      for (const FingerVec& q : starts) pdef->addStartState(state_at(q, traj->retreat_end));
      auto goal_states = std::make_shared<ob::GoalStates>(si);
      for (const FingerVec& q : goals) goal_states->addState(state_at(q, traj->approach_start));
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
        return res;
      }
      og::PathGeometric grid(si);
      og::PathGeometric* path = nullptr;
      if (st == ob::PlannerStatus::EXACT_SOLUTION) {
        path = pdef->getSolutionPath()->as<og::PathGeometric>();
      } else if (dofs == 2 && grid_path(env, si, bounds, starts, traj->retreat_end, goals, traj->approach_start, grid)) {
        path = &grid;  // both ends valid (checked above); RRTConnect missed a path the grid has
        res.grid = true;
      } else {
        res.error = "finger \"" + f.name + "\": no collision-free transit found";
        return res;
      }
      og::PathSimplifier simplifier(si);
      simplifier.reduceVertices(*path);
      simplifier.shortcutPath(*path);
      (void)retime_path(si, dofs, *path);
      for (std::size_t i = 0; i < path->getStateCount(); ++i) {
        const auto* v = path->getState(i)->as<ob::RealVectorStateSpace::StateType>();
        FingerVec q = FingerVec::Zero();
        for (int j = 0; j < dofs; ++j) q[j] = v->values[j];
        traj->wq.push_back(q);
        traj->wt.push_back(v->values[dofs]);
      }
      traj->v0 = s0.qd;
      traj->a0 = s0.qdd;
      traj->v1 = s1.qd;
      traj->a1 = s1.qdd;
      traj->has_middle = true;
      res.waypoints = static_cast<int>(traj->wq.size());
    }
  }

  // Re-check the whole time-parametrised trajectory.
  res.min_clearance = std::numeric_limits<double>::infinity();
  const int n = std::max(2, static_cast<int>(std::ceil(span / kTransitCheckStep)));
  for (int i = 0; i <= n; ++i) {
    const double t = req.t_start + span * static_cast<double>(i) / n;
    JointState js;
    if (!traj->eval(t, js) || !js.q.allFinite() || !js.qd.allFinite() || !js.qdd.allFinite()) {
      res.error = "finger \"" + f.name + "\": transit unreachable at t = " + std::to_string(t) + " s";
      return res;
    }
    // The retreat and approach ends touch the object by design (tip exclusion applies there).
    const double c = env.clearance_at(js.q, t);
    res.min_clearance = std::min(res.min_clearance, c);
    if (c <= req.min_clearance) {
      res.error = "finger \"" + f.name + "\": transit collides at t = " + std::to_string(t) + " s";
      return res;
    }
  }
  res.motion.finger = req.finger;
  res.motion.t_start = req.t_start;
  res.motion.t_end = req.t_end;
  res.motion.state = [traj](double t) {
    JointState js;
    if (!traj->eval(t, js)) {  // not expected after the re-check; never a silent zero
      const double nan = std::numeric_limits<double>::quiet_NaN();
      js.q.setConstant(nan);
      js.qd.setConstant(nan);
      js.qdd.setConstant(nan);
    }
    return js;
  };
  res.motion.moving = [traj](double t) {
    return (traj->from_contact && t <= traj->retreat_end + 1e-12) || (traj->to_contact && t >= traj->approach_start - 1e-12) ||
           traj->has_middle;
  };
  res.ok = true;
  return res;
}

TransitPlan plan_transits(const Task& task, const std::vector<GraspPhase>& phases, double min_clearance) {
  TransitPlan out;
  const Scene& scene = task.scene;
  const RotationProfile profile(task.motion);
  const int nf = static_cast<int>(scene.fingers.size());
  out.rest.assign(static_cast<std::size_t>(nf), FingerVec::Zero());
  // Handover windows: a release at the switch into phase p ends its window (the finger leaves
  // at t_release), a regrasp at the switch into phase q starts it (the finger touches at
  // t_contact).
  const std::vector<HandoverWindow> windows = phase_windows(task, phases);
  const double D = profile.duration();
  auto holds = [&](std::size_t p, int fi, Vec3* point) {
    for (const Contact& c : phases[p].contacts)
      if (c.finger == fi) {
        if (point) *point = c.p_OC;
        return true;
      }
    return false;
  };
  // Fingers that are never used wait out of the way first, at configurations clear of the
  // object, the holding fingers and each other throughout the motion; then the transits, each
  // clear of the transits planned before it and of the parked fingers.
  std::vector<FingerState> parked;
  // The transit request of finger fi (clear of the parked fingers); Environment(request(fi)) is
  // its collision context.
  const auto request = [&](int fi) {
    TransitRequest req;
    req.scene = &scene;
    req.profile = &profile;
    req.phases = &phases;
    req.finger = fi;
    req.min_clearance = min_clearance;
    req.handover_time = task.planner.handover_time;
    req.parked = &parked;
    return req;
  };
  std::vector<int> unused_moving;
  std::vector<bool> used(static_cast<std::size_t>(nf), false);
  for (std::size_t p = 0; p < phases.size(); ++p)
    for (const Contact& c : phases[p].contacts) used[static_cast<std::size_t>(c.finger)] = true;
  for (int fi = 0; fi < nf; ++fi) {
    if (used[static_cast<std::size_t>(fi)]) continue;
    if (!home_configuration(Environment(request(fi)), 0.0, D, out.rest[static_cast<std::size_t>(fi)])) {
      // No place to wait still: the finger moves out of the way, a transit from a free start to
      // a free end (kept with the transits; later transits clear it).
      unused_moving.push_back(fi);
      continue;
    }
    FingerState st;
    st.finger = fi;
    st.q = out.rest[static_cast<std::size_t>(fi)];
    st.in_contact = false;
    parked.push_back(st);
  }
  std::vector<FreeMotion> moving;  // the unused fingers that cannot wait still
  for (const int fi : unused_moving) {
    TransitRequest req = request(fi);
    req.t_start = 0.0;
    req.t_end = D;
    req.others = &moving;
    const TransitResult r = plan_transit(req);
    if (!r.ok) {
      out.error = "transit: finger \"" + scene.fingers[static_cast<std::size_t>(fi)].name +
                  "\" is never used and can neither wait clear of the object and the other fingers nor move "
                  "clear of them" + (r.time_capped ? " (" + r.error + ")" : std::string());
      out.time_capped = r.time_capped;
      // The holders that box it in are to blame: the switch into the phase that holds when no
      // folded pose near its base is clear any more (the first such instant, 10 ms steps; the
      // first switch when that is phase 0). None without a switch, or when every instant has one.
      out.blame_phase = -1;
      if (!r.time_capped && phases.size() > 1) {
        const Environment env(request(fi));
        const int steps = std::max(1, static_cast<int>(std::ceil(D / 0.01)));
        for (int i = 0; i <= steps && out.blame_phase < 0; ++i) {
          const double t = D * i / steps;
          if (!home_candidates(env, t, t, 1).empty()) continue;
          int p = 0;
          for (std::size_t k = 1; k < phases.size(); ++k)
            if (t >= profile.time_at(phases[k].from)) p = static_cast<int>(k);
          out.blame_phase = std::max(1, p);
        }
      }
      return out;
    }
    moving.push_back(r.motion);
  }
  // The transits in a finger order: each clears those planned before it. When one fails where
  // an earlier-planned transit overlaps it in time, its finger goes first and all are planned
  // again (once per finger; deterministic).
  std::vector<int> order;
  for (int fi = 0; fi < nf; ++fi)
    if (used[static_cast<std::size_t>(fi)]) order.push_back(fi);
  std::vector<bool> promoted(static_cast<std::size_t>(nf), false);
  for (;;) {
    out.motions = moving;
    int failed = -1;
    bool overlapped = false;
    for (const int fi : order) {
      std::size_t p = 0;
      while (p < phases.size()) {
        if (holds(p, fi, nullptr)) {
          ++p;
          continue;
        }
        // A free interval [p, q): released at the start of p (if p > 0), regrasped at q (if any).
        std::size_t q = p;
        while (q < phases.size() && !holds(q, fi, nullptr)) ++q;
        TransitRequest req = request(fi);
        req.from_contact = p > 0;
        if (req.from_contact) holds(p - 1, fi, &req.release_point);
        req.t_start = p > 0 ? windows[p - 1].t_release : 0.0;
        req.to_contact = q < phases.size();
        if (req.to_contact) holds(q, fi, &req.regrasp_point);
        req.t_end = req.to_contact ? windows[q - 1].t_contact : D;
        req.others = &out.motions;
        const TransitResult r = plan_transit(req);
        if (!r.ok && r.time_capped) {
          out.error = "transit: " + r.error;
          out.time_capped = true;
          return out;
        }
        if (!r.ok) {
          out.error = "transit: " + r.error;
          // Blame the release unless only the regrasp end is blocked: the grasp entered at the
          // release can be entered from other grasps (another release point), whereas forbidding
          // the regrasp removes it whatever the finger did before.
          const bool blame_release = p > 0 && (r.start_blocked || !r.goal_blocked || q >= phases.size());
          out.blame_phase = blame_release || q >= phases.size() ? static_cast<int>(p) : static_cast<int>(q);
          failed = fi;
          out.failed_finger = fi;
          out.failed_from = static_cast<int>(p);
          out.failed_to = static_cast<int>(q);
          out.start_blocked = r.start_blocked;
          out.goal_blocked = r.goal_blocked;
          for (const FreeMotion& m : out.motions)
            overlapped = overlapped || (m.t_start < req.t_end && m.t_end > req.t_start);
          break;
        }
        out.motions.push_back(r.motion);
        p = q;
      }
      if (failed >= 0) break;
    }
    if (failed < 0) break;
    if (!overlapped || promoted[static_cast<std::size_t>(failed)]) return out;
    promoted[static_cast<std::size_t>(failed)] = true;
    order.erase(std::find(order.begin(), order.end(), failed));
    order.insert(order.begin(), failed);
  }
  out.error.clear();
  out.blame_phase = -1;
  out.ok = true;
  return out;
}

}  // namespace regrasp::planner
