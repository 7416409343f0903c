// Planning the tasks users write: signed and range switch angles (the task reader), the lattice
// prefilter against the unfiltered lattice, movable switches against the fixed switch they
// contain, handover half-widths for switch ranges, inserted regrasps, work budgets and the
// wall-clock limit as an error; the analysis's shortcuts (a placed grasp checked once, a
// handover window's clearance from its parts, the look-ahead) against what they stand for.
#include "core/collision.hpp"
#include "core/dynamics.hpp"
#include "core/io/plan_io.hpp"
#include "core/kinematics.hpp"
#include "core/io/scene_io.hpp"
#include "core/shape.hpp"
#include "core/verify.hpp"
#include "core/build_info.hpp"
#include "planner/handover.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/transit.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <sstream>

#include <array>
#include <chrono>
#include <thread>

#include <cmath>
#include <map>
#include <string>
#include <tuple>

namespace regrasp::planner {
namespace {

using io::Json;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

Json small_json() { return io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_small.json"); }
Json baton_json() { return io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json"); }

std::string parse_error(const Json& j) {
  try {
    (void)io::parse_task(j);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

SequenceOptions small_options() {
  SequenceOptions opt;
  opt.check_step = 15.0 * kDeg;
  opt.face_windows = 4;
  return opt;
}

TEST(TaskAngles, SignedClockwiseEqualsMagnitudes) {
  Json mag = small_json();
  mag["motion"]["rotate_deg"] = -60;
  Json sig = mag;
  sig["phases"][1]["from_deg"] = -20;
  sig["phases"][2]["from_deg"] = -40;
  const Task a = io::parse_task(mag), b = io::parse_task(sig);
  ASSERT_EQ(a.phases.size(), b.phases.size());
  for (std::size_t p = 0; p < a.phases.size(); ++p) {
    EXPECT_DOUBLE_EQ(a.phases[p].from, b.phases[p].from);
    EXPECT_FALSE(b.phases[p].movable());
  }
  EXPECT_NEAR(b.phases[2].from, 40 * kDeg, 1e-15);
}

TEST(TaskAngles, MixedFormsAndWrongSignsAreErrors) {
  Json mixed = small_json();
  mixed["motion"]["rotate_deg"] = -60;
  mixed["phases"][1]["from_deg"] = -20;  // signed
  mixed["phases"][2]["from_deg"] = 40;   // magnitude
  const std::string e = parse_error(mixed);
  EXPECT_NE(e.find("phases[2].from_deg"), std::string::npos) << e;
  EXPECT_NE(e.find("phases[1]"), std::string::npos) << e;  // names the phase of the other form
  Json ccw = small_json();
  ccw["phases"][1]["from_deg"] = -20;
  EXPECT_NE(parse_error(ccw).find("clockwise"), std::string::npos);
  Json decreasing = small_json();
  decreasing["motion"]["rotate_deg"] = -60;
  decreasing["phases"][1]["from_deg"] = -40;
  decreasing["phases"][2]["from_deg"] = -20;
  EXPECT_NE(parse_error(decreasing).find("decreasing"), std::string::npos) << parse_error(decreasing);
}

TEST(TaskAngles, RangesParseAndBadRangesAreErrors) {
  Json j = small_json();
  j["phases"][1]["from_deg"] = {15, 25};
  const Task t = io::parse_task(j);
  EXPECT_TRUE(t.phases[1].movable());
  EXPECT_NEAR(t.phases[1].from_lo, 15 * kDeg, 1e-15);
  EXPECT_NEAR(t.phases[1].from_hi, 25 * kDeg, 1e-15);
  Json overlap = small_json();
  overlap["phases"][1]["from_deg"] = {15, 45};
  EXPECT_NE(parse_error(overlap).find("phases[2].from_deg"), std::string::npos) << parse_error(overlap);
  Json empty = small_json();
  empty["phases"][1]["from_deg"] = {20, 20};
  EXPECT_NE(parse_error(empty).find("phases[1].from_deg"), std::string::npos);
  Json three = small_json();
  three["phases"][1]["from_deg"] = {10, 20, 30};
  EXPECT_NE(parse_error(three).find("phases[1].from_deg"), std::string::npos);
  Json first = small_json();
  first["phases"][0]["from_deg"] = {0, 5};
  EXPECT_NE(parse_error(first).find("phases[0].from_deg"), std::string::npos);
}

TEST(Handover, RangesUseTheNarrowestGaps) {
  // Fixed switches: the rule of handover_windows(); ranges: the gaps at their inner ends.
  const std::vector<double> t = {1.0, 2.0};
  const std::vector<double> fixed = handover_half_widths(t, t, 3.0, 0.9);
  EXPECT_NEAR(fixed[0], 1.0 / 3.0, 1e-15);
  const std::vector<double> lo = {0.9, 1.8}, hi = {1.2, 2.0};
  const std::vector<double> h = handover_half_widths(lo, hi, 3.0, 0.9);
  EXPECT_NEAR(h[0], std::min({0.45, 0.9 / 3.0, (1.8 - 1.2) / 3.0}), 1e-15);
  EXPECT_NEAR(h[1], std::min({0.45, (1.8 - 1.2) / 3.0, (3.0 - 2.0) / 3.0}), 1e-15);
  // Whatever the choice inside the ranges, windows never overlap.
  for (double a : {0.9, 1.2})
    for (double b : {1.8, 2.0}) EXPECT_LT(a + h[0], b - h[1]);
}

// The prefilter removes only candidates that check_grasp would reject: the enumeration optimum
// with it equals the one without (same lattice placer, called through a wrapper that the model
// does not recognise, so it prefilters nothing).
TEST(Prefilter, EnumerationUnchanged) {
  const Task task = io::parse_task(small_json());
  auto filtered = std::make_shared<SequenceModel>(task, small_options(), place_at_cell_centres);
  auto plain = std::make_shared<SequenceModel>(task, small_options(),
                                               [](const OptimizeRequest& r) { return place_at_cell_centres(r); });
  const SequenceResult a = enumerate_sequences(filtered);
  const SequenceResult b = enumerate_sequences(plain);
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_DOUBLE_EQ(a.cost, b.cost);
  ASSERT_EQ(a.grasps.size(), b.grasps.size());
  for (std::size_t p = 0; p < a.grasps.size(); ++p) EXPECT_TRUE(a.grasps[p].same_as(b.grasps[p])) << "phase " << p;
  EXPECT_LT(a.placements, b.placements);  // and it does prune
  // Every cell the prefilter refuses for a finger fails check_grasp when that finger holds
  // there, whatever the partner.
  for (int f = 0; f < filtered->finger_count(); ++f)
    for (int c = 0; c < filtered->cell_count(); ++c) {
      const std::vector<int> fingers{f, (f + 1) % filtered->finger_count()};
      const std::vector<int> cands = filtered->initial_candidates(fingers);
      for (int other = 0; other < filtered->cell_count(); ++other) {
        const int lo = std::min(fingers[0], fingers[1]);
        const int code = lo == f ? c + filtered->cell_count() * other : other + filtered->cell_count() * c;
        if (std::find(cands.begin(), cands.end(), code) != cands.end()) continue;
        GraspNode n;
        EXPECT_FALSE(plain->initial(fingers, n, code)) << "finger " << f << " cell " << c << " partner cell " << other;
      }
    }
}

// A placer request as bytes (every field the lattice placer reads), for placers that record
// or replay the placements a model asks for.
std::string request_key(const OptimizeRequest& r) {
  std::string k;
  const auto put = [&k](double v) { k.append(reinterpret_cast<const char*>(&v), sizeof v); };
  const auto pose = [&](const Pose& p) {
    for (int i = 0; i < 3; ++i) put(p.position[i]);
    put(p.phi);
  };
  pose(r.pose);
  for (Eigen::Index i = 0; i < r.weights.size(); ++i) put(r.weights[i]);
  for (const Contact& c : r.fixed) {
    put(c.finger);
    for (int i = 0; i < 3; ++i) put(c.p_OC[i]);
  }
  for (const FreeContact& f : r.free) {
    put(f.finger);
    for (const std::string& face : f.faces) k += face + '|';
    put(f.window_lo);
    put(f.window_hi);
  }
  for (const Pose& p : r.also_feasible_at) pose(p);
  for (const FingerState& o : r.feasibility.obstacles) {
    put(o.finger);
    for (Eigen::Index i = 0; i < o.q.size(); ++i) put(o.q[i]);
  }
  return k;
}

// Grasp size 3 with four fingers on a small lattice (GraspSizeThree below).
Json grasp3_json() {
  Json j = small_json();
  Json f4 = j["hand"]["fingers"][1];
  f4["name"] = "f4";
  f4["base"] = {0.0, 3.0};  // above the baton
  j["hand"]["fingers"].push_back(f4);
  j["grasp_size"] = 3;
  return j;
}

// The kept contacts of a regrasp are prefiltered too (SequenceModel::successor_candidates): on a
// grasp-3 task, where two contacts are kept, every successor that the unfiltered model places
// from a grasp it lists is among the filtered model's candidates, and the enumeration optimum is
// the same.
TEST(Prefilter, KeptContactsAreFilteredExactly) {
  const Task task = io::parse_task(grasp3_json());
  SequenceOptions opt = small_options();
  opt.face_windows = 2;
  auto filtered = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  auto plain = std::make_shared<SequenceModel>(task, opt, [](const OptimizeRequest& r) { return place_at_cell_centres(r); });
  const SequenceResult a = enumerate_sequences(filtered);
  const SequenceResult b = enumerate_sequences(plain);
  ASSERT_TRUE(a.ok()) << a.message;
  ASSERT_TRUE(b.ok()) << b.message;
  EXPECT_DOUBLE_EQ(a.cost, b.cost);
  EXPECT_LT(a.placements, b.placements);
  plain->analyse();
  ASSERT_TRUE(plain->analysed());
  int successors = 0, pruned = 0;
  for (int p = 0; p + 1 < plain->phase_count(); ++p)
    for (const GraspNode& n : plain->continuable_nodes(p))
      for (int i = 0; i < n.count; ++i)
        for (int g = 0; g < plain->finger_count(); ++g) {
          if (n.holds(g)) continue;
          const int r = n.finger[static_cast<std::size_t>(i)];
          const std::vector<int>& listed = filtered->successor_candidates(n, r, g);
          for (const int c : plain->successor_candidates(n, r, g)) {
            GraspNode next;
            const bool in_list = std::find(listed.begin(), listed.end(), c) != listed.end();
            if (plain->successor(n, r, g, next, c)) {
              ++successors;
              EXPECT_TRUE(in_list) << "phase " << p << " release " << r << " regrasp " << g << " candidate " << c;
            } else if (!in_list) {
              ++pruned;
            }
          }
        }
  EXPECT_GT(successors, 0);
  EXPECT_GT(pruned, 0);
}

// The lattice model of `task` with small_options(), analysed.
std::shared_ptr<SequenceModel> analysed_lattice_model(const Task& task) {
  auto model = std::make_shared<SequenceModel>(task, small_options(), place_at_cell_centres);
  model->analyse();
  EXPECT_TRUE(model->analysed());
  return model;
}

// A grasp the cell placer returns is not checked for its links' clearance and force closure
// again (the placer checked them at every sample of its phase; SequenceModel::evaluate_info's
// `placed`), and its mu_T comes from the check's own evaluation: every grasp the lattice model
// lists (grasp sizes 2 and 3) has the verdict and the mu_T values that a model whose placer is
// not known to be the cell placer (so that it checks everything) finds for it.
TEST(CellPlacer, PlacedGraspsHaveTheFullChecksInfo) {
  for (const Json& j : {small_json(), grasp3_json()}) {
    const Task task = io::parse_task(j);
    auto lattice = analysed_lattice_model(task);
    auto full = std::make_shared<SequenceModel>(task, small_options(),
                                                [](const OptimizeRequest& r) { return place_at_cell_centres(r); });
    int compared = 0;
    for (int p = 0; p < lattice->phase_count(); ++p)
      for (const GraspNode& n : lattice->continuable_nodes(p)) {
        const SequenceModel::NodeInfo a = lattice->info(n);
        const SequenceModel::NodeInfo b = full->info(n);
        EXPECT_EQ(a.valid, b.valid) << "phase " << p << ": " << b.why;
        EXPECT_EQ(a.mu_start, b.mu_start) << "phase " << p;
        EXPECT_EQ(a.mu_min, b.mu_min) << "phase " << p;
        EXPECT_EQ(a.mu_end, b.mu_end) << "phase " << p;
        ++compared;
      }
    EXPECT_GT(compared, 10);
  }
}

// On the lattice the cell placer skips the clearance of a grasp whose contacts and pairs of
// contacts the prefilter has all passed (SequenceOptions::skip_known_clearance): with and without
// the skip, the analysis lists the same grasps, makes the same placements and refuses the same
// candidates for the same reasons, and the search ends at the same cost. (It fails if the skip
// turns off more than the clearance; a clearance the prefilter had not passed cannot reach the
// placer in these tasks, so that the skip is taken shows only in the time.)
TEST(CellPlacer, ClearanceThePrefilterPassedIsNotCheckedAgain) {
  for (const Json& j : {small_json(), grasp3_json()}) {
    const Task task = io::parse_task(j);
    std::shared_ptr<SequenceModel> models[2];
    SequenceResult results[2];
    for (const bool skip : {false, true}) {
      SequenceOptions opt = small_options();
      opt.face_windows = 2;  // small enough to enumerate at grasp size 3
      opt.skip_known_clearance = skip;
      models[skip] = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
      results[skip] = enumerate_sequences(models[skip]);
      models[skip]->analyse();
      ASSERT_TRUE(models[skip]->analysed());
    }
    const SequenceModel &off = *models[0], &on = *models[1];
    ASSERT_TRUE(results[1].ok()) << results[1].message;
    EXPECT_EQ(results[1].cost, results[0].cost);
    EXPECT_EQ(on.placements(), off.placements());
    EXPECT_EQ(on.checks(), off.checks());
    for (int p = 0; p < on.phase_count(); ++p) {
      EXPECT_EQ(on.rejection_summary(p, 100), off.rejection_summary(p, 100)) << "phase " << p;
      const auto& x = on.continuable_nodes(p);
      const auto& y = off.continuable_nodes(p);
      ASSERT_EQ(x.size(), y.size()) << "phase " << p;
      for (std::size_t i = 0; i < x.size(); ++i) EXPECT_TRUE(x[i].same_as(y[i])) << "phase " << p;
    }
  }
}

// switch_clear() takes the clearance of the hand through a handover window as the smallest of
// its parts (each finger from the object, each pair of fingers from each other), each part
// computed once per pose: on regrasps from every listed grasp to contacts of grasps of the next
// phase, its verdicts are those of clearance() of the whole hand at the window's three poses
// (the released finger cleared by obstacle_clearance at the switch).
TEST(SwitchClear, PartsGiveTheWholeHandsVerdict) {
  const SequenceOptions opt = small_options();
  for (const Json& j : {small_json(), grasp3_json()}) {
    const Task task = io::parse_task(j);
    auto model = analysed_lattice_model(task);
    const Scene& scene = task.scene;
    const auto whole_hand = [&](const GraspNode& a, const GraspNode& b) {
      const PhaseSamples& in = model->samples(b);
      const PhaseSamples& prev = model->samples(a);
      const std::vector<Pose> window{in.poses.front(), in.poses[static_cast<std::size_t>(in.i_start)],
                                     prev.poses.back()};
      std::vector<Contact> all = a.contacts();
      for (const Contact& c : b.contacts())
        if (!a.holds(c.finger)) all.push_back(c);
      for (std::size_t w = 0; w < window.size(); ++w) {
        std::vector<FingerState> states;
        for (const Contact& c : all) {
          FingerState st;
          st.finger = c.finger;
          const Vec3 tip = window[w].position + contact_offset(scene, window[w], c.p_OC);
          if (inverse_kinematics(scene.fingers[static_cast<std::size_t>(c.finger)], 2, tip, st.q) != IkStatus::Ok)
            return false;
          states.push_back(st);
        }
        if (!(clearance(scene, window[w], states).clearance >= opt.feasibility.min_clearance)) return false;
        if (w != 1) continue;
        CollisionOptions pair_only;
        pair_only.with_object = false;
        for (int i = 0; i < a.count; ++i) {
          if (b.holds(all[static_cast<std::size_t>(i)].finger)) continue;
          for (std::size_t k = 0; k < states.size(); ++k)
            if (static_cast<int>(k) != i &&
                !(clearance(scene, window[w], {states[k], states[static_cast<std::size_t>(i)]}, pair_only).clearance >=
                  opt.feasibility.obstacle_clearance))
              return false;
        }
      }
      return true;
    };
    // The regrasping finger at the contacts of the next phase's listed grasps (any finger's),
    // and at the kept contacts themselves (blocked); the first 12 listed grasps of each phase.
    int clear = 0, blocked = 0;
    for (int p = 0; p + 1 < model->phase_count(); ++p) {
      const auto& here = model->continuable_nodes(p);
      const auto& next = model->continuable_nodes(p + 1);
      std::vector<Vec3> points;
      for (std::size_t m = 0; m < next.size() && m < 12; ++m)
        for (int i = 0; i < next[m].count; ++i) points.push_back(next[m].point[static_cast<std::size_t>(i)]);
      for (std::size_t m = 0; m < here.size() && m < 12; ++m) {
        const GraspNode& a = here[m];
        std::vector<Vec3> to = points;
        for (int i = 0; i < a.count; ++i) to.push_back(a.point[static_cast<std::size_t>(i)]);
        for (int r = 0; r < a.count; ++r)
          for (int g = 0; g < model->finger_count(); ++g) {
            if (a.holds(g)) continue;
            for (const Vec3& point : to) {
              GraspNode b = a;
              b.phase = p + 1;
              b.sw_in = a.sw_out;
              b.sw_out = 0;
              b.released = -1;
              b.finger[static_cast<std::size_t>(r)] = g;
              b.point[static_cast<std::size_t>(r)] = point;
              b.cell[static_cast<std::size_t>(r)] = -1;
              b.sort();
              const bool verdict = model->switch_clear(a, b);
              EXPECT_EQ(verdict, whole_hand(a, b)) << "phase " << p << ", release " << r << ", regrasp " << g;
              ++(verdict ? clear : blocked);
            }
          }
      }
    }
    EXPECT_GT(clear, 10);
    EXPECT_GT(blocked, 10);
  }
}

// Once the placement budget is spent, the continuation analysis keeps its negative answers
// (SequenceModel::continuable): no placement is computed any more, so they are the answers of
// the placements made so far. A model whose placer replays exactly those placements (and fails
// every other one), with no budget to spend, lists the same grasps per phase.
TEST(Budgets, AnswersAfterTheBudgetAreThoseOfThePlacementsMade) {
  const Task task = io::parse_task(grasp3_json());
  SequenceOptions opt = small_options();
  opt.face_windows = 2;
  opt.place_ahead = false;
  auto made = std::make_shared<std::map<std::string, OptimizeResult>>();
  SequenceOptions cut = opt;
  cut.max_placements = 400;
  auto recording = std::make_shared<SequenceModel>(task, cut, [made](const OptimizeRequest& r) {
    OptimizeResult out = place_at_cell_centres(r);
    made->emplace(request_key(r), out);
    return out;
  });
  recording->analyse();
  ASSERT_TRUE(recording->budget_exhausted());
  auto replaying = std::make_shared<SequenceModel>(task, opt, [made](const OptimizeRequest& r) {
    const auto it = made->find(request_key(r));
    if (it != made->end()) return it->second;
    OptimizeResult none;
    none.status = OptimizeStatus::Infeasible;
    none.message = "not placed";
    return none;
  });
  replaying->analyse();
  EXPECT_FALSE(replaying->budget_exhausted());
  ASSERT_TRUE(replaying->analysed());
  int listed = 0;
  for (int p = 0; p < recording->phase_count(); ++p) {
    const auto& x = recording->continuable_nodes(p);
    const auto& y = replaying->continuable_nodes(p);
    ASSERT_EQ(x.size(), y.size()) << "phase " << p;
    for (std::size_t i = 0; i < x.size(); ++i) EXPECT_TRUE(x[i].same_as(y[i])) << "phase " << p << ", grasp " << i;
    listed += static_cast<int>(x.size());
  }
  EXPECT_GT(listed, 0);
}

// Transit classes (SequenceModel::transit_classes, the generalised repair of plan_task): of the
// regrasps out of the optimum's initial grasp, those whose new contact lies on one face share
// their incoming class ('I': the finger comes from the start), those on another face do not;
// forbidding the class removes exactly the regrasps of its face from the search and leaves the
// others placeable.
TEST(TransitClasses, ForbiddingAClassRemovesItsFaceOnly) {
  const Task task = io::parse_task(baton_json());
  auto model = std::make_shared<SequenceModel>(task, sequence_options(task), place_at_cell_centres);
  const PlanarShape shape(task.scene.object.shape);
  const auto face_of = [&](const GraspNode& n, int finger) {
    for (int i = 0; i < n.count; ++i)
      if (n.finger[static_cast<std::size_t>(i)] == finger)
        return shape.face_index_at(shape.project(n.point[static_cast<std::size_t>(i)].head<2>()));
    return -1;
  };
  // An initial grasp, a regrasping finger and a face with at least two placeable regrasps (from
  // any release): the class of that finger and face. Every other placeable regrasp out of that
  // grasp (another finger or another face) is outside it.
  struct Regrasp {
    int release, regrasp, candidate;
    GraspNode node;
  };
  GraspNode a;
  int regrasp = -1, face = -1;
  std::vector<Regrasp> same, other;
  for (const std::vector<int>& fingers : model->initial_finger_sets()) {
    for (const int ic : model->initial_candidates(fingers)) {
      if (!model->initial(fingers, a, ic)) continue;
      std::map<std::pair<int, int>, std::vector<Regrasp>> groups;  // (finger, face)
      for (int i = 0; i < a.count; ++i)
        for (int f = 0; f < model->finger_count(); ++f) {
          if (a.holds(f)) continue;
          const int r = a.finger[static_cast<std::size_t>(i)];
          for (const int c : model->successor_candidates(a, r, f)) {
            GraspNode n;
            if (model->successor(a, r, f, n, c)) groups[{f, face_of(n, f)}].push_back({r, f, c, n});
          }
        }
      for (const auto& [k, v] : groups)
        if (v.size() >= 2 && face < 0 && groups.size() >= 2) std::tie(regrasp, face) = k;
      if (face < 0) continue;
      for (const auto& [k, v] : groups) {
        std::vector<Regrasp>& to = k == std::make_pair(regrasp, face) ? same : other;
        to.insert(to.end(), v.begin(), v.end());
      }
      break;
    }
    if (face >= 0) break;
  }
  ASSERT_GE(face, 0) << "no class with two placeable regrasps: the test says nothing";
  const std::string key = model->transit_class('I', a, same.front().node);
  ASSERT_FALSE(key.empty()) << "a finger not in the initial grasp comes from the start";
  EXPECT_EQ(key.front(), 'I');
  EXPECT_TRUE(model->transit_class('C', a, same.front().node).empty()) << "no contact was left before the initial grasp";
  for (const char kind : {'O', 'R', 'A'}) EXPECT_FALSE(model->transit_class(kind, a, same.front().node).empty()) << kind;
  for (const Regrasp& r : same) EXPECT_EQ(model->transit_class('I', a, r.node), key);
  for (const Regrasp& r : other) EXPECT_NE(model->transit_class('I', a, r.node), key);
  model->forbid_class(key);
  EXPECT_EQ(model->forbidden_class_count(), 1);
  for (const Regrasp& r : same) EXPECT_TRUE(model->class_forbidden(a, r.node));
  for (const Regrasp& r : other) EXPECT_FALSE(model->class_forbidden(a, r.node));
  for (const Regrasp& r : same) {
    GraspNode n;
    EXPECT_FALSE(model->successor(a, r.release, r.regrasp, n, r.candidate));
  }
  for (const Regrasp& r : other) {
    GraspNode n;
    EXPECT_TRUE(model->successor(a, r.release, r.regrasp, n, r.candidate));
  }
  EXPECT_NE(model->rejection_summary(1).find("transit class failed twice"), std::string::npos)
      << model->rejection_summary(1);
}

// A class of kind 'C' (a finger released at one switch regrasps at the next) names the contact
// the finger left. On the lattice that contact is dropped from the state wherever it cannot
// matter for the finger's time (SequenceModel::remember_release), and the search could then not
// tell the class: forbidding it would remove nothing and the repair would meet the same
// failure again. Once such a class is forbidden, the grasps entered by that release keep the
// released contact, and the regrasp of the class is refused.
TEST(TransitClasses, AForbiddenContactToContactClassIsSeenByTheSearch) {
  const Task task = io::parse_task(baton_json());
  auto model = std::make_shared<SequenceModel>(task, sequence_options(task), place_at_cell_centres);
  // A chain g0 -> g1 -> g2 whose finger r, released into g1, regrasps in g2, with g1's released
  // contact dropped from the state.
  struct Step {
    int release, regrasp, candidate;
  };
  GraspNode g0, g1, g2;
  Step s1{}, s2{};
  Vec3 left = Vec3::Zero();
  bool found = false;
  for (const std::vector<int>& fingers : model->initial_finger_sets()) {
    for (const int ic : model->initial_candidates(fingers)) {
      if (found || !model->initial(fingers, g0, ic)) continue;
      for (int i = 0; i < g0.count && !found; ++i)
        for (int x = 0; x < model->finger_count() && !found; ++x) {
          const int r = g0.finger[static_cast<std::size_t>(i)];
          if (g0.holds(x)) continue;
          for (const int c1 : model->successor_candidates(g0, r, x)) {
            if (found || !model->successor(g0, r, x, g1, c1) || g1.released >= 0) continue;
            for (int j = 0; j < g1.count && !found; ++j)
              for (const int c2 : model->successor_candidates(g1, g1.finger[static_cast<std::size_t>(j)], r)) {
                if (!model->successor(g1, g1.finger[static_cast<std::size_t>(j)], r, g2, c2)) continue;
                s1 = {r, x, c1};
                s2 = {g1.finger[static_cast<std::size_t>(j)], r, c2};
                left = g0.point[static_cast<std::size_t>(i)];
                found = true;
                break;
              }
          }
        }
    }
    if (found) break;
  }
  ASSERT_TRUE(found) << "no chain whose released contact is dropped: the test says nothing";
  EXPECT_TRUE(model->transit_class('C', g1, g2).empty()) << "the state does not hold the released contact";
  const std::string key = model->transit_class('C', g1, g2, &left);
  ASSERT_FALSE(key.empty());
  EXPECT_FALSE(model->class_forbidden(g1, g2));
  model->forbid_class(key);
  GraspNode again;
  ASSERT_TRUE(model->successor(g0, s1.release, s1.regrasp, again, s1.candidate));
  EXPECT_EQ(again.released, s1.release) << "the grasp entered by the release keeps the contact left";
  EXPECT_EQ(model->transit_class('C', again, g2), key);
  EXPECT_TRUE(model->class_forbidden(again, g2));
  GraspNode n;
  EXPECT_FALSE(model->successor(again, s2.release, s2.regrasp, n, s2.candidate));
}
// A movable switch's grid contains the fixed angle, so its optimum is at least as good; the
// search still equals the enumeration, and the chosen angle lies in the range.
TEST(MovableSwitch, OptimumNoWorseThanFixedAndSearchEqualsEnumeration) {
  (void)seed_ompl(7);
  Json j = small_json();
  const Task fixed = io::parse_task(j);
  j["phases"][1]["from_deg"] = {15, 25};
  const Task movable = io::parse_task(j);
  auto mf = std::make_shared<SequenceModel>(fixed, small_options(), place_at_cell_centres);
  auto mm = std::make_shared<SequenceModel>(movable, small_options(), place_at_cell_centres);
  ASSERT_EQ(mm->switch_choices(1), 3);  // 15, 20, 25 at the 5 deg grid
  const SequenceResult ef = enumerate_sequences(mf), em = enumerate_sequences(mm);
  ASSERT_TRUE(ef.ok() && em.ok()) << ef.message << " / " << em.message;
  EXPECT_LE(em.cost, ef.cost + 1e-12);
  SearchSettings s;
  s.informed = true;
  const SequenceResult found = plan_sequence(mm, s);
  ASSERT_TRUE(found.ok()) << found.message;
  EXPECT_NEAR(found.cost, em.cost, 1e-12);
  const double chosen = mm->node_from(found.grasps[1]);
  EXPECT_GE(chosen, 15 * kDeg - 1e-12);
  EXPECT_LE(chosen, 25 * kDeg + 1e-12);
  EXPECT_DOUBLE_EQ(chosen, mm->node_to(found.grasps[0]));
}

TEST(MovableSwitch, PlanPutsTheChosenAngleInTheEventAndVerifies) {
  (void)seed_ompl(1);
  Json j = baton_json();
  j["phases"][1]["from_deg"] = {25, 35};
  const Task task = io::parse_task(j);
  const PlanTaskResult r = plan_task(task, j);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_FALSE(r.plan.events.empty());
  EXPECT_GE(r.plan.events[0].phi_deg, 25.0 - 1e-9);
  EXPECT_LE(r.plan.events[0].phi_deg, 35.0 + 1e-9);
  const VerifyReport rep = verify_plan(io::plan_from_json(io::plan_to_json(r.plan)));
  EXPECT_TRUE(rep.ok()) << format_report(rep);
}

// The baton without its 80 deg switch: no grasp holds through 30-145 deg, so the task's switches
// admit no sequence; one regrasp inserted inside that phase makes it plan.
TEST(InsertedRegrasps, PlanWhereTheGivenSwitchesCannotAndVerify) {
  (void)seed_ompl(1);
  Json j = baton_json();
  j["phases"] = Json::array({j["phases"][0], j["phases"][1], j["phases"][3]});  // 0, 30, 145 deg
  j["planner"]["require_improvement"] = false;
  Json none = j;
  none["planner"]["max_extra_regrasps"] = 0;
  const PlanTaskResult without = plan_task(io::parse_task(none), none);
  ASSERT_FALSE(without.ok);
  EXPECT_NE(without.error.find("infeasible"), std::string::npos) << without.error;
  EXPECT_NE(without.error.find("max_extra_regrasps"), std::string::npos) << without.error;  // what would widen it
  const PlanTaskResult with = plan_task(io::parse_task(j), j);
  ASSERT_TRUE(with.ok) << with.error;
  int inserted = 0;
  for (const PlanEvent& e : with.plan.events) inserted += e.inserted ? 1 : 0;
  EXPECT_GE(inserted, 1);
  EXPECT_LE(inserted, 2);
  ASSERT_TRUE(with.plan.summary.planner.has_value());
  EXPECT_EQ(with.plan.summary.planner->value("inserted_regrasps", -1), inserted);
  const VerifyReport rep = verify_plan(io::plan_from_json(io::plan_to_json(with.plan)));
  EXPECT_TRUE(rep.ok()) << format_report(rep);
}

TEST(Budgets, PlacementBudgetIsReportedNotInfeasible) {
  const Task task = io::parse_task(small_json());
  SequenceOptions opt = small_options();
  opt.max_placements = 5;
  auto model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  SearchSettings s;
  s.informed = true;
  const SequenceResult r = plan_sequence(model, s);
  EXPECT_EQ(r.status, SequenceStatus::BudgetExhausted);
  EXPECT_NE(r.message.find("budget"), std::string::npos) << r.message;
  const SequenceResult e = enumerate_sequences(model);
  EXPECT_EQ(e.status, SequenceStatus::BudgetExhausted);
}

TEST(Budgets, WallClockLimitIsAnErrorNotAnotherPlan) {
  (void)seed_ompl(1);
  Json j = baton_json();
  j["planner"]["time_limit"] = 1e-9;
  const PlanTaskResult r = plan_task(io::parse_task(j), j);
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("time_limit"), std::string::npos) << r.error;
  EXPECT_TRUE(r.plan.samples.empty());
}

// With "auto" elbows the limit's error names the assignment it stopped, the first one too.
TEST(Budgets, WallClockLimitNamesTheElbowAssignment) {
  Json j = small_json();
  for (Json& f : j["hand"]["fingers"]) f["elbow"] = "auto";
  j["planner"]["time_limit"] = 1e-9;
  const PlanTaskResult r = plan_task(io::parse_task(j), j);
  ASSERT_FALSE(r.ok);
  EXPECT_NE(r.error.find("time_limit"), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("(elbow assignment 1 of 8; "), std::string::npos) << r.error;
  EXPECT_NE(r.error.find("naming it, +1 or -1, halves them)"), std::string::npos) << r.error;
}

// What a lattice search found: its result, the grasps its analysis listed per phase and the
// rejection counts per phase.
struct SearchRun {
  SequenceResult result;
  std::vector<std::vector<std::string>> listed;
  std::vector<std::string> rejections;
  bool exhausted = false;
  int shared_hits = 0;
};

SearchRun run_search(const std::shared_ptr<SequenceModel>& model, unsigned seed) {
  SearchSettings s;
  s.informed = true;
  (void)seed_ompl(seed);
  SearchRun r;
  r.result = plan_sequence(model, s);
  r.exhausted = model->budget_exhausted();
  r.shared_hits = model->shared_hits();
  for (int p = 0; p < model->phase_count(); ++p) {
    r.listed.emplace_back();
    for (const GraspNode& n : model->continuable_nodes(p)) {
      std::ostringstream key;
      key.precision(17);
      key << n.phase << ' ' << n.sw_in << ' ' << n.sw_out << ' ' << n.released;
      for (int i = 0; i < n.count; ++i) key << ' ' << n.finger[i] << ' ' << n.point[i].transpose();
      r.listed.back().push_back(key.str());
    }
    r.rejections.push_back(model->rejection_summary(p, 100));
  }
  return r;
}

// The lattice's placements are made ahead on several threads (SequenceOptions::threads) and
// committed when the search asks for them: the search's result, its statistics, the grasps the
// analysis lists and the rejection counts are those of placing one by one, for any number of
// threads, and with a placement budget that ends the analysis half-way too.
TEST(Budgets, PlacementThreadsDoNotChangeTheResult) {
  const Task task = io::parse_task(small_json());
  const auto run = [&](int threads, int budget = 400000) {
    SequenceOptions opt = small_options();
    opt.place_ahead = threads > 0;
    opt.threads = threads;
    opt.max_placements = budget;
    return run_search(std::make_shared<SequenceModel>(task, opt, place_at_cell_centres), 5);
  };
  const SearchRun one = run(0);  // one by one
  ASSERT_EQ(one.result.status, SequenceStatus::Solved) << one.result.message;
  EXPECT_GT(one.result.placements, 100);
  const SearchRun cut = run(0, one.result.placements / 2);
  EXPECT_TRUE(cut.exhausted) << cut.result.message;
  for (const int threads : {1, 2, 3, 8}) {
    const SearchRun c = run(threads, one.result.placements / 2);
    EXPECT_EQ(c.result.status, cut.result.status) << threads << " threads";
    EXPECT_TRUE(c.exhausted) << threads << " threads";
    EXPECT_EQ(c.result.cost, cut.result.cost) << threads << " threads";
    EXPECT_EQ(c.listed, cut.listed) << threads << " threads";
    EXPECT_EQ(c.result.placements, cut.result.placements) << threads << " threads";
    EXPECT_EQ(c.result.message, cut.result.message) << threads << " threads";
    EXPECT_EQ(c.rejections, cut.rejections) << threads << " threads";
    const SearchRun r = run(threads);
    EXPECT_EQ(r.result.status, one.result.status) << threads << " threads";
    EXPECT_EQ(r.result.cost, one.result.cost) << threads << " threads";
    EXPECT_EQ(r.result.placements, one.result.placements) << threads << " threads";
    EXPECT_EQ(r.result.checks, one.result.checks) << threads << " threads";
    EXPECT_EQ(r.listed, one.listed) << threads << " threads";
    EXPECT_EQ(r.rejections, one.rejections) << threads << " threads";
    ASSERT_EQ(r.result.grasps.size(), one.result.grasps.size());
    for (std::size_t i = 0; i < r.result.grasps.size(); ++i) EXPECT_TRUE(r.result.grasps[i].same_as(one.result.grasps[i]));
  }
}

// The search of `task` on the lattice (small_options(), seed 5) without and with the look-ahead.
std::array<SearchRun, 2> runs_without_and_with_look_ahead(const Task& task) {
  std::array<SearchRun, 2> runs;
  for (const bool look : {false, true}) {
    SequenceOptions opt = small_options();
    opt.look_ahead = look;
    runs[look] = run_search(std::make_shared<SequenceModel>(task, opt, place_at_cell_centres), 5);
  }
  return runs;
}

// The analysis's look-ahead (SequenceOptions::look_ahead) skips only grasps it would find no
// successor candidate for: with and without it the analysis lists the same grasps and the search
// ends with the same result, with fewer placements; an infeasible task is reported at the same
// phase (the rejection counts may differ: the look-ahead asks the prefilter about more cells).
// Checked on the grasp-3 task and, with the friction lowered until phase 1 has no grasp, on it
// and on the grasp-2 task.
TEST(LookAhead, SameAnalysisWithFewerPlacements) {
  const auto phase_part = [](const std::string& m) { return m.substr(0, m.find(';')); };
  int fewer = 0, infeasible = 0;
  for (const auto& [g3, mu] : std::vector<std::pair<bool, double>>{{true, 1.5}, {true, 0.05}, {false, 0.3}}) {
    Json j = g3 ? grasp3_json() : small_json();
    j["object"]["friction"] = mu;
    const Task task = io::parse_task(j);
    const std::array<SearchRun, 2> runs = runs_without_and_with_look_ahead(task);
    const SearchRun &off = runs[0], &on = runs[1];
    const std::string which = (g3 ? "grasp 3, mu " : "grasp 2, mu ") + std::to_string(mu);
    EXPECT_EQ(on.result.status, off.result.status) << which;
    EXPECT_EQ(phase_part(on.result.message), phase_part(off.result.message)) << which;
    EXPECT_EQ(on.result.cost, off.result.cost) << which;
    EXPECT_EQ(on.listed, off.listed) << which;
    EXPECT_LE(on.result.placements, off.result.placements) << which;
    fewer += on.result.placements < off.result.placements;
    infeasible += on.result.status == SequenceStatus::Infeasible &&
                  on.result.message.find("no valid grasp for phase 1") != std::string::npos;
  }
  EXPECT_GT(fewer, 0);
  EXPECT_EQ(infeasible, 2);
}

// The look-ahead skips a grasp with no successor candidate only once a valid grasp of its phase
// is known (SequenceModel::may_continue), so that the deepest phase the infeasibility message
// names is the same: here f3 reaches nothing, so no grasp of phase 0 has a successor candidate,
// and skipping every one of them would report phase 0 instead of phase 1.
TEST(LookAhead, KeepsTheDeepestPhaseWhenNoGraspContinues) {
  Json j = small_json();
  j["hand"]["fingers"][2]["base"] = {10.0, 0.3};  // beyond reach of the baton
  const std::array<SearchRun, 2> runs = runs_without_and_with_look_ahead(io::parse_task(j));
  for (const SearchRun& r : runs) {
    EXPECT_EQ(r.result.status, SequenceStatus::Infeasible);
    EXPECT_NE(r.result.message.find("no valid grasp for phase 1"), std::string::npos) << r.result.message;
  }
  EXPECT_LT(runs[1].result.placements, runs[0].result.placements);
}

// Placements shared between models (SequenceModel::share, what plan_task's attempts on one
// lattice do): a task with a regrasp inserted inside a phase, searched after the task without
// it on the same store, finds exactly what it finds alone (result, listed grasps, rejection
// counts), with every placement either computed or taken from the store, and fewer computed.
// Without the insertion its other phases are the same, so the store holds most of them; later
// variants (another T on the same samples, another insertion, a moved switch, another elbow of
// one finger, as the "auto" elbows' assignments are) reuse what is theirs and nothing else. A
// store is refused by a model of another scene and by a model that is not on the lattice.
TEST(SharedPlacements, AnAttemptFindsWhatItFindsAloneWithFewerPlacements) {
  Json j = baton_json();
  j["phases"] = Json::array({j["phases"][0], j["phases"][1], j["phases"][3]});  // 0, 30, 145 deg
  const Task base = io::parse_task(j);
  Json split = j;
  Json mid = j["phases"][1];
  mid["from_deg"] = 87.5;
  split["phases"] = Json::array({j["phases"][0], j["phases"][1], mid, j["phases"][2]});
  const Task inserted = io::parse_task(split);
  Json reweighted = split;  // the same switches, the last phase's T changed: the same samples
  reweighted["phases"][3]["weights"] = Json::array({20, 20, 5});
  const Task inserted_reweighted = io::parse_task(reweighted);
  Json early = j;
  Json first = j["phases"][0];
  first["from_deg"] = 15;
  early["phases"] = Json::array({j["phases"][0], first, j["phases"][1], j["phases"][2]});
  const Task inserted_early = io::parse_task(early);
  Json moved = j;  // the first switch at 35 deg: the same grasps meet at other switch poses
  moved["phases"][1]["from_deg"] = 35;
  const Task switch_moved = io::parse_task(moved);
  Json flipped = split;  // another elbow of finger 1: its placements differ, the others' do not
  flipped["hand"]["fingers"][1]["elbow"] = -flipped["hand"]["fingers"][1]["elbow"].get<int>();
  const Task elbow_flipped = io::parse_task(flipped);
  SequenceOptions opt = sequence_options(base);
  opt.check_step = 15.0 * kDeg;
  const auto model = [&](const Task& t) { return std::make_shared<SequenceModel>(t, opt, place_at_cell_centres); };

  const std::shared_ptr<SharedPlacements> store = make_shared_placements();
  const auto shared_model = [&](const Task& t) {
    auto m = model(t);
    m->share(store);
    return m;
  };
  const SearchRun first_run = run_search(shared_model(base), 3);
  EXPECT_EQ(first_run.shared_hits, 0);  // an empty store
  EXPECT_EQ(run_search(model(inserted), 3).result.status, SequenceStatus::Solved);  // the insertion plans
  const std::vector<std::pair<const Task*, std::string>> variants{
      {&inserted, "inserted at 87.5 deg"},
      {&inserted_reweighted, "inserted at 87.5 deg, last T changed"},
      {&inserted_early, "inserted at 15 deg"},
      {&switch_moved, "first switch at 35 deg"},
      {&elbow_flipped, "inserted at 87.5 deg, finger 1's elbow flipped"}};
  for (const auto& [t, which] : variants) {
    const SearchRun alone = run_search(model(*t), 3);
    const SearchRun with = run_search(shared_model(*t), 3);
    EXPECT_EQ(with.result.status, alone.result.status) << which;
    EXPECT_EQ(with.result.message, alone.result.message) << which;
    EXPECT_EQ(with.result.cost, alone.result.cost) << which;
    EXPECT_EQ(with.listed, alone.listed) << which;
    EXPECT_EQ(with.rejections, alone.rejections) << which;
    ASSERT_EQ(with.result.grasps.size(), alone.result.grasps.size()) << which;
    for (std::size_t i = 0; i < with.result.grasps.size(); ++i)
      EXPECT_TRUE(with.result.grasps[i].same_as(alone.result.grasps[i])) << which << ", phase " << i;
    EXPECT_EQ(with.result.placements + with.shared_hits, alone.result.placements) << which;
    EXPECT_GT(with.shared_hits, 0) << which;
    EXPECT_LT(with.result.placements, alone.result.placements) << which;
    EXPECT_LE(with.result.checks, alone.result.checks) << which;
  }

  // The clock stops an analysis whose placements are all in the store: the same task again,
  // with a deadline already past, is cut short at once instead of running on stored placements.
  const auto again = shared_model(inserted);
  again->set_deadline(std::chrono::steady_clock::now() - std::chrono::seconds(1));
  again->analyse();
  EXPECT_TRUE(again->time_capped());
  EXPECT_FALSE(again->analysed());
  EXPECT_EQ(again->shared_hits(), 0);

  Json other = j;
  other["object"]["friction"] = 1.0;
  EXPECT_THROW(shared_model(io::parse_task(other)), std::logic_error);
  auto optimiser = std::make_shared<SequenceModel>(base, opt, PlaceContacts());
  EXPECT_THROW(optimiser->share(store), std::logic_error);
}

// A caller's deadline (SearchSettings::deadline, what plan_task passes so that planner.time_limit
// covers its whole call) replaces now + time_limit: one already past stops the search with
// TimeLimit whatever time_limit says, and a distant one lets it finish with the same result as
// an ordinary search although time_limit alone would have stopped it at once.
TEST(Budgets, CallerDeadlineReplacesTheSearchesOwnLimit) {
  const Task task = io::parse_task(small_json());
  SearchSettings past;
  past.informed = true;
  past.time_limit = 1e6;
  past.deadline = std::chrono::steady_clock::now() - std::chrono::seconds(1);
  auto model = std::make_shared<SequenceModel>(task, small_options(), place_at_cell_centres);
  const SequenceResult stopped = plan_sequence(model, past);
  EXPECT_EQ(stopped.status, SequenceStatus::TimeLimit) << stopped.message;
  EXPECT_NE(stopped.message.find("planner.time_limit = 1e+06 s"), std::string::npos) << stopped.message;

  SearchSettings distant;
  distant.informed = true;
  distant.time_limit = 1e-9;
  distant.deadline = std::chrono::steady_clock::now() + std::chrono::hours(1);
  SearchSettings normal;
  normal.informed = true;
  (void)seed_ompl(3);
  const SequenceResult finished =
      plan_sequence(std::make_shared<SequenceModel>(task, small_options(), place_at_cell_centres), distant);
  (void)seed_ompl(3);
  const SequenceResult reference =
      plan_sequence(std::make_shared<SequenceModel>(task, small_options(), place_at_cell_centres), normal);
  ASSERT_EQ(reference.status, SequenceStatus::Solved) << reference.message;
  EXPECT_EQ(finished.status, SequenceStatus::Solved) << finished.message;
  EXPECT_EQ(finished.cost, reference.cost);
  ASSERT_EQ(finished.grasps.size(), reference.grasps.size());
  for (std::size_t i = 0; i < finished.grasps.size(); ++i) EXPECT_TRUE(finished.grasps[i].same_as(reference.grasps[i]));
}

// The wall-clock limit covers the continuation analysis too: when the clock passes it in the
// middle of the analysis (the placer stalls past it at its 600th placement), the analysis stops
// with TimeLimit, its later placements refused uncached, and the same model, asked again without
// the stall, gives exactly the result of a fresh model: the capped call left no answer behind
// that the clock had cut short.
TEST(Budgets, WallClockLimitStopsTheAnalysisAndLeavesNoTrace) {
  const Task task = io::parse_task(small_json());
  // The stall comes after 600 of the 1,984 placements the analysis makes (about 10 ms of them
  // in a Release build), where a negative answer cut short and kept would drop grasps from the
  // lists (it drops one of phase 0's ten).
  constexpr double kLimit = 0.1;
  constexpr int kStall = 600;
  int calls = 0;
  bool stall = true;
  const PlaceContacts stalling = [&](const OptimizeRequest& q) {
    if (stall && ++calls == kStall)
      std::this_thread::sleep_for(std::chrono::duration<double>(1.5 * kLimit * kWallClockScale));
    return place_at_cell_centres(q);
  };
  const PlaceContacts plain = [](const OptimizeRequest& q) { return place_at_cell_centres(q); };
  SearchSettings capped;
  capped.informed = true;
  capped.time_limit = kLimit;
  auto model = std::make_shared<SequenceModel>(task, small_options(), stalling);
  const SequenceResult r = plan_sequence(model, capped);
  EXPECT_EQ(r.status, SequenceStatus::TimeLimit);
  EXPECT_TRUE(r.time_capped);
  EXPECT_NE(r.message.find("continuation analysis"), std::string::npos) << r.message;
  EXPECT_FALSE(model->analysed());
  EXPECT_EQ(r.placements, kStall);
  stall = false;
  SearchSettings normal;
  normal.informed = true;
  (void)seed_ompl(3);
  const SequenceResult again = plan_sequence(model, normal);
  (void)seed_ompl(3);
  auto reference_model = std::make_shared<SequenceModel>(task, small_options(), plain);
  const SequenceResult reference = plan_sequence(reference_model, normal);
  ASSERT_EQ(reference.status, SequenceStatus::Solved) << reference.message;
  // The analyses agree grasp for grasp: the lists the sampler draws from.
  ASSERT_TRUE(model->analysed());
  EXPECT_EQ(again.placements, reference.placements) << "a placement refused by the clock was kept";
  for (int p = 0; p < model->phase_count(); ++p)
    EXPECT_EQ(model->continuable_nodes(p).size(), reference_model->continuable_nodes(p).size()) << "phase " << p;
  EXPECT_GT(reference.placements, r.placements) << "the stall came after the analysis had ended";
  EXPECT_EQ(again.status, reference.status);
  EXPECT_FALSE(model->time_capped());
  EXPECT_DOUBLE_EQ(again.cost, reference.cost);
  ASSERT_EQ(again.grasps.size(), reference.grasps.size());
  for (std::size_t i = 0; i < again.grasps.size(); ++i)
    for (int k = 0; k < again.grasps[i].count; ++k) {
      EXPECT_EQ(again.grasps[i].finger[k], reference.grasps[i].finger[k]);
      EXPECT_LT((again.grasps[i].point[k] - reference.grasps[i].point[k]).norm(), 1e-12);
    }
}

// Four fingers holding two at a time: a finger the sequence never uses, or two free fingers in
// transit at once, must clear the rest. Before the transits cleared each other and an unused
// finger parked out of the way, this task gave a plan that the verifier refused (finger f3 link
// 2 vs finger f4 link 2 at -0.046 m).
// A finger that is never used and can neither wait nor move (its base lies inside the object at
// some instant, so every configuration collides then) blames a switch, so that the search goes on
// with another sequence, instead of ending the planning: the switch into the phase that holds
// when no folded pose is clear any more, never later than the phase in which the base is covered.
TEST(FreeFingers, TrappedUnusedFingerBlamesASwitch) {
  (void)seed_ompl(1);
  const Json small = small_json();
  const PlanTaskResult planned = plan_task(io::parse_task(small), small);
  ASSERT_TRUE(planned.ok) << planned.error;
  ASSERT_EQ(planned.phases.size(), 3u);
  const Task three = io::parse_task(small);
  const RotationProfile profile(three.motion);
  // Bases on the baton's (1.2 x 0.3, centred at (0, 1.5)) path: at its centre (inside from the
  // start), and 0.55 m from it at 58 deg (inside from a rotation of 58 - asin(0.15 / 0.55) =
  // 42.2 deg, in the last phase, which starts at 40 deg).
  const double cover = (58.0 - std::asin(0.15 / 0.55) / kDeg) * kDeg;
  struct Case {
    double x, y;
    int latest;  // the latest phase that may be blamed
  };
  int expected_latest_2 = 0;
  for (std::size_t k = 1; k < planned.phases.size(); ++k)
    if (profile.time_at(cover) >= profile.time_at(planned.phases[k].from)) expected_latest_2 = static_cast<int>(k);
  ASSERT_EQ(expected_latest_2, 2);
  for (const Case& c : {Case{0.0, 1.5, 1}, Case{0.55 * std::cos(58.0 * kDeg), 1.5 + 0.55 * std::sin(58.0 * kDeg), 2}}) {
    Json j = small;
    Json f4 = j["hand"]["fingers"][1];
    f4["name"] = "f4";
    f4["base"] = {c.x, c.y};
    j["hand"]["fingers"].push_back(f4);
    const Task four = io::parse_task(j);
    const TransitPlan tp = plan_transits(four, planned.phases, sequence_options(four).feasibility.min_clearance);
    ASSERT_FALSE(tp.ok);
    EXPECT_NE(tp.error.find("\"f4\" is never used"), std::string::npos) << tp.error;
    EXPECT_GE(tp.blame_phase, 1) << tp.error;
    EXPECT_LE(tp.blame_phase, c.latest) << tp.error;
  }
}

TEST(FreeFingers, FourFingerBatonPlansAndVerifies) {
  (void)seed_ompl(1);
  Json j = baton_json();
  j.erase("description");
  // Default servos and squeeze; the baton's friction margin (its geometry holds no third-phase
  // grasp at the default 0.25, tests/data/tasks/baton_stiff_servos.json).
  j["planner"] = Json{{"seed", 1}, {"friction_margin", 0.2}};
  Json f4 = j["hand"]["fingers"][0];
  f4["name"] = "f4";
  f4["base"] = {0.5, -0.3};
  j["hand"]["fingers"].push_back(f4);
  const PlanTaskResult r = plan_task(io::parse_task(j), j);
  ASSERT_TRUE(r.ok) << r.error;
  const VerifyReport rep = verify_plan(io::plan_from_json(io::plan_to_json(r.plan)));
  EXPECT_TRUE(rep.ok()) << format_report(rep);
  for (const CheckResult& c : rep.checks)
    if (c.name == "collision") EXPECT_GT(c.evaluated, 0);
}

// Grasp size 3: the search equals exhaustive enumeration on a small lattice with four fingers.
TEST(GraspSizeThree, SearchEqualsEnumeration) {
  (void)seed_ompl(7);
  const Task task = io::parse_task(grasp3_json());
  SequenceOptions opt = small_options();
  opt.face_windows = 2;
  auto model = std::make_shared<SequenceModel>(task, opt, place_at_cell_centres);
  const SequenceResult all = enumerate_sequences(model);
  SearchSettings s;
  s.informed = true;
  const SequenceResult found = plan_sequence(model, s);
  ASSERT_TRUE(all.ok()) << all.message;
  ASSERT_TRUE(found.ok()) << found.message;
  EXPECT_NEAR(found.cost, all.cost, 1e-12);
  for (const GraspNode& g : found.grasps) EXPECT_EQ(g.count, 3);
}

}  // namespace
}  // namespace regrasp::planner
