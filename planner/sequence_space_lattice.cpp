// The lattice of contact cells and the placement of contacts (planner/sequence_space.hpp,
// "Candidates"): cell c is part c % face_windows of face c / face_windows, a candidate encodes
// cells (base cell_count(), the lowest finger the lowest digit) and then the exit switch choice;
// the exact prefilter of cells a finger can hold alone and pairs whose links clear; the cached
// placement of a grasp by the contact placer (planner/contact_optimizer.hpp), feasible at every
// sample of its phase; and the lattice placer itself, which puts each free contact at its cell's
// centre and tests planar force closure first by Nguyen's friction-cone condition.
#include "planner/sequence_space.hpp"
#include "planner/sequence_space_internal.hpp"
#include "planner/worker_pool_internal.hpp"

#include "core/collision.hpp"
#include "core/dynamics.hpp"
#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <thread>
#include <unordered_set>

namespace regrasp::planner {

using sequence_internal::KeyBytes;
using sequence_internal::append_bits;
using sequence_internal::append_contacts;
using sequence_internal::append_int;

namespace {

// The centre of part [window_lo, window_hi] of a planar face.
Vec3 window_centre(const PlanarShape& shape, const std::string& face, double window_lo, double window_hi) {
  const PlanarFace& f = shape.face(face);
  const Vec2 p = shape.eval(f.s_lo + 0.5 * (window_lo + window_hi) * (f.s_hi - f.s_lo)).p;
  return Vec3(p.x(), p.y(), 0.0);
}

}  // namespace

void SequenceModel::build_cell_points() {
  cell_points_.clear();
  shape_.reset();
  if (task_.scene.dimension != 2) return;
  shape_ = std::make_shared<const PlanarShape>(task_.scene.object.shape);
  const PlanarShape& shape = *shape_;
  const int w = options_.face_windows;
  for (int cell = 0; cell < cell_count(); ++cell)
    cell_points_.push_back(window_centre(shape, face_names_[static_cast<std::size_t>(cell / w)],
                                         static_cast<double>(cell % w) / w, static_cast<double>(cell % w + 1) / w));
}

bool SequenceModel::cell_ok(int phase, int sw_in, int sw_out, int finger, int cell) {
  const std::array<int, 5> key{phase, sw_in, sw_out, finger, cell};
  auto it = cell_cache_.find(key);
  if (it != cell_cache_.end()) return it->second;
  const Finger& f = task_.scene.fingers[static_cast<std::size_t>(finger)];
  const auto record = [&](const std::string& cause) {
    if (!cause.empty()) reject(phase, cause, "finger \"" + f.name + "\" at cell " + std::to_string(cell) + ": " + cause);
    return cell_cache_.emplace(key, cause.empty()).first->second;
  };
  KeyBytes shared_key;
  if (shared_) {
    append_int(shared_key, -1);
    append_int(shared_key, finger);
    append_int(shared_key, elbow_of(finger));
    append_int(shared_key, cell);
    shared_key.put(samples_signature(phase, sw_in, sw_out));
    if (const std::string* known = shared_->prefilter.find(shared_key.view())) return record(*known);
  }
  // What check_grasp asks of this one contact alone, at every sample: reachable on the finger's
  // branch, within its joint limits, its links clear of the object.
  const Vec3 p = cell_point(cell);
  CollisionOptions alone;
  alone.finger_finger = false;
  alone.planar_shape = shape_.get();
  bool ok = true;
  std::string cause;
  for (const Pose& pose : samples(phase, sw_in, sw_out).poses) {
    FingerState st;
    st.finger = finger;
    st.in_contact = true;
    if (inverse_kinematics(f, 2, pose.position + contact_offset(task_.scene, pose, p), st.q) != IkStatus::Ok) {
      ok = false;
      cause = "contact point unreachable by its finger";
      break;
    }
    if (!within_joint_limits(f, st.q)) {
      ok = false;
      cause = "joint limit violated";
      break;
    }
    if (options_.feasibility.check_collisions &&
        !(clearance(task_.scene, pose, {st}, alone).clearance >= options_.feasibility.min_clearance)) {
      ok = false;
      cause = "links collide";
      break;
    }
  }
  if (ok) cause.clear();
  if (shared_) shared_->prefilter.try_emplace(shared_key.view(), cause);
  return record(cause);
}

bool SequenceModel::pair_ok(int phase, int sw_in, int sw_out, int fa, int ca, int fb, int cb) {
  if (!options_.feasibility.check_collisions) return true;
  const std::array<int, 7> key = prefilter_pair_key(phase, sw_in, sw_out, fa, ca, fb, cb);
  fa = key[3], ca = key[4], fb = key[5], cb = key[6];
  auto it = pair_cache_.find(key);
  if (it != pair_cache_.end()) return it->second;
  const auto record = [&](bool ok) {
    if (!ok) reject(phase, "links collide", "two fingers' links collide");
    return pair_cache_.emplace(key, ok).first->second;
  };
  KeyBytes shared_key;
  if (shared_) {
    for (const int v : {-2, fa, elbow_of(fa), ca, fb, elbow_of(fb), cb}) append_int(shared_key, v);
    shared_key.put(samples_signature(phase, sw_in, sw_out));
    if (const std::string* known = shared_->prefilter.find(shared_key.view())) return record(known->empty());
  }
  // The two fingers' links clear each other at every sample (both reachable: cell_ok).
  CollisionOptions pair_only;
  pair_only.with_object = false;
  pair_only.planar_shape = shape_.get();
  const Vec3 pa = cell_point(ca), pb = cell_point(cb);
  bool ok = true;
  for (const Pose& pose : samples(phase, sw_in, sw_out).poses) {
    FingerState a, b;
    a.finger = fa;
    b.finger = fb;
    if (inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(fa)], 2,
                           pose.position + contact_offset(task_.scene, pose, pa), a.q) != IkStatus::Ok ||
        inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(fb)], 2,
                           pose.position + contact_offset(task_.scene, pose, pb), b.q) != IkStatus::Ok ||
        !(clearance(task_.scene, pose, {a, b}, pair_only).clearance >= options_.feasibility.min_clearance)) {
      ok = false;
      break;
    }
  }
  if (shared_) shared_->prefilter.try_emplace(shared_key.view(), ok ? std::string() : std::string("links collide"));
  return record(ok);
}

