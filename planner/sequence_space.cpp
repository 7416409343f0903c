// The sequence model: phases, switch angles, samples, placements, checks and the continuation
// analysis (planner/sequence_space.hpp).
#include "planner/sequence_space.hpp"

#include "core/collision.hpp"
#include "core/constants.hpp"
#include "core/dynamics.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "planner/handover.hpp"
#include "planner/schedule.hpp"
#include "planner/transit.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <functional>
#include <iterator>
#include <limits>

namespace regrasp::planner {

namespace {


// A cache key under construction: its bytes on the stack, turned into one exactly sized string
// at the end (appending to a std::string a few bytes at a time reallocated it several times per
// key, a fifth of the continuation analysis). The longest key (a placement with six fixed
// contacts, six free cells and six obstacles) is about 400 bytes.
class KeyBytes {
 public:
  void put(const void* p, std::size_t k) {
    if (n_ + k > sizeof b_) throw std::length_error("sequence model: cache key too long");
    std::memcpy(b_ + n_, p, k);
    n_ += k;
  }
  std::string str() const { return std::string(b_, n_); }

 private:
  char b_[1024];
  std::size_t n_ = 0;
};

void append_bits(KeyBytes& key, double v) { key.put(&v, sizeof v); }
void append_int(KeyBytes& key, int v) { key.put(&v, sizeof v); }
void append_bits(std::string& key, double v) {
  char buf[sizeof(double)];
  std::memcpy(buf, &v, sizeof(double));
  key.append(buf, sizeof(double));
}
void append_int(std::string& key, int v) {
  char buf[sizeof(int)];
  std::memcpy(buf, &v, sizeof(int));
  key.append(buf, sizeof(int));
}
void append_contacts(KeyBytes& key, const std::vector<Contact>& cs) {
  for (const Contact& c : cs) {
    append_int(key, c.finger);
    for (int d = 0; d < 3; ++d) append_bits(key, c.p_OC[d]);
  }
}
// The grasp's identity (SequenceModel::node_key).
void append_node(KeyBytes& key, const GraspNode& n) {
  append_int(key, n.phase);
  append_int(key, n.sw_in);
  append_int(key, n.sw_out);
  for (int i = 0; i < n.count; ++i) {
    append_int(key, n.finger[i]);
    for (int d = 0; d < 3; ++d) append_bits(key, n.point[i][d]);
  }
}

// The centre of part [window_lo, window_hi] of a planar face.
Vec3 window_centre(const PlanarShape& shape, const std::string& face, double window_lo, double window_hi) {
  const PlanarFace& f = shape.face(face);
  const Vec2 p = shape.eval(f.s_lo + 0.5 * (window_lo + window_hi) * (f.s_hi - f.s_lo)).p;
  return Vec3(p.x(), p.y(), 0.0);
}

}  // namespace

std::vector<Contact> GraspNode::contacts() const {
  std::vector<Contact> c(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    c[i].finger = finger[i];
    c[i].p_OC = point[i];
  }
  return c;
}

bool GraspNode::same_as(const GraspNode& o) const {
  if (phase != o.phase || count != o.count || sw_in != o.sw_in || sw_out != o.sw_out) return false;
  if (released != o.released || (released >= 0 && released_point != o.released_point)) return false;
  for (int i = 0; i < count; ++i)
    if (finger[i] != o.finger[i] || point[i] != o.point[i]) return false;
  return true;
}

bool GraspNode::holds(int f) const {
  for (int i = 0; i < count; ++i)
    if (finger[i] == f) return true;
  return false;
}

void GraspNode::sort() {
  std::array<int, kMaxContacts> order{};
  for (int i = 0; i < count; ++i) order[i] = i;
  std::sort(order.begin(), order.begin() + count, [&](int a, int b) { return finger[a] < finger[b]; });
  GraspNode s = *this;
  for (int i = 0; i < count; ++i) {
    s.finger[i] = finger[order[i]];
    s.point[i] = point[order[i]];
    s.cell[i] = cell[order[i]];
  }
  *this = s;
}

// ---------------------------------------------------------------------------------------------
SequenceModel::SequenceModel(const Task& task, SequenceOptions options, PlaceContacts place)
    : task_(task), options_(std::move(options)), place_(std::move(place)) {
  if (!place_) place_ = [](const OptimizeRequest& r) { return optimize_contacts(r); };
  using Placer = OptimizeResult (*)(const OptimizeRequest&);
  const Placer* target = place_.target<Placer>();
  lattice_ = target && *target == &place_at_cell_centres && task_.scene.dimension == 2;
  if (task_.scene.dimension == 2) {
    face_names_ = face_names(task_.scene.object.shape, 2);
    face_count_ = std::max<int>(1, static_cast<int>(face_names_.size()));
  }
  // Switch angles: the start, every switch (its grid when movable), the end.
  const int P = phase_count();
  const double total = std::abs(task_.motion.rotate);
  switch_angles_.assign(static_cast<std::size_t>(P) + 1, {});
  switch_angles_[0] = {0.0};
  switch_angles_[static_cast<std::size_t>(P)] = {total};
  const RotationProfile profile(task_.motion);
  std::vector<double> lo_t, hi_t;
  for (int s = 1; s < P; ++s) {
    const Phase& ph = task_.phases[static_cast<std::size_t>(s)];
    std::vector<double>& a = switch_angles_[static_cast<std::size_t>(s)];
    if (!ph.movable()) {
      a = {ph.from};
    } else {
      const int n = std::clamp(static_cast<int>(std::ceil((ph.from_hi - ph.from_lo) / options_.switch_step - 1e-9)) + 1,
                               2, std::max(2, options_.max_switch_choices));
      for (int i = 0; i < n; ++i) a.push_back(ph.from_lo + (ph.from_hi - ph.from_lo) * i / (n - 1));
    }
    lo_t.push_back(profile.time_at(a.front()));
    hi_t.push_back(profile.time_at(a.back()));
  }
  // Candidate codes are ints: a lattice too large for them (cells^grasp_size times the switch
  // choices) is beyond any work budget anyway.
  double codes = static_cast<double>(exit_choices(0));
  for (int i = 0; i < grasp_size(); ++i) codes *= cell_count();
  if (codes * std::max(1, max_choices()) > 2e9) {
    options_.max_placements = 0;
    budget_exhausted_ = true;
  }
  const std::vector<double> h = handover_half_widths(lo_t, hi_t, profile.duration(), task_.planner.handover_time);
  half_.assign(static_cast<std::size_t>(P) + 1, 0.0);
  for (int s = 1; s < P; ++s) half_[static_cast<std::size_t>(s)] = h[static_cast<std::size_t>(s - 1)];
}

const PhaseSamples& SequenceModel::samples(int phase, int sw_in, int sw_out) {
  const std::array<int, 3> key{phase, sw_in, sw_out};
  auto it = samples_.find(key);
  if (it != samples_.end()) return it->second;
  const RotationProfile profile(task_.motion);
  PhaseSamples ps;
  ps.from = switch_angles(phase)[static_cast<std::size_t>(sw_in)];
  ps.to = switch_angles(phase + 1)[static_cast<std::size_t>(sw_out)];
  // The grasp holds alone from the start of the window into its phase to the end of the window
  // out of it (planner/handover.hpp).
  const double t_a = profile.time_at(ps.from), t_b = profile.time_at(ps.to);
  const double lead = std::abs(profile.angle(std::max(0.0, t_a - half_[static_cast<std::size_t>(phase)])));
  const double tail =
      std::abs(profile.angle(std::min(profile.duration(), t_b + half_[static_cast<std::size_t>(phase) + 1])));
  auto add = [&](double a, double b, bool include_first) {
    const int n = std::max(1, static_cast<int>(std::ceil((b - a) / options_.check_step - 1e-9)));
    for (int i = include_first ? 0 : 1; i <= n; ++i) {
      const double ang = a + (b - a) * static_cast<double>(i) / n;
      ps.poses.push_back(profile.pose_at_angle(ang));
      ps.accels.push_back(profile.acceleration_vector(profile.time_at(ang)));
    }
  };
  if (lead < ps.from) add(lead, ps.from, true);
  ps.i_start = static_cast<int>(ps.poses.size()) - (ps.poses.empty() ? 0 : 1);
  add(ps.from, ps.to, ps.poses.empty());
  ps.i_end = static_cast<int>(ps.poses.size()) - 1;
  if (tail > ps.to) add(ps.to, tail, false);
  return samples_.emplace(key, std::move(ps)).first->second;
}

std::string SequenceModel::node_key(const GraspNode& n) const {
  KeyBytes key;
  append_node(key, n);
  return key.str();
}

std::string SequenceModel::state_key(const GraspNode& n) const {
  KeyBytes key;
  append_node(key, n);
  if (n.released >= 0) {
    append_int(key, -3);
    append_int(key, n.released);
    for (int d = 0; d < 3; ++d) append_bits(key, n.released_point[d]);
  }
  return key.str();
}

std::string SequenceModel::pair_key(const GraspNode& a, const GraspNode& b) const {
  KeyBytes key;
  append_node(key, a);
  append_int(key, -4);
  append_node(key, b);
  return key.str();
}

Vec3 SequenceModel::cell_point(int cell) const {
  const PlanarShape shape(task_.scene.object.shape);
  const int w = options_.face_windows;
  return window_centre(shape, face_names_[static_cast<std::size_t>(cell / w)], static_cast<double>(cell % w) / w,
                       static_cast<double>(cell % w + 1) / w);
}

bool SequenceModel::cell_ok(int phase, int sw_in, int sw_out, int finger, int cell) {
  const std::array<int, 5> key{phase, sw_in, sw_out, finger, cell};
  auto it = cell_cache_.find(key);
  if (it != cell_cache_.end()) return it->second;
  // What check_grasp asks of this one contact alone, at every sample: reachable on the finger's
  // branch, within its joint limits, its links clear of the object.
  const Finger& f = task_.scene.fingers[static_cast<std::size_t>(finger)];
  const Vec3 p = cell_point(cell);
  CollisionOptions alone;
  alone.finger_finger = false;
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
  if (!ok) reject(phase, cause, "finger \"" + f.name + "\" at cell " + std::to_string(cell) + ": " + cause);
  return cell_cache_.emplace(key, ok).first->second;
}

bool SequenceModel::pair_ok(int phase, int sw_in, int sw_out, int fa, int ca, int fb, int cb) {
  if (!options_.feasibility.check_collisions) return true;
  if (fa > fb) {
    std::swap(fa, fb);
    std::swap(ca, cb);
  }
  const std::array<int, 7> key{phase, sw_in, sw_out, fa, ca, fb, cb};
  auto it = pair_cache_.find(key);
  if (it != pair_cache_.end()) return it->second;
  // The two fingers' links clear each other at every sample (both reachable: cell_ok).
  CollisionOptions pair_only;
  pair_only.with_object = false;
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
  if (!ok) reject(phase, "links collide", "two fingers' links collide");
  return pair_cache_.emplace(key, ok).first->second;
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

std::vector<int> SequenceModel::successor_candidates(const GraspNode& from, int release, int regrasp) {
  std::vector<int> out;
  const int phase = from.phase + 1;
  if (from.phase < 0 || phase >= phase_count()) return out;
  // Cached by what the list depends on: the phase, its entry choice, the regrasping finger and
  // the kept fingers' cells.
  std::vector<int> key{phase, from.sw_out, regrasp};
  for (int i = 0; i < from.count; ++i)
    if (from.finger[i] != release) {
      key.push_back(from.finger[i]);
      key.push_back(from.cell[i]);
    }
  if (lattice_) {
    auto it = candidates_cache_.find(key);
    if (it != candidates_cache_.end()) return it->second;
  }
  const int cells = cell_count();
  for (int choice = 0; choice < exit_choices(phase); ++choice)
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
  if (lattice_) candidates_cache_.emplace(std::move(key), out);
  return out;
}

bool SequenceModel::place(int phase, int sw_in, int sw_out, const std::vector<Contact>& fixed,
                          const std::vector<int>& fixed_cells, const std::vector<int>& free,
                          const std::vector<int>& free_cells, GraspNode& out, const std::vector<Contact>& releasing) {
  // On the lattice the releasing finger is left to switch_clear(), which applies the same
  // clearance rule at the switch: the placement, and its cache entry, is then shared by every
  // grasp the regrasp can come from.
  const std::vector<Contact> no_obstacles;
  const std::vector<Contact>& obstacles = lattice_ ? no_obstacles : releasing;
  KeyBytes bytes;
  append_int(bytes, phase);
  append_int(bytes, sw_in);
  append_int(bytes, sw_out);
  append_contacts(bytes, fixed);
  append_int(bytes, -1);
  for (std::size_t i = 0; i < free.size(); ++i) {
    append_int(bytes, free[i]);
    append_int(bytes, free_cells[i]);
  }
  append_int(bytes, -2);
  append_contacts(bytes, obstacles);
  std::string key = bytes.str();
  auto it = placement_cache_.find(key);
  if (it != placement_cache_.end()) {
    out = it->second.second;
    return it->second.first;
  }
  if (placements_ >= options_.max_placements) {
    budget_exhausted_ = true;
    out = GraspNode();
    out.phase = -2;
    return false;  // not cached: the budget, not the grasp, failed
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
    out = GraspNode();
    out.phase = -2;
    placement_cache_.emplace(key, std::make_pair(false, out));
    return false;
  }
  const PhaseSamples& ps = samples(phase, sw_in, sw_out);
  OptimizeRequest req;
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
  ++placements_;
  const OptimizeResult r = place_(req);
  GraspNode node;
  bool ok = r.ok();
  if (ok) {
    node.phase = phase;
    node.sw_in = sw_in;
    node.sw_out = sw_out;
    node.count = static_cast<int>(r.contacts.size());
    for (int i = 0; i < node.count; ++i) {
      node.finger[i] = r.contacts[i].finger;
      node.point[i] = r.contacts[i].p_OC;
      node.cell[i] = -1;
      for (std::size_t k = 0; k < fixed.size(); ++k)  // kept contacts keep their cells
        if (fixed[k].finger == node.finger[i] && k < fixed_cells.size()) node.cell[i] = fixed_cells[k];
      for (std::size_t k = 0; k < free.size(); ++k)
        if (free[k] == node.finger[i]) node.cell[i] = free_cells[k];
    }
    node.sort();
    ok = info(node).valid;
    if (!ok) reject(phase, info(node).why, info(node).why);
  } else {
    reject(phase, r.message, r.message);
  }
  placement_cache_.emplace(key, std::make_pair(ok, node));
  out = node;
  return ok;
}

bool SequenceModel::initial(const std::vector<int>& fingers, GraspNode& out, int candidate) {
  std::vector<int> f = fingers;
  std::sort(f.begin(), f.end());
  std::vector<int> cells(f.size(), -1);
  int choice = 0;
  if (candidate >= 0) {
    int digits = candidate;
    for (std::size_t i = 0; i < f.size(); ++i) {
      cells[i] = digits % cell_count();
      digits /= cell_count();
    }
    choice = digits;
    if (choice >= exit_choices(0)) return false;
  }
  const bool ok = place(0, 0, choice, {}, {}, f, cells, out, {});
  if (ok) deepest_ = std::max(deepest_, 0);
  return ok;
}

bool SequenceModel::successor(const GraspNode& from, int release, int regrasp, GraspNode& out, int candidate) {
  if (from.phase < 0 || from.phase + 1 >= phase_count()) return false;
  if (!from.holds(release) || from.holds(regrasp)) return false;
  const int phase = from.phase + 1;
  const int cell = candidate >= 0 ? candidate % cell_count() : -1;
  const int choice = candidate >= 0 ? candidate / cell_count() : 0;
  if (choice >= exit_choices(phase)) return false;
  std::vector<Contact> fixed, releasing;
  std::vector<int> fixed_cells;
  const std::vector<Contact> held = from.contacts();
  for (int i = 0; i < from.count; ++i) {
    if (held[static_cast<std::size_t>(i)].finger == release) {
      releasing.push_back(held[static_cast<std::size_t>(i)]);
    } else {
      fixed.push_back(held[static_cast<std::size_t>(i)]);
      fixed_cells.push_back(from.cell[i]);
    }
  }
  if (!place(phase, from.sw_out, choice, fixed, fixed_cells, {regrasp}, {cell}, out, releasing)) return false;
  if (!regrasp_in_time(from, out)) {
    reject(out.phase, "transit too short (or its ends out of reach)",
           "finger \"" + task_.scene.fingers[static_cast<std::size_t>(regrasp)].name +
               "\" cannot travel from the contact it left at the last switch to the new one in time");
    return false;
  }
  if (forbidden(from, out)) {
    reject(out.phase, "no collision-free transit", "no collision-free transit for this regrasp");
    return false;
  }
  if (class_forbidden(from, out)) {
    reject(out.phase, "transit class failed twice", "the transits of this regrasp's class failed twice (generalised repair)");
    return false;
  }
  if (!switch_clear(from, out)) {
    reject(out.phase, "regrasping finger too close to the releasing one",
           "at the switch the regrasping finger \"" + task_.scene.fingers[static_cast<std::size_t>(regrasp)].name +
               "\" collides with the releasing finger \"" +
               task_.scene.fingers[static_cast<std::size_t>(release)].name + "\"");
    return false;
  }
  if (!improves(from, out)) {
    reject(out.phase, "mu_T does not rise",
           "the regrasp does not raise mu_T (" + std::to_string(info(from).mu_end) + " before, " +
               std::to_string(info(out).mu_start) + " after)");
    return false;
  }
  remember_release(out, release, releasing.front().p_OC);
  // The deepest phase a chain of regrasps from the start has reached so far.
  deepest_ = std::max(deepest_, phase);
  return true;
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

bool SequenceModel::reaches(const GraspNode& a, const GraspNode& b) {
  if (!is_transition(a, b)) return false;
  GraspNode out;
  if (a.phase == -1) {
    const int cand = initial_candidate_of(b);
    if (cand < 0) return false;
    std::vector<int> fingers(b.finger.begin(), b.finger.begin() + b.count);
    if (!task_.initial_fingers.empty()) {
      std::vector<int> want = task_.initial_fingers;
      std::sort(want.begin(), want.end());
      if (want != fingers) return false;
    }
    return initial(fingers, out, cand) && out.same_as(b);
  }
  int release = -1, regrasp = -1;
  for (int i = 0; i < a.count; ++i)
    if (!b.holds(a.finger[i])) release = a.finger[i];
  for (int j = 0; j < b.count; ++j)
    if (!a.holds(b.finger[j])) regrasp = b.finger[j];
  const int cand = regrasp >= 0 ? successor_candidate_of(b, regrasp) : -1;
  return release >= 0 && cand >= 0 && successor(a, release, regrasp, out, cand) && out.same_as(b);
}

bool SequenceModel::in_time(int finger, const Vec3& left, int phase, int sw_in, int sw_out, const Vec3& next) {
  std::string key;
  for (const int v : {phase, sw_in, sw_out, finger}) append_int(key, v);
  for (int d = 0; d < 3; ++d) append_bits(key, left[d]);
  for (int d = 0; d < 3; ++d) append_bits(key, next[d]);
  auto it = in_time_cache_.find(key);
  if (it != in_time_cache_.end()) return it->second;
  // Released at the end of the window into the phase, regrasped at the start of the window out
  // of it (planner/handover.hpp).
  const RotationProfile profile(task_.motion);
  const double t_release = profile.time_at(switch_angles(phase)[static_cast<std::size_t>(sw_in)]) +
                           half_[static_cast<std::size_t>(phase)];
  const double t_contact = profile.time_at(switch_angles(phase + 1)[static_cast<std::size_t>(sw_out)]) -
                           half_[static_cast<std::size_t>(phase) + 1];
  const bool ok = transit_in_time(task_.scene, profile, finger, left, t_release, next, t_contact);
  return in_time_cache_.emplace(key, ok).first->second;
}

bool SequenceModel::regrasp_in_time(const GraspNode& a, const GraspNode& b) {
  if (a.phase < 1 || a.released < 0 || !b.holds(a.released)) return true;
  for (int j = 0; j < b.count; ++j)
    if (b.finger[j] == a.released) return in_time(a.released, a.released_point, a.phase, a.sw_in, a.sw_out, b.point[j]);
  return true;
}

void SequenceModel::remember_release(GraspNode& b, int release, const Vec3& point) {
  b.released = -1;
  b.released_point = Vec3::Zero();
  if (b.phase + 1 >= phase_count()) return;  // no regrasp after the last phase
  if (lattice_) {
    // On the lattice the regrasp lands on a cell centre: when every centre is in time (or out of
    // the finger's reach at the switch) the released contact constrains nothing, and grasps that
    // differ only in it are one state, as without the check.
    std::string key;
    for (const int v : {b.phase, b.sw_in, b.sw_out, release}) append_int(key, v);
    for (int d = 0; d < 3; ++d) append_bits(key, point[d]);
    auto it = release_binds_cache_.find(key);
    bool binds = false;
    if (it != release_binds_cache_.end()) {
      binds = it->second;
    } else {
      const RotationProfile profile(task_.motion);
      const Pose at_switch = profile.pose_at_angle(switch_angles(b.phase + 1)[static_cast<std::size_t>(b.sw_out)]);
      const Finger& f = task_.scene.fingers[static_cast<std::size_t>(release)];
      for (int c = 0; c < cell_count() && !binds; ++c) {
        const Vec3 next = cell_point(c);
        FingerVec q = FingerVec::Zero();
        const Vec3 tip = at_switch.position + contact_offset(task_.scene, at_switch, next);
        if (inverse_kinematics(f, task_.scene.dimension, tip, q) != IkStatus::Ok) continue;
        binds = !in_time(release, point, b.phase, b.sw_in, b.sw_out, next);
      }
      release_binds_cache_.emplace(key, binds);
    }
    if (!binds) return;
  }
  b.released = release;
  b.released_point = point;
}

bool SequenceModel::improves(const GraspNode& a, const GraspNode& b) {
  if (!options_.require_improvement || a.phase < 0) return true;
  return info(b).valid && info(a).valid && info(b).mu_start > info(a).mu_end;
}

void SequenceModel::forbid(const GraspNode& a, const GraspNode& b) {
  forbidden_.insert(pair_key(a, b));
  // Forbidding only removes regrasps: a grasp that no chain continued from still has none, so
  // only the positive answers of the analysis can change.
  for (auto it = continuation_.begin(); it != continuation_.end();) it = it->second ? continuation_.erase(it) : std::next(it);
  analysed_ = false;
}

int SequenceModel::region_of(const Vec3& p) const {
  const PlanarShape shape(task_.scene.object.shape);
  const double s = shape.project(p.head<2>());
  if (face_count_ > 1) return shape.face_index_at(s);
  const double u = s / shape.perimeter();
  return std::clamp(static_cast<int>(std::floor((u - std::floor(u)) * options_.face_windows)), 0,
                    options_.face_windows - 1);
}

std::string SequenceModel::transit_class(char kind, const GraspNode& a, const GraspNode& b, const Vec3* released) const {
  if (a.phase < 0 || b.phase != a.phase + 1) return {};
  int r_in = -1, r_out = -1;
  for (int i = 0; i < b.count; ++i)
    if (!a.holds(b.finger[i])) r_in = b.finger[i];
  for (int i = 0; i < a.count; ++i)
    if (!b.holds(a.finger[i])) r_out = a.finger[i];
  if (r_in < 0 || r_out < 0) return {};
  const auto point_of = [](const GraspNode& n, int f) {
    for (int i = 0; i < n.count; ++i)
      if (n.finger[i] == f) return n.point[i];
    return Vec3(Vec3::Zero());
  };
  std::string key(1, kind);
  const auto holders = [&](const GraspNode& n) {
    for (int i = 0; i < n.count; ++i) {
      append_int(key, n.finger[i]);
      append_int(key, region_of(n.point[i]));
    }
  };
  append_int(key, b.phase);
  append_int(key, b.sw_in);
  switch (kind) {
    case 'I':  // the finger came from the start, or from a contact left before a's phase
      if (a.released == r_in) return {};
      append_int(key, r_in);
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    case 'C': {
      const Vec3* left = released ? released : (a.released == r_in ? &a.released_point : nullptr);
      if (!left) return {};
      append_int(key, a.sw_in);
      append_int(key, r_in);
      append_int(key, region_of(*left));
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    }
    case 'O':
    case 'R':
      append_int(key, r_out);
      append_int(key, region_of(point_of(a, r_out)));
      holders(b);
      break;
    case 'A':
      append_int(key, r_in);
      append_int(key, region_of(point_of(b, r_in)));
      holders(a);
      break;
    default:
      return {};
  }
  return key;
}

std::vector<SequenceModel::TransitClass> SequenceModel::transit_classes(const GraspNode& a, const GraspNode& b) const {
  std::vector<TransitClass> out;
  for (const char kind : {'I', 'C', 'O', 'R', 'A'}) {
    std::string key = transit_class(kind, a, b);
    if (!key.empty()) out.push_back({kind, std::move(key)});
  }
  return out;
}

bool SequenceModel::class_forbidden(const GraspNode& a, const GraspNode& b) const {
  if (forbidden_classes_.empty()) return false;
  for (const TransitClass& c : transit_classes(a, b))
    if (forbidden_classes_.count(c.key) > 0) return true;
  return false;
}

void SequenceModel::forbid_class(const std::string& key) {
  if (key.empty() || !forbidden_classes_.insert(key).second) return;
  for (auto it = continuation_.begin(); it != continuation_.end();) it = it->second ? continuation_.erase(it) : std::next(it);
  analysed_ = false;
}

bool SequenceModel::continuable(const GraspNode& node) {
  if (node.phase < 0 || node.phase >= phase_count() || !info(node).valid) return false;
  if (node.phase == phase_count() - 1) return true;
  const std::string key = state_key(node);
  auto it = continuation_.find(key);
  if (it != continuation_.end()) return it->second;
  bool ok = false;
  for (int i = 0; i < node.count && !ok; ++i)
    for (int g = 0; g < finger_count() && !ok; ++g) {
      if (node.holds(g)) continue;
      for (int cand : successor_candidates(node, node.finger[i], g)) {
        GraspNode next;
        ok = successor(node, node.finger[i], g, next, cand) && continuable(next);
        if (ok) break;
      }
    }
  // A negative answer that the budget cut short is not cached: it is not known.
  if (!ok && budget_exhausted_) return false;
  return continuation_.emplace(key, ok).first->second;
}

std::vector<std::vector<int>> SequenceModel::initial_finger_sets() const {
  std::vector<std::vector<int>> sets;
  if (!task_.initial_fingers.empty()) {
    std::vector<int> f = task_.initial_fingers;
    std::sort(f.begin(), f.end());
    sets.push_back(f);
    return sets;
  }
  std::vector<int> pick(static_cast<std::size_t>(grasp_size()));
  std::function<void(int, int)> rec = [&](int start, int depth) {
    if (depth == grasp_size()) {
      sets.push_back(pick);
      return;
    }
    for (int f = start; f < finger_count(); ++f) {
      pick[static_cast<std::size_t>(depth)] = f;
      rec(f + 1, depth + 1);
    }
  };
  rec(0, 0);
  return sets;
}

void SequenceModel::analyse() {
  continuable_.assign(static_cast<std::size_t>(phase_count()), {});
  std::set<std::string> seen;
  std::vector<GraspNode> frontier;
  for (const auto& fingers : initial_finger_sets())
    for (int cand : initial_candidates(fingers)) {
      GraspNode first;
      if (initial(fingers, first, cand) && continuable(first) && seen.insert(state_key(first)).second)
        frontier.push_back(first);
    }
  // Forward from the start: every continuable successor of a listed grasp (the first max_listed
  // of each phase).
  for (int p = 0; p < phase_count(); ++p) {
    if (static_cast<int>(frontier.size()) > options_.max_listed) frontier.resize(static_cast<std::size_t>(options_.max_listed));
    continuable_[static_cast<std::size_t>(p)] = frontier;
    std::vector<GraspNode> next_frontier;
    if (p + 1 < phase_count())
      for (const GraspNode& n : frontier)
        for (int i = 0; i < n.count; ++i)
          for (int g = 0; g < finger_count(); ++g) {
            if (n.holds(g)) continue;
            for (int cand : successor_candidates(n, n.finger[i], g)) {
              GraspNode next;
              if (successor(n, n.finger[i], g, next, cand) && continuable(next) &&
                  seen.insert(state_key(next)).second)
                next_frontier.push_back(next);
            }
          }
    frontier.swap(next_frontier);
  }
  analysed_ = true;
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
  FeasibilityOptions later = r.feasibility;
  later.obstacles.clear();
  // Force closure does not depend on the pose (the contact wrenches turn with the object, which
  // leaves the hull's shape and so epsilon unchanged): checked at `pose` only.
  later.check_force_closure = false;
  for (std::size_t i = 0; i <= r.also_feasible_at.size(); ++i) {
    const GraspCheck chk = check_grasp(*r.scene, i == 0 ? r.pose : r.also_feasible_at[i - 1], contacts,
                                       i == 0 ? r.weights : Eigen::VectorXd(), i == 0 ? r.feasibility : later);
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


bool SequenceModel::switch_clear(const GraspNode& a, const GraspNode& b) {
  if (a.phase < 0 || !options_.feasibility.check_collisions) return true;  // no switch / not asked
  const std::string key = pair_key(a, b);
  auto it = switch_cache_.find(key);
  if (it != switch_cache_.end()) return it->second;
  const PhaseSamples& in = samples(b);
  const PhaseSamples& prev = samples(a);
  // The window's start (b's first sample), the switch, and its end (a's last sample).
  const std::vector<Pose> window{in.poses.front(), in.poses[static_cast<std::size_t>(in.i_start)], prev.poses.back()};
  std::vector<Contact> all = a.contacts();
  for (const Contact& c : b.contacts()) {
    bool seen = false;
    for (const Contact& d : all) seen = seen || d.finger == c.finger;
    if (!seen) all.push_back(c);
  }
  bool ok = true;
  for (std::size_t w = 0; w < window.size() && ok; ++w) {
    const Pose& pose = window[w];
    std::vector<FingerState> states;
    for (const Contact& c : all) {
      FingerState st;
      st.finger = c.finger;
      st.in_contact = true;
      const Vec3 tip = pose.position + contact_offset(task_.scene, pose, c.p_OC);
      ok = ok && inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(c.finger)], task_.scene.dimension,
                                    tip, st.q) == IkStatus::Ok;
      states.push_back(st);
    }
    if (!ok) break;
    CollisionOptions opt;
    opt.finger_finger = true;
    ok = clearance(task_.scene, pose, states, opt).clearance >= options_.feasibility.min_clearance;
    if (w != 1) continue;
    // At the switch the released finger starts to retreat from there: every finger of b clears
    // it by obstacle_clearance (the rule the placement applies, FeasibilityOptions::obstacles).
    CollisionOptions pair_only;
    pair_only.with_object = false;
    for (std::size_t i = 0; ok && i < a.contacts().size(); ++i) {
      const FingerState& released = states[i];
      if (b.holds(released.finger)) continue;
      for (std::size_t j = 0; ok && j < states.size(); ++j)
        if (j != i)
          ok = clearance(task_.scene, pose, {states[j], released}, pair_only).clearance >=
               options_.feasibility.obstacle_clearance;
    }
  }
  return switch_cache_.emplace(key, ok).first->second;
}

const SequenceModel::NodeInfo& SequenceModel::info(const GraspNode& node) {
  const std::string key = node_key(node);
  auto it = info_cache_.find(key);
  if (it != info_cache_.end()) return it->second;
  NodeInfo ni;
  if (node.phase < 0 || node.phase >= phase_count() || node.count != grasp_size() || node.sw_in < 0 ||
      node.sw_in >= switch_choices(node.phase) || node.sw_out < 0 || node.sw_out >= exit_choices(node.phase)) {
    ni.why = "not a grasp of the task";
    return info_cache_.emplace(key, ni).first->second;
  }
  const std::vector<Contact> contacts = node.contacts();
  const PhaseSamples& ps = samples(node);
  const Eigen::VectorXd& T = task_.phases[static_cast<std::size_t>(node.phase)].weights;
  ni.valid = true;
  ni.mu_min = std::numeric_limits<double>::infinity();
  MeasureWorkspace mws;
  for (std::size_t i = 0; i < ps.poses.size() && ni.valid; ++i) {
    FeasibilityOptions opt = options_.feasibility;
    // Force closure does not depend on the pose (the wrenches turn with the object): checked once.
    opt.check_force_closure = opt.check_force_closure && i == 0;
    if (options_.dynamic_holding) opt.object_acceleration = ps.accels[i];
    ++checks_;
    const GraspCheck chk = check_grasp(task_.scene, ps.poses[i], contacts, Eigen::VectorXd(), opt);
    if (!chk.ok()) {
      ni.valid = false;
      ni.why = "at " + std::to_string(ps.poses[i].phi * 180.0 / kPi) + " deg: " + chk.message();
      break;
    }
    const int idx = static_cast<int>(i);
    if (idx < ps.i_start || idx > ps.i_end) continue;  // a handover window: holding only
    Grasp g;
    g.pose = ps.poses[i];
    g.contacts = contacts;
    const EvalStatus st = evaluate_measure(task_.scene, g, T, mws);
    if (!st.ok() || !std::isfinite(mws.mu_T)) {
      ni.valid = false;
      ni.why = st.message();
      break;
    }
    if (idx == ps.i_start) ni.mu_start = mws.mu_T;
    if (idx == ps.i_end) ni.mu_end = mws.mu_T;
    ni.mu_min = std::min(ni.mu_min, mws.mu_T);
  }
  if (!ni.valid) ni.mu_min = 0.0;
  return info_cache_.emplace(key, ni).first->second;
}

bool SequenceModel::is_transition(const GraspNode& a, const GraspNode& b) const {
  if (b.phase != a.phase + 1 || b.count != grasp_size()) return false;
  if (a.phase == -1) return b.phase == 0;
  if (b.sw_in != a.sw_out) return false;
  int kept = 0;
  for (int i = 0; i < a.count; ++i)
    for (int j = 0; j < b.count; ++j)
      if (a.finger[i] == b.finger[j]) {
        if (a.point[i] != b.point[j]) return false;
        ++kept;
      }
  return kept == grasp_size() - 1;
}

double SequenceModel::edge_cost(const GraspNode& b) {
  const NodeInfo& ni = info(b);
  if (!ni.valid) return std::numeric_limits<double>::infinity();
  return options_.objective == SequenceObjectiveKind::Paper ? 1.0 - ni.mu_start : 1.0 - ni.mu_min;
}

double SequenceModel::combine(double a, double b) const {
  return options_.objective == SequenceObjectiveKind::Paper ? a + b : std::max(a, b);
}

void SequenceModel::reject(int phase, const std::string& cause, const std::string& detail) {
  last_failure_ = "phase " + std::to_string(phase) + ": " + detail;
  // The cause without where it happened ("at 35.000000 deg: ", "at pose: ") or its numbers in
  // parentheses, so that equal causes count together.
  std::string c = cause;
  std::replace(c.begin(), c.end(), '_', ' ');  // failure_name() spells causes with underscores
  if (c.rfind("at ", 0) == 0) {
    const std::size_t colon = c.find(": ");
    if (colon != std::string::npos) c = c.substr(colon + 2);
  }
  for (std::size_t open; (open = c.find(" (")) != std::string::npos;) {
    const std::size_t close = c.find(')', open);
    if (close == std::string::npos) break;
    c.erase(open, close - open + 1);
  }
  ++rejections_[phase][c];
}

std::string SequenceModel::rejection_summary(int phase, int causes) const {
  const auto it = rejections_.find(phase);
  if (it == rejections_.end()) return {};
  std::vector<std::pair<int, std::string>> v;
  for (const auto& [cause, n] : it->second) v.emplace_back(-n, cause);
  std::sort(v.begin(), v.end());
  std::string out;
  for (int i = 0; i < static_cast<int>(v.size()) && i < causes; ++i)
    out += (i ? ", " : "") + std::to_string(-v[static_cast<std::size_t>(i)].first) + " " + v[static_cast<std::size_t>(i)].second;
  if (static_cast<int>(v.size()) > causes) out += ", ...";
  return out;
}

}  // namespace regrasp::planner