bool SequenceModel::kept_ok(const GraspNode& from, int release, int phase, int choice) {
  for (int i = 0; i < from.count; ++i) {
    if (from.finger[i] == release || from.cell[i] < 0) continue;
    if (!cell_ok(phase, from.sw_out, choice, from.finger[i], from.cell[i])) return false;
    for (int j = 0; j < i; ++j)
      if (from.finger[j] != release && from.cell[j] >= 0 &&
          !pair_ok(phase, from.sw_out, choice, from.finger[j], from.cell[j], from.finger[i], from.cell[i]))
        return false;
  }
  return true;
}

bool SequenceModel::may_continue(GraspNode b) {
  // Only where a valid grasp of its phase is already known: skipping one then cannot change
  // deepest_phase(), which the infeasibility message reports.
  if (!lattice_ || !options_.look_ahead || b.phase + 1 >= phase_count() || deepest_ < b.phase) return true;
  for (int k = 0; k < b.count; ++k)
    if (b.cell[static_cast<std::size_t>(k)] < 0) return true;
  b.sort();
  KeyBytes key;
  for (const int v : {b.phase, b.sw_out, b.count}) append_int(key, v);
  for (int k = 0; k < b.count; ++k) {
    append_int(key, b.finger[static_cast<std::size_t>(k)]);
    append_int(key, b.cell[static_cast<std::size_t>(k)]);
  }
  if (const bool* known = continue_cache_.find(key.view())) return *known;
  bool any = false;
  for (int i = 0; i < b.count && !any; ++i)
    for (int g = 0; g < finger_count() && !any; ++g)
      any = !b.holds(g) && !successor_candidates(b, b.finger[static_cast<std::size_t>(i)], g).empty();
  return *continue_cache_.try_emplace(key.view(), any).first;
}

bool SequenceModel::successor_may_continue(const GraspNode& from, int release, int regrasp, int candidate) {
  if (candidate < 0) return true;
  GraspNode b;
  b.phase = from.phase + 1;
  b.sw_out = candidate / cell_count();
  for (int i = 0; i < from.count; ++i)
    if (from.finger[static_cast<std::size_t>(i)] != release) {
      b.finger[static_cast<std::size_t>(b.count)] = from.finger[static_cast<std::size_t>(i)];
      b.cell[static_cast<std::size_t>(b.count++)] = from.cell[static_cast<std::size_t>(i)];
    }
  b.finger[static_cast<std::size_t>(b.count)] = regrasp;
  b.cell[static_cast<std::size_t>(b.count++)] = candidate % cell_count();
  return may_continue(b);
}

bool SequenceModel::initial_may_continue(const std::vector<int>& fingers, int candidate) {
  std::vector<int> f, cells;
  GraspNode b;
  b.phase = 0;
  if (candidate < 0 || !initial_placement(fingers, candidate, f, cells, b.sw_out)) return true;
  for (std::size_t k = 0; k < f.size(); ++k) {
    b.finger[k] = f[k];
    b.cell[k] = cells[k];
  }
  b.count = static_cast<int>(f.size());
  return may_continue(b);
}

int SequenceModel::initial_candidate_count() const {
  int n = 1;
  for (int i = 0; i < grasp_size(); ++i) n *= cell_count();
  return n * exit_choices(0);
}

std::vector<int> SequenceModel::initial_candidates(const std::vector<int>& fingers_in) {
  std::vector<int> fingers = fingers_in;
  std::sort(fingers.begin(), fingers.end());
  const int cells = cell_count();
  int per_choice = 1;
  for (std::size_t i = 0; i < fingers.size(); ++i) per_choice *= cells;
  std::vector<int> out;
  if (!lattice_) {
    for (int c = 0; c < initial_candidate_count(); ++c) out.push_back(c);
    return out;
  }
  const int k = static_cast<int>(fingers.size());
  for (int choice = 0; choice < exit_choices(0); ++choice) {
    // Cells each finger can hold alone, then every combination whose pairs clear.
    std::vector<std::vector<int>> ok_cells(static_cast<std::size_t>(k));
    bool any = true;
    for (int i = 0; i < k && any; ++i) {
      for (int c = 0; c < cells; ++c)
        if (cell_ok(0, 0, choice, fingers[static_cast<std::size_t>(i)], c)) ok_cells[static_cast<std::size_t>(i)].push_back(c);
      any = !ok_cells[static_cast<std::size_t>(i)].empty();
    }
    if (!any) continue;
    std::vector<int> pick(static_cast<std::size_t>(k));
    std::function<void(int)> rec = [&](int i) {
      if (i == k) {
        int code = 0, base = 1;
        for (int j = 0; j < k; ++j) {
          code += pick[static_cast<std::size_t>(j)] * base;
          base *= cells;
        }
        out.push_back(code + per_choice * choice);
        return;
      }
      for (int c : ok_cells[static_cast<std::size_t>(i)]) {
        bool clear = true;
        for (int j = 0; j < i && clear; ++j)
          clear = pair_ok(0, 0, choice, fingers[static_cast<std::size_t>(j)], pick[static_cast<std::size_t>(j)],
                          fingers[static_cast<std::size_t>(i)], c);
        if (!clear) continue;
        pick[static_cast<std::size_t>(i)] = c;
        rec(i + 1);
      }
    };
    rec(0);
  }
  std::sort(out.begin(), out.end());
  return out;
}

const std::vector<int>& SequenceModel::successor_candidates(const GraspNode& from, int release, int regrasp) {
  static const std::vector<int> none;
  const int phase = from.phase + 1;
  if (from.phase < 0 || phase >= phase_count()) return none;
  // Cached by what the list depends on: the phase, its entry choice, the regrasping finger and
  // the kept fingers' cells.
  KeyBytes key;
  for (const int v : {phase, from.sw_out, regrasp}) append_int(key, v);
  for (int i = 0; i < from.count; ++i)
    if (from.finger[i] != release) {
      append_int(key, from.finger[i]);
      append_int(key, from.cell[i]);
    }
  if (const std::vector<int>* known = candidates_cache_.find(key.view())) return *known;
  std::vector<int> out;
  const int cells = cell_count();
  for (int choice = 0; choice < exit_choices(phase); ++choice) {
    // The kept contacts must hold through the new phase too: a kept cell its finger cannot hold
    // alone there, or a kept pair whose links collide there, fails every candidate of this
    // choice for the same reason (check_grasp checks each kept contact as it checks the new one).
    if (lattice_ && !kept_ok(from, release, phase, choice)) continue;
    for (int c = 0; c < cells; ++c) {
      if (lattice_) {
        if (!cell_ok(phase, from.sw_out, choice, regrasp, c)) continue;
        bool clear = true;
        for (int i = 0; i < from.count && clear; ++i)
          if (from.finger[i] != release && from.cell[i] >= 0)
            clear = pair_ok(phase, from.sw_out, choice, from.finger[i], from.cell[i], regrasp, c);
        if (!clear) continue;
      }
      out.push_back(c + cells * choice);
    }
  }
  return *candidates_cache_.try_emplace(key.view(), std::move(out)).first;
}

bool SequenceModel::place(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                          const std::vector<int>& fixed_cells, const std::vector<int>& free,
                          const std::vector<int>& free_cells, GraspNode& out, const std::vector<Contact>& releasing) {
  Placement p;
  bool ok = false;
  if (prepare_placement(phase, sw_in, sw_out, fixed, fixed_cells, free, free_cells, releasing, p, out, ok, false))
    return ok;
  // Made ahead: committed now, where the one-by-one search would have made it.
  auto it = ahead_.find(p.key);
  if (it != ahead_.end()) {
    Placement q = std::move(it->second);
    ahead_.erase(it);
    return commit_placement(q, out);
  }
  build_request(p);
  compute_placement(p);
  return commit_placement(p, out);
}

bool SequenceModel::prepare_placement(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                                      const std::vector<int>& fixed_cells, const std::vector<int>& free,
                                      const std::vector<int>& free_cells, const std::vector<Contact>& releasing,
                                      Placement& p, GraspNode& out, bool& ok, bool ahead) {
  // On the lattice the releasing finger is left to switch_clear(), which applies the same
  // clearance rule at the switch: the placement, and its cache entry, is then shared by every
  // grasp the regrasp can come from.
  const std::vector<Contact> no_obstacles;
  const std::vector<Contact>& obstacles = lattice_ ? no_obstacles : releasing;
  KeyBytes key, rest;
  append_int(key, phase);
  append_int(key, sw_in);
  append_int(key, sw_out);
  append_contacts(rest, fixed);
  append_int(rest, -1);
  for (std::size_t i = 0; i < free.size(); ++i) {
    append_int(rest, free[i]);
    append_int(rest, free_cells[i]);
  }
  append_int(rest, -2);
  append_contacts(rest, obstacles);
  key.put(rest.view());
  if (const auto* known = placement_cache_.find(key.view())) {
    out = known->second;
    ok = known->first;
    return true;
  }
  // The clock first: a placement taken over from the store is not computed, but the search it
  // feeds goes on (its other checks are), so it stops at the deadline all the same.
  const bool late = deadline_ && std::chrono::steady_clock::now() > *deadline_;
  // Computed by another model of the store (share()): taken over as if computed here, when
  // place() asks (placing ahead only learns that it need not be computed).
  KeyBytes shared_key;
  if (shared_ && !late) {
    // The elbows of the grasp's fingers: the placement reads no other finger.
    shared_key.put(phase_signature(phase, sw_in, sw_out));
    shared_key.put(rest.view());
    for (const Contact& c : fixed) append_int(shared_key, elbow_of(c.finger));
    append_int(shared_key, -3);
    for (const int f : free) append_int(shared_key, elbow_of(f));
    if (const SharedPlacements::Entry* e = shared_->placements.find(shared_key.view())) {
      ok = e->ok;
      if (ahead) return true;
      out = e->node;
      if (out.phase >= 0) {
        out.phase = phase;
        out.sw_in = sw_in;
        out.sw_out = sw_out;
      }
      if (e->info && out.phase >= 0) {
        KeyBytes node;
        node_key(out, node);
        info_cache_.try_emplace(node.view(), *e->info);
      }
      if (!e->why.empty()) reject(phase, e->why, e->why);
      placement_cache_.try_emplace(key.view(), ok, out);
      ++shared_hits_;
      return true;
    }
  }
  if (late || placements_ >= options_.max_placements) {
    ok = false;
    if (ahead) return true;  // placing ahead leaves the refusal, and its flag, to place()
    (late ? time_capped_ : budget_exhausted_) = true;
    out = GraspNode();
    out.phase = -2;
    return true;  // not cached: the clock or the budget, not the grasp, failed
  }
  // On the lattice, the exact prefilter first (see successor_candidates()).
  bool pre = true;
  if (lattice_)
    for (std::size_t i = 0; i < free.size() && pre; ++i) {
      if (free_cells[i] < 0) continue;
      pre = cell_ok(phase, sw_in, sw_out, free[i], free_cells[i]);
      for (std::size_t k = 0; k < fixed.size() && pre; ++k)
        if (k < fixed_cells.size() && fixed_cells[k] >= 0)
          pre = pair_ok(phase, sw_in, sw_out, fixed[k].finger, fixed_cells[k], free[i], free_cells[i]);
      for (std::size_t j = 0; j < i && pre; ++j)
        if (free_cells[j] >= 0) pre = pair_ok(phase, sw_in, sw_out, free[j], free_cells[j], free[i], free_cells[i]);
    }
  if (!pre) {
    ok = false;
    if (ahead) return true;  // cached by place() itself, after its budget check
    out = GraspNode();
    out.phase = -2;
    placement_cache_.try_emplace(key.view(), false, out);
    return true;
  }
  p.key = key.str();
  if (shared_ && !late) p.shared_key = shared_key.str();
  p.clearance_known = lattice_ && options_.skip_known_clearance && clearance_known(phase, sw_in, sw_out, fixed,
                                                                                    fixed_cells, free_cells);
  p.phase = phase;
  p.sw_in = sw_in;
  p.sw_out = sw_out;
  p.fixed = fixed;
  p.fixed_cells = fixed_cells;
  p.free = free;
  p.free_cells = free_cells;
  p.samples = &samples(phase, sw_in, sw_out);
  p.releasing = releasing;
  return false;
}

bool SequenceModel::clearance_known(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                                    const std::vector<int>& fixed_cells, const std::vector<int>& free_cells) const {
  if (!options_.feasibility.check_collisions) return false;  // nothing to skip
  for (const int c : free_cells)
    if (c < 0) return false;  // a free contact anywhere on its face: not a cell centre
  // The kept contacts: at their cells' centres, each known to pass cell_ok and each pair pair_ok
  // in this phase (looked up only: nothing is computed or counted here). The free ones and their
  // pairs with the kept ones passed the prefilter just before.
  if (fixed_cells.size() != fixed.size()) return false;
  const auto known = [](const auto& cache, const auto& key) {
    const auto it = cache.find(key);
    return it != cache.end() && it->second;
  };
  for (std::size_t k = 0; k < fixed.size(); ++k) {
    const int ck = fixed_cells[k], fk = fixed[k].finger;
    if (ck < 0 || !(fixed[k].p_OC == cell_point(ck))) return false;
    if (!known(cell_cache_, std::array<int, 5>{phase, sw_in, sw_out, fk, ck})) return false;
    for (std::size_t l = 0; l < k; ++l)
      if (!known(pair_cache_, prefilter_pair_key(phase, sw_in, sw_out, fixed[l].finger, fixed_cells[l], fk, ck)))
        return false;
  }
  return true;
}

void SequenceModel::build_request(Placement& p) const {
  const PhaseSamples& ps = *p.samples;
  const int phase = p.phase;
  const std::vector<Contact>& fixed = p.fixed;
  const std::vector<int>& free = p.free;
  const std::vector<int>& free_cells = p.free_cells;
  const std::vector<Contact> no_obstacles;
  const std::vector<Contact>& obstacles = lattice_ ? no_obstacles : p.releasing;
  OptimizeRequest& req = p.request;
  req.scene = &task_.scene;
  req.pose = ps.poses[static_cast<std::size_t>(ps.i_start)];
  req.weights = task_.phases[static_cast<std::size_t>(phase)].weights;
  req.fixed = fixed;
  const int w = options_.face_windows;
  for (std::size_t i = 0; i < free.size(); ++i) {
    FreeContact fc;
    fc.finger = free[i];
    const int cell = free_cells[i];
    if (cell >= 0) {
      fc.faces.push_back(face_names_[static_cast<std::size_t>(cell / w)]);
      fc.window_lo = static_cast<double>(cell % w) / w;
      fc.window_hi = static_cast<double>(cell % w + 1) / w;
    }
    req.free.push_back(fc);
  }
  req.feasibility = options_.feasibility;
  req.feasibility.holding_margin = std::max(req.feasibility.holding_margin, options_.placement_holding_margin);
  // Every contact at a cell centre whose reach and clearance, alone and in pairs, the prefilter
  // has checked at these samples: the links' clearance of the whole grasp is the smallest of
  // those, so the placer's own check of it could only pass.
  if (p.clearance_known) req.feasibility.check_collisions = false;
  // The releasing finger still touches the object at the switch: the new contact must clear it.
  for (const Contact& c : obstacles) {
    FingerState st;
    st.finger = c.finger;
    st.in_contact = true;
    const Vec3 tip = req.pose.position + contact_offset(task_.scene, req.pose, c.p_OC);
    if (inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(c.finger)], task_.scene.dimension, tip,
                           st.q) == IkStatus::Ok)
      req.feasibility.obstacles.push_back(st);
  }
  for (std::size_t i = 0; i < ps.poses.size(); ++i)
    if (static_cast<int>(i) != ps.i_start) req.also_feasible_at.push_back(ps.poses[i]);
  req.starts = options_.optimizer_starts;
  // One free contact: a fine sampling of its cell; the initial pair: the optimiser's automatic
  // sampling (the product grid would be the square).
  if (free.size() == 1) req.samples_per_variable = options_.optimizer_samples;
}

void SequenceModel::compute_placement(Placement& p, GraspChecker* checker) const {
  p.result = place_(p.request);
  if (!p.result.ok()) return;
  GraspNode& node = p.node;
  node.phase = p.phase;
  node.sw_in = p.sw_in;
  node.sw_out = p.sw_out;
  node.count = static_cast<int>(p.result.contacts.size());
  for (int i = 0; i < node.count; ++i) {
    node.finger[i] = p.result.contacts[i].finger;
    node.point[i] = p.result.contacts[i].p_OC;
    node.cell[i] = -1;
    for (std::size_t k = 0; k < p.fixed.size(); ++k)  // kept contacts keep their cells
      if (p.fixed[k].finger == node.finger[i] && k < p.fixed_cells.size()) node.cell[i] = p.fixed_cells[k];
    for (std::size_t k = 0; k < p.free.size(); ++k)
      if (p.free[k] == node.finger[i]) node.cell[i] = p.free_cells[k];
  }
  node.sort();
  // The grasp's checks across its phase, unless known; with a checker of the caller's thread
  // when placed ahead (info() then finds them).
  if (!checker) return;
  KeyBytes key;
  node_key(node, key);
  if (!info_cache_.contains(key.view()) && ahead_info_.find(key.str()) == ahead_info_.end()) {
    p.checks = 0;
    p.info = evaluate_info(node, *p.samples, *checker, p.checks, lattice_);
  }
}

bool SequenceModel::commit_placement(Placement& p, GraspNode& out) {
  ++placements_;
  bool ok = p.result.ok();
  if (ok) {
    // The grasp's checks as computed ahead (by this placement or another that found the same
    // grasp), counted when they first enter the cache, as info() counts them.
    if (p.info || !ahead_info_.empty()) {
      KeyBytes key;
      node_key(p.node, key);
      if (!info_cache_.contains(key.view())) {
        if (p.info) {
          info_cache_.try_emplace(key.view(), *p.info);
          checks_ += p.checks;
        } else if (auto it = ahead_info_.find(key.str()); it != ahead_info_.end()) {
          info_cache_.try_emplace(key.view(), it->second.first);
          checks_ += it->second.second;
        }
      }
    }
    const NodeInfo& ni = info(p.node, lattice_);
    ok = ni.valid;
    if (!ok) reject(p.phase, ni.why, ni.why);
    if (shared_ && !p.shared_key.empty())
      shared_->placements.try_emplace(p.shared_key, SharedPlacements::Entry{ok, p.node, ok ? std::string() : ni.why, ni});
  } else {
    reject(p.phase, p.result.message, p.result.message);
    if (shared_ && !p.shared_key.empty())
      shared_->placements.try_emplace(p.shared_key, SharedPlacements::Entry{false, p.node, p.result.message, std::nullopt});
  }
  placement_cache_.try_emplace(p.key, ok, p.node);
  out = p.node;
  return ok;
}

bool SequenceModel::queue_ahead(std::vector<Placement>& batch, std::unordered_set<std::string>& keys, int phase,
                                int sw_in, int sw_out, const std::vector<Contact>& fixed,
                                const std::vector<int>& fixed_cells, const std::vector<int>& free,
                                const std::vector<int>& free_cells, const std::vector<Contact>& releasing) {
  // The placements kept and queued never outnumber what the budget has left.
  if (placements_ + static_cast<int>(ahead_.size() + batch.size()) >= options_.max_placements) return false;
  Placement p;
  GraspNode settled;
  bool ok = false;
  if (!prepare_placement(phase, sw_in, sw_out, fixed, fixed_cells, free, free_cells, releasing, p, settled, ok, true) &&
      ahead_.count(p.key) == 0 && keys.insert(p.key).second)
    batch.push_back(std::move(p));
  return true;
}

void SequenceModel::place_successors_ahead(const GraspNode& from) {
  if (!lattice_ || !options_.place_ahead || !analysing_ || from.phase < 0 || from.phase + 1 >= phase_count()) return;
  // The placements successor() will ask for, in its order, that are not settled yet.
  std::vector<Placement> batch;
  std::unordered_set<std::string> keys;
  SuccessorPlacement a;
  for (int i = 0; i < from.count; ++i)
    for (int g = 0; g < finger_count(); ++g) {
      if (from.holds(g)) continue;
      // What these placements depend on: the phase, its entry, the regrasping finger and the
      // kept contacts. Once all of them are queued or settled, another grasp with the same kept
      // contacts (the analysis meets each many times, with different released contacts) has
      // nothing to add.
      KeyBytes asked;
      for (const int v : {from.phase, from.sw_out, g}) append_int(asked, v);
      for (int k = 0; k < from.count; ++k)
        if (k != i) {
          append_int(asked, from.finger[k]);
          append_int(asked, from.cell[k]);
          for (int d = 0; d < 3; ++d) append_bits(asked, from.point[k][d]);
        }
      if (ahead_asked_.contains(asked.view())) continue;
      bool all = true;
      for (int cand : successor_candidates(from, from.finger[i], g)) {
        if (!successor_may_continue(from, from.finger[i], g, cand)) continue;
        if (successor_placement(from, from.finger[i], g, cand, a) &&
            !queue_ahead(batch, keys, a.phase, a.sw_in, a.choice, a.fixed, a.fixed_cells, a.free, a.free_cells,
                         a.releasing)) {
          all = false;  // the budget: what is left is placed one by one, or refused, by place()
          break;
        }
      }
      if (all) ahead_asked_.try_emplace(asked.view(), true);
    }
  run_ahead(batch);
}

void SequenceModel::place_initial_ahead(const std::vector<int>& fingers, const std::vector<int>& candidates) {
  if (!lattice_ || !options_.place_ahead || !analysing_) return;
  std::vector<Placement> batch;
  std::unordered_set<std::string> keys;
  for (int cand : candidates) {
    std::vector<int> f, cells;
    int choice = 0;
    if (!initial_may_continue(fingers, cand)) continue;
    if (initial_placement(fingers, cand, f, cells, choice) && !queue_ahead(batch, keys, 0, 0, choice, {}, {}, f, cells, {}))
      break;
  }
  run_ahead(batch);
}

void SequenceModel::stop_ahead_threads() {
  pool_.reset();
  ahead_checkers_.clear();
  ahead_.clear();
  ahead_info_.clear();
  ahead_asked_.clear();
}

void SequenceModel::run_ahead(std::vector<Placement>& batch) {
  if (batch.empty()) return;
  if (!pool_) {
    const int hw = options_.threads > 0 ? options_.threads : static_cast<int>(std::thread::hardware_concurrency());
    pool_ = std::make_unique<WorkerPool>(std::clamp(hw, 1, kMaxPlacementThreads));
    for (int w = 0; w < pool_->threads(); ++w) ahead_checkers_.push_back(std::make_unique<GraspChecker>(task_.scene));
  }
  // The model is only read while the batch runs; each thread checks with its own checker.
  pool_->run(batch.size(), [&](std::size_t j, int worker) {
    build_request(batch[j]);
    compute_placement(batch[j], ahead_checkers_[static_cast<std::size_t>(worker)].get());
  });
  // Kept until place() asks for them: only then do they count, in its order.
  for (Placement& p : batch) {
    if (p.info) {
      KeyBytes node;
      node_key(p.node, node);
      ahead_info_.emplace(node.str(), std::make_pair(*p.info, p.checks));
    }
    std::string key = p.key;
    ahead_.emplace(std::move(key), std::move(p));
  }
}

int SequenceModel::initial_candidate_of(const GraspNode& node) const {
  int cand = 0, base = 1;
  for (int i = 0; i < node.count; ++i) {  // fingers ascending, as initial() orders them
    if (node.cell[i] < 0) return -1;
    cand += node.cell[i] * base;
    base *= cell_count();
  }
  return cand + base * node.sw_out;
}

int SequenceModel::successor_candidate_of(const GraspNode& b, int regrasp) const {
  for (int j = 0; j < b.count; ++j)
    if (b.finger[j] == regrasp) return b.cell[j] < 0 ? -1 : b.cell[j] + cell_count() * b.sw_out;
  return -1;
}

OptimizeResult place_at_cell_centres(const OptimizeRequest& r) {
  OptimizeResult out;
  out.status = OptimizeStatus::InvalidRequest;
  if (!r.scene || r.scene->dimension != 2 || !r.free_pose.empty()) {
    out.message = "the cell placer needs a planar scene and a fixed pose";
    return out;
  }
  const PlanarShape shape(r.scene->object.shape);
  std::vector<Contact> contacts = r.fixed;
  for (const FreeContact& fc : r.free) {
    if (fc.faces.size() != 1) {
      out.message = "the cell placer needs one face per free contact";
      return out;
    }
    Contact c;
    c.finger = fc.finger;
    c.p_OC = window_centre(shape, fc.faces.front(), fc.window_lo, fc.window_hi);
    contacts.push_back(c);
    out.faces.push_back(fc.faces.front());
  }
  out.pose = r.pose;
  out.contacts = contacts;
  out.evaluations = 1;
  // Two planar point contacts are force closure exactly when the segment between them lies
  // inside both friction cones (Nguyen): a necessary test that costs no hull.
  if (contacts.size() == 2 && r.feasibility.check_force_closure) {
    const double mu = r.scene->object.friction;
    const double cos_cone = 1.0 / std::sqrt(1.0 + mu * mu);
    const Vec2 p0 = contacts[0].p_OC.head<2>(), p1 = contacts[1].p_OC.head<2>();
    const Vec2 d = (p1 - p0).normalized();
    const Vec2 n0 = shape.normal_at(p0), n1 = shape.normal_at(p1);
    if (!((p1 - p0).norm() > 0.0) || n0.dot(d) < cos_cone - 1e-9 || n1.dot(-d) < cos_cone - 1e-9) {
      out.status = OptimizeStatus::Infeasible;
      out.message = "at pose: not force closure (the segment between the contacts leaves a friction cone)";
      return out;
    }
  }
  // Only the verdict and, at `pose`, the values of a feasible grasp are kept.
  FeasibilityOptions first = r.feasibility;
  first.stop_at_first_failure = true;
  FeasibilityOptions later = first;
  later.obstacles.clear();
  // Force closure does not depend on the pose (the contact wrenches turn with the object, which
  // leaves the hull's shape and so epsilon unchanged): checked at `pose` only.
  later.check_force_closure = false;
  GraspChecker checker(*r.scene);
  for (std::size_t i = 0; i <= r.also_feasible_at.size(); ++i) {
    const GraspCheck chk = checker.check(i == 0 ? r.pose : r.also_feasible_at[i - 1], contacts,
                                         i == 0 ? r.weights : Eigen::VectorXd(), i == 0 ? first : later);
    if (!chk.ok()) {
      out.status = OptimizeStatus::Infeasible;
      out.message = (i == 0 ? std::string("at pose: ") : "at also_feasible_at[" + std::to_string(i - 1) + "]: ") +
                    failure_name(chk.failure);
      return out;
    }
    if (i == 0) {
      out.check = chk;
      out.mu_T = chk.mu_T;
    }
  }
  out.status = OptimizeStatus::Solved;
  return out;
}

}  // namespace regrasp::planner
