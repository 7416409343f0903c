// The sequence state space, its sampler, validity checker, motion validator, objective and goal.
#include "planner/sequence_space_ompl.hpp"

#include "core/collision.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "planner/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

namespace regrasp::planner {
namespace ob = ompl::base;

namespace {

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

void sort_node(GraspNode& n) {
  std::array<int, kMaxContacts> order{};
  for (int i = 0; i < n.count; ++i) order[i] = i;
  std::sort(order.begin(), order.begin() + n.count, [&](int a, int b) { return n.finger[a] < n.finger[b]; });
  GraspNode s = n;
  for (int i = 0; i < n.count; ++i) {
    s.finger[i] = n.finger[order[i]];
    s.point[i] = n.point[order[i]];
    s.cell[i] = n.cell[order[i]];
  }
  n = s;
}

bool holds(const GraspNode& n, int finger) {
  for (int i = 0; i < n.count; ++i)
    if (n.finger[i] == finger) return true;
  return false;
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
  if (phase != o.phase || count != o.count) return false;
  for (int i = 0; i < count; ++i)
    if (finger[i] != o.finger[i] || point[i] != o.point[i]) return false;
  return true;
}

// ---------------------------------------------------------------------------------------------
SequenceModel::SequenceModel(const Task& task, SequenceOptions options, PlaceContacts place)
    : task_(task), options_(std::move(options)), place_(std::move(place)) {
  if (!place_) place_ = [](const OptimizeRequest& r) { return optimize_contacts(r); };
  if (task_.scene.dimension == 2) {
    face_names_ = face_names(task_.scene.object.shape, 2);
    face_count_ = std::max<int>(1, static_cast<int>(face_names_.size()));
  }
  const RotationProfile profile(task_.motion);
  for (int p = 0; p < phase_count(); ++p) {
    const double a = phase_from(p), b = phase_to(p);
    const int n = std::max(1, static_cast<int>(std::ceil((b - a) / options_.check_step - 1e-9)));
    std::vector<Pose> poses;
    std::vector<Eigen::Vector3d> acc;
    for (int i = 0; i <= n; ++i) {
      const double ang = a + (b - a) * static_cast<double>(i) / n;
      poses.push_back(profile.pose_at_angle(ang));
      acc.push_back(profile.acceleration_vector(profile.time_at(ang)));
    }
    poses_.push_back(poses);
    accels_.push_back(acc);
  }
}

double SequenceModel::phase_from(int p) const { return task_.phases[p].from; }
double SequenceModel::phase_to(int p) const {
  return p + 1 < phase_count() ? task_.phases[p + 1].from : std::abs(task_.motion.rotate);
}

std::string SequenceModel::node_key(const GraspNode& n) const {
  std::string key;
  append_int(key, n.phase);
  for (int i = 0; i < n.count; ++i) {
    append_int(key, n.finger[i]);
    for (int d = 0; d < 3; ++d) append_bits(key, n.point[i][d]);
  }
  return key;
}

bool SequenceModel::place(int phase, const std::vector<Contact>& fixed, const std::vector<int>& fixed_cells,
                          const std::vector<int>& free, GraspNode& out, const std::vector<Contact>& releasing,
                          int candidate) {
  std::string key;
  append_int(key, phase);
  for (const Contact& c : fixed) {
    append_int(key, c.finger);
    for (int d = 0; d < 3; ++d) append_bits(key, c.p_OC[d]);
  }
  append_int(key, -1);
  for (int f : free) append_int(key, f);
  append_int(key, -2);
  append_int(key, candidate);
  for (const Contact& c : releasing) {
    append_int(key, c.finger);
    for (int d = 0; d < 3; ++d) append_bits(key, c.p_OC[d]);
  }
  auto it = placement_cache_.find(key);
  if (it != placement_cache_.end()) {
    out = it->second.second;
    return it->second.first;
  }
  OptimizeRequest req;
  req.scene = &task_.scene;
  const std::vector<Pose>& poses = poses_[phase];
  req.pose = poses.front();
  req.weights = task_.phases[phase].weights;
  req.fixed = fixed;
  // candidate: one cell per free finger, in base candidate_count() (the first free finger is
  // the lowest digit); a cell is part candidate % w of face candidate / w.
  int digits = candidate;
  for (int f : free) {
    FreeContact fc;
    fc.finger = f;
    if (candidate >= 0) {
      const int cell = digits % candidate_count();
      digits /= candidate_count();
      const int w = options_.face_windows;
      fc.faces.push_back(face_names_[static_cast<std::size_t>(cell / w)]);
      fc.window_lo = static_cast<double>(cell % w) / w;
      fc.window_hi = static_cast<double>(cell % w + 1) / w;
    }
    req.free.push_back(fc);
  }
  req.feasibility = options_.feasibility;
  req.feasibility.holding_margin = std::max(req.feasibility.holding_margin, options_.placement_holding_margin);
  // The releasing finger still touches the object at the switch: the new contact must clear it.
  for (const Contact& c : releasing) {
    FingerState st;
    st.finger = c.finger;
    st.in_contact = true;
    const Vec3 tip = req.pose.position + contact_offset(task_.scene, req.pose, c.p_OC);
    if (inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(c.finger)], task_.scene.dimension, tip,
                           st.q) == IkStatus::Ok)
      req.feasibility.obstacles.push_back(st);
  }
  req.also_feasible_at.assign(poses.begin() + 1, poses.end());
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
    node.count = static_cast<int>(r.contacts.size());
    for (int i = 0; i < node.count; ++i) {
      node.finger[i] = r.contacts[i].finger;
      node.point[i] = r.contacts[i].p_OC;
      node.cell[i] = -1;
      for (std::size_t k = 0; k < fixed.size(); ++k)  // kept contacts keep their cells
        if (fixed[k].finger == node.finger[i] && k < fixed_cells.size()) node.cell[i] = fixed_cells[k];
    }
    int digits = candidate;
    for (int f : free) {  // cells of the placed contacts, as encoded above
      const int cell = candidate >= 0 ? digits % candidate_count() : -1;
      digits = candidate >= 0 ? digits / candidate_count() : -1;
      for (int i = 0; i < node.count; ++i)
        if (node.finger[i] == f) node.cell[i] = cell;
    }
    sort_node(node);
    ok = info(node).valid;
    if (!ok) reject(phase, info(node).why, info(node).why);
  } else {
    reject(phase, r.message, r.message);
  }
  if (ok) deepest_ = std::max(deepest_, phase);
  placement_cache_.emplace(key, std::make_pair(ok, node));
  out = node;
  return ok;
}

bool SequenceModel::initial(const std::vector<int>& fingers, GraspNode& out, int candidate) {
  std::vector<int> f = fingers;
  std::sort(f.begin(), f.end());
  return place(0, {}, {}, f, out, {}, candidate);
}

int SequenceModel::initial_candidate_count() const {
  int n = 1;
  for (int i = 0; i < grasp_size(); ++i) n *= candidate_count();
  return n;
}

bool SequenceModel::successor(const GraspNode& from, int release, int regrasp, GraspNode& out, int candidate) {
  if (from.phase < 0 || from.phase + 1 >= phase_count()) return false;
  if (!holds(from, release) || holds(from, regrasp)) return false;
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
  if (!place(from.phase + 1, fixed, fixed_cells, {regrasp}, out, releasing, candidate)) return false;
  if (forbidden(from, out)) {
    reject(out.phase, "no collision-free transit", "no collision-free transit for this regrasp");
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
  return true;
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
  int release = -1, regrasp = -1, cell = -1;
  for (int i = 0; i < a.count; ++i)
    if (!holds(b, a.finger[i])) release = a.finger[i];
  for (int j = 0; j < b.count; ++j)
    if (!holds(a, b.finger[j])) {
      regrasp = b.finger[j];
      cell = b.cell[j];
    }
  return release >= 0 && regrasp >= 0 && cell >= 0 && successor(a, release, regrasp, out, cell) && out.same_as(b);
}

bool SequenceModel::improves(const GraspNode& a, const GraspNode& b) {
  if (!options_.require_improvement || a.phase < 0) return true;
  return info(b).valid && info(a).valid && info(b).mu_start > info(a).mu_end;
}

bool SequenceModel::continuable(const GraspNode& node) {
  if (node.phase < 0 || node.phase >= phase_count() || !info(node).valid) return false;
  if (node.phase == phase_count() - 1) return true;
  const std::string key = node_key(node);
  auto it = continuation_.find(key);
  if (it != continuation_.end()) return it->second;
  bool ok = false;
  for (int i = 0; i < node.count && !ok; ++i)
    for (int g = 0; g < finger_count() && !ok; ++g) {
      if (holds(node, g)) continue;
      for (int cand = 0; cand < candidate_count() && !ok; ++cand) {
        GraspNode next;
        ok = successor(node, node.finger[i], g, next, cand) && continuable(next);
      }
    }
  return continuation_.emplace(key, ok).first->second;
}

void SequenceModel::analyse() {
  continuable_.assign(static_cast<std::size_t>(phase_count()), {});
  std::set<std::string> seen;
  std::vector<GraspNode> frontier;
  std::vector<std::vector<int>> initials;
  if (!task_.initial_fingers.empty()) {
    initials.push_back(task_.initial_fingers);
  } else {
    std::vector<int> pick(static_cast<std::size_t>(grasp_size()));
    std::function<void(int, int)> rec = [&](int start, int depth) {
      if (depth == grasp_size()) {
        initials.push_back(pick);
        return;
      }
      for (int f = start; f < finger_count(); ++f) {
        pick[static_cast<std::size_t>(depth)] = f;
        rec(f + 1, depth + 1);
      }
    };
    rec(0, 0);
  }
  for (const auto& fingers : initials)
    for (int cand = 0; cand < initial_candidate_count(); ++cand) {
      GraspNode first;
      if (initial(fingers, first, cand) && continuable(first) && seen.insert(node_key(first)).second)
        frontier.push_back(first);
    }
  // Forward from the start: every continuable successor of a listed grasp.
  for (int p = 0; p < phase_count(); ++p) {
    continuable_[static_cast<std::size_t>(p)] = frontier;
    std::vector<GraspNode> next_frontier;
    if (p + 1 < phase_count())
      for (const GraspNode& n : frontier)
        for (int i = 0; i < n.count; ++i)
          for (int g = 0; g < finger_count(); ++g) {
            if (holds(n, g)) continue;
            for (int cand = 0; cand < candidate_count(); ++cand) {
              GraspNode next;
              if (successor(n, n.finger[i], g, next, cand) && continuable(next) &&
                  seen.insert(node_key(next)).second)
                next_frontier.push_back(next);
            }
          }
    frontier.swap(next_frontier);
  }
  analysed_ = true;
}

int SequenceModel::initial_candidate_of(const GraspNode& node) const {
  int cand = 0, base = 1;
  for (int i = 0; i < node.count; ++i) {  // fingers ascending, as initial() orders them
    if (node.cell[i] < 0) return -1;
    cand += node.cell[i] * base;
    base *= candidate_count();
  }
  return cand;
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
    const PlanarFace& face = shape.face(fc.faces.front());
    const double s = face.s_lo + 0.5 * (fc.window_lo + fc.window_hi) * (face.s_hi - face.s_lo);
    const Vec2 p = shape.eval(s).p;
    Contact c;
    c.finger = fc.finger;
    c.p_OC = Vec3(p.x(), p.y(), 0.0);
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
    const Vec2 n0 = shape.eval(shape.project(p0)).n, n1 = shape.eval(shape.project(p1)).n;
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
  const std::string key = node_key(a) + "|" + node_key(b);
  auto it = switch_cache_.find(key);
  if (it != switch_cache_.end()) return it->second;
  const Pose& pose = poses_[b.phase].front();
  std::vector<Contact> all = a.contacts();
  for (const Contact& c : b.contacts()) {
    bool seen = false;
    for (const Contact& d : all) seen = seen || d.finger == c.finger;
    if (!seen) all.push_back(c);
  }
  std::vector<FingerState> states;
  bool ok = true;
  for (const Contact& c : all) {
    FingerState st;
    st.finger = c.finger;
    st.in_contact = true;
    const Vec3 tip = pose.position + contact_offset(task_.scene, pose, c.p_OC);
    ok = ok && inverse_kinematics(task_.scene.fingers[static_cast<std::size_t>(c.finger)], task_.scene.dimension,
                                  tip, st.q) == IkStatus::Ok;
    states.push_back(st);
  }
  if (ok) {
    CollisionOptions opt;
    opt.finger_finger = true;
    ok = clearance(task_.scene, pose, states, opt).clearance >= options_.feasibility.min_clearance;
  }
  // The released finger retreats from there: every finger of b clears it by obstacle_clearance
  // (the rule the placement applies, FeasibilityOptions::obstacles).
  CollisionOptions pair_only;
  pair_only.with_object = false;
  for (std::size_t i = 0; ok && i < a.contacts().size(); ++i) {
    const FingerState& released = states[i];
    bool kept = false;
    for (int j = 0; j < b.count; ++j) kept = kept || b.finger[j] == released.finger;
    if (kept) continue;
    for (std::size_t j = 0; ok && j < states.size(); ++j)
      if (j != i)
        ok = clearance(task_.scene, pose, {states[j], released}, pair_only).clearance >=
             options_.feasibility.obstacle_clearance;
  }
  return switch_cache_.emplace(key, ok).first->second;
}

const SequenceModel::NodeInfo& SequenceModel::info(const GraspNode& node) {
  const std::string key = node_key(node);
  auto it = info_cache_.find(key);
  if (it != info_cache_.end()) return it->second;
  NodeInfo ni;
  if (node.phase < 0 || node.phase >= phase_count() || node.count != grasp_size()) {
    ni.why = "not a grasp of the task";
    return info_cache_.emplace(key, ni).first->second;
  }
  const std::vector<Contact> contacts = node.contacts();
  const auto& poses = poses_[node.phase];
  const Eigen::VectorXd& T = task_.phases[node.phase].weights;
  ni.valid = true;
  ni.mu_min = std::numeric_limits<double>::infinity();
  MeasureWorkspace mws;
  for (std::size_t i = 0; i < poses.size() && ni.valid; ++i) {
    FeasibilityOptions opt = options_.feasibility;
    // Force closure does not depend on the pose (the wrenches turn with the object): checked once.
    opt.check_force_closure = opt.check_force_closure && i == 0;
    if (options_.dynamic_holding) opt.object_acceleration = accels_[node.phase][i];
    ++checks_;
    const GraspCheck chk = check_grasp(task_.scene, poses[i], contacts, Eigen::VectorXd(), opt);
    if (!chk.ok()) {
      ni.valid = false;
      ni.why = "at " + std::to_string(poses[i].phi * 180.0 / 3.14159265358979323846) +
               " deg: " + chk.message();
      break;
    }
    Grasp g;
    g.pose = poses[i];
    g.contacts = contacts;
    const EvalStatus st = evaluate_measure(task_.scene, g, T, mws);
    if (!st.ok() || !std::isfinite(mws.mu_T)) {
      ni.valid = false;
      ni.why = st.message();
      break;
    }
    if (i == 0) ni.mu_start = mws.mu_T;
    ni.mu_end = mws.mu_T;
    ni.mu_min = std::min(ni.mu_min, mws.mu_T);
  }
  if (!ni.valid) ni.mu_min = 0.0;
  return info_cache_.emplace(key, ni).first->second;
}

bool SequenceModel::is_transition(const GraspNode& a, const GraspNode& b) const {
  if (b.phase != a.phase + 1 || b.count != grasp_size()) return false;
  if (a.phase == -1) return b.phase == 0;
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

// ---------------------------------------------------------------------------------------------
SequenceStateSpace::SequenceStateSpace(std::shared_ptr<SequenceModel> model) : model_(std::move(model)) {
  setName("RegraspSequence");
  try {
    radius_ = std::max(1e-9, PlanarShape(model_->task().scene.object.shape).bounding_radius());
  } catch (const std::exception&) {
    radius_ = 1.0;
  }
}

unsigned int SequenceStateSpace::getDimension() const {
  // The phase, and per contact the finger and its boundary parameter.
  return static_cast<unsigned int>(1 + 2 * model_->grasp_size());
}

double SequenceStateSpace::getMaximumExtent() const {
  // R = B + 1: beyond every distance between grasps that a regrasp joins (distance()).
  return base_bound() + 1.0;
}

bool SequenceStateSpace::satisfiesBounds(const ob::State* state) const {
  const int p = node(state).phase;
  return p >= -1 && p < model_->phase_count();
}

void SequenceStateSpace::copyState(ob::State* destination, const ob::State* source) const {
  auto* d = destination->as<StateType>();
  const auto* s = source->as<StateType>();
  d->node = s->node;
  d->hint = s->hint;
  d->raw = s->raw;
}

double SequenceStateSpace::base_distance(const GraspNode& a, const GraspNode& b) const {
  double d = std::abs(a.phase - b.phase);
  int common = 0;
  for (int i = 0; i < a.count; ++i)
    for (int j = 0; j < b.count; ++j)
      if (a.finger[i] == b.finger[j]) {
        ++common;
        d += 0.5 * (a.point[i] - b.point[j]).norm() / radius_;
      }
  if (a.count > 0 && b.count > 0) d += 0.25 * (a.count + b.count - 2 * common);
  return d;
}

double SequenceStateSpace::base_bound() const {
  return model_->phase_count() + 1.5 * model_->grasp_size();
}

double SequenceStateSpace::distance(const ob::State* sa, const ob::State* sb) const {
  const GraspNode& a = node(sa);
  const GraspNode& b = node(sb);
  // The base metric: one phase step is 1; a finger present in one assignment only is 0.25 (a
  // regrasp, which swaps one finger, costs 0.5); a common finger's contact moved by the object's
  // bounding radius is 0.5 (the root has no assignment). It is at most base_bound() = B.
  const double d = base_distance(a, b);
  // A raw sample is farther than the range R = B + 1 from every state: RRT* steers toward it.
  if (sa->as<StateType>()->raw || sb->as<StateType>()->raw) return d + 2.0 * getMaximumExtent();
  if (a.same_as(b)) return 0.0;
  // Between grasps the distance says whether one regrasp joins them: within the range when a
  // reaches b (the base metric) or b reaches a (plus 0.1, so that a sample's nearest tree state
  // is a grasp it can be reached from, not one it leads to); beyond the range otherwise, so that
  // RRT* chooses parents and rewires only among grasps that a regrasp joins.
  if (model_->reaches(a, b)) return d;
  if (model_->reaches(b, a)) return d + 0.1;
  return d + getMaximumExtent();
}

bool SequenceStateSpace::equalStates(const ob::State* a, const ob::State* b) const {
  return node(a).same_as(node(b));
}

void SequenceStateSpace::interpolate(const ob::State* from, const ob::State* to, double,
                                     ob::State* state) const {
  const GraspNode& a = node(from);
  const GraspNode& b = node(to);
  const double hint = to->as<StateType>()->hint;
  auto* out = state->as<StateType>();
  out->hint = 0.0;
  out->raw = false;
  out->node = GraspNode();
  out->node.phase = -2;
  SequenceModel& m = *model_;
  if (a.phase == -1) {
    // The initial grasp: the task's initial fingers, or the sample's assignment.
    std::vector<int> fingers = m.task().initial_fingers;
    if (fingers.empty())
      for (int i = 0; i < b.count; ++i) fingers.push_back(b.finger[i]);
    if (static_cast<int>(fingers.size()) != m.grasp_size()) return;
    const int n = m.initial_candidate_count();
    int pick = std::min(n - 1, static_cast<int>(hint * n));
    // A sample with cells (from the continuation analysis) names its initial grasp exactly.
    bool same = static_cast<int>(fingers.size()) == b.count;
    std::sort(fingers.begin(), fingers.end());
    for (int i = 0; same && i < b.count; ++i) same = fingers[static_cast<std::size_t>(i)] == b.finger[i];
    if (same && b.phase == 0 && m.initial_candidate_of(b) >= 0) pick = m.initial_candidate_of(b);
    if (!m.initial(fingers, out->node, pick) || !m.info(out->node).valid) out->node.phase = -2;
    return;
  }
  if (a.phase < 0 || a.phase + 1 >= m.phase_count()) return;
  // Release a finger of `a` that the sample does not hold (any, if it holds them all); regrasp a
  // free finger that the sample holds (any, if none). The hint picks among the candidates.
  std::vector<int> release, regrasp, all_release, all_regrasp;
  for (int i = 0; i < a.count; ++i) {
    all_release.push_back(a.finger[i]);
    if (!holds(b, a.finger[i])) release.push_back(a.finger[i]);
  }
  for (int f = 0; f < m.finger_count(); ++f) {
    if (holds(a, f)) continue;
    all_regrasp.push_back(f);
    if (holds(b, f)) regrasp.push_back(f);
  }
  if (release.empty()) release = all_release;
  if (regrasp.empty()) regrasp = all_regrasp;
  if (release.empty() || regrasp.empty()) return;
  const std::size_t faces = static_cast<std::size_t>(m.candidate_count());
  const std::size_t combos = release.size() * regrasp.size() * faces;
  const std::size_t pick = std::min(combos - 1, static_cast<std::size_t>(hint * static_cast<double>(combos)));
  const int r = release[pick / (regrasp.size() * faces)];
  const int g = regrasp[(pick / faces) % regrasp.size()];
  int cell = static_cast<int>(pick % faces);
  // The regrasping finger goes to the sample's cell for it, when the sample has one.
  for (int i = 0; i < b.count; ++i)
    if (b.finger[i] == g && b.cell[i] >= 0) cell = b.cell[i];
  if (!m.successor(a, r, g, out->node, cell)) out->node.phase = -2;
}

ob::StateSamplerPtr SequenceStateSpace::allocDefaultStateSampler() const {
  return std::make_shared<SequenceStateSampler>(this);
}

ob::State* SequenceStateSpace::allocState() const { return new StateType(); }
void SequenceStateSpace::freeState(ob::State* state) const { delete state->as<StateType>(); }

// ---------------------------------------------------------------------------------------------
SequenceStateSampler::SequenceStateSampler(const SequenceStateSpace* space)
    : ob::StateSampler(space), sequence_space_(space) {}

void SequenceStateSampler::sampleUniform(ob::State* state) {
  sample_in_phase(state, rng_.uniformInt(-1, sequence_space_->model().phase_count() - 1));
}

void SequenceStateSampler::sample_in_phase(ob::State* state, int phase) {
  SequenceModel& m = sequence_space_->model();
  auto* s = state->as<SequenceStateSpace::StateType>();
  GraspNode& n = s->node;
  n = GraspNode();
  n.phase = phase;
  n.count = m.grasp_size();
  // A uniformly random assignment: partial Fisher-Yates over the fingers.
  std::vector<int> fingers(static_cast<std::size_t>(m.finger_count()));
  for (int i = 0; i < m.finger_count(); ++i) fingers[i] = i;
  for (int i = 0; i < n.count; ++i) {
    const int j = rng_.uniformInt(i, m.finger_count() - 1);
    std::swap(fingers[i], fingers[j]);
    n.finger[i] = fingers[i];
  }
  const PlanarShape shape(m.task().scene.object.shape);
  for (int i = 0; i < n.count; ++i) {
    const Vec2 p = shape.eval(rng_.uniformReal(0.0, shape.perimeter())).p;
    n.point[i] = Vec3(p.x(), p.y(), 0.0);
    n.cell[i] = -1;
  }
  sort_node(n);
  s->hint = rng_.uniform01();
  s->raw = true;
  // Informed sampling: after the continuation analysis, a sample of phase p >= 0 is one of the
  // grasps of that phase that lie on a complete sequence (uniformly), so that the tree grows
  // toward grasps with a future; the hint still breaks ties in steering.
  if (m.analysed() && n.phase >= 0) {
    const auto& nodes = m.continuable_nodes(n.phase);
    if (!nodes.empty()) {
      n = nodes[static_cast<std::size_t>(rng_.uniformInt(0, static_cast<int>(nodes.size()) - 1))];
      s->raw = false;
    }
  }
}

void SequenceStateSampler::sampleUniformNear(ob::State* state, const ob::State* near, double) {
  const GraspNode& c = SequenceStateSpace::node(near);
  sample_in_phase(state, std::min(sequence_space_->model().phase_count() - 1, std::max(0, c.phase + 1)));
}

void SequenceStateSampler::sampleGaussian(ob::State* state, const ob::State* mean, double stdDev) {
  sampleUniformNear(state, mean, stdDev);
}

// ---------------------------------------------------------------------------------------------
SequenceValidityChecker::SequenceValidityChecker(const ob::SpaceInformationPtr& si,
                                                 std::shared_ptr<SequenceModel> model)
    : ob::StateValidityChecker(si), model_(std::move(model)) {}

bool SequenceValidityChecker::isValid(const ob::State* state) const {
  const GraspNode& n = SequenceStateSpace::node(state);
  if (n.phase == -1) return n.count == 0;
  if (n.phase < 0) return false;
  return model_->info(n).valid;
}

SequenceMotionValidator::SequenceMotionValidator(const ob::SpaceInformationPtr& si,
                                                 std::shared_ptr<SequenceModel> model)
    : ob::MotionValidator(si), model_(std::move(model)) {}

bool SequenceMotionValidator::checkMotion(const ob::State* s1, const ob::State* s2) const {
  const GraspNode& a = SequenceStateSpace::node(s1);
  const GraspNode& b = SequenceStateSpace::node(s2);
  if (!model_->reaches(a, b)) {
    ++invalid_;
    return false;
  }
  if (!si_->isValid(s2)) {
    ++invalid_;
    return false;
  }
  ++valid_;
  return true;
}

bool SequenceMotionValidator::checkMotion(const ob::State* s1, const ob::State* s2,
                                          std::pair<ob::State*, double>& lastValid) const {
  // A regrasp is instantaneous: it either happens or not, so the last valid state is s1.
  const bool ok = checkMotion(s1, s2);
  if (!ok) {
    if (lastValid.first) si_->copyState(lastValid.first, s1);
    lastValid.second = 0.0;
  }
  return ok;
}

SequenceObjective::SequenceObjective(const ob::SpaceInformationPtr& si, std::shared_ptr<SequenceModel> model)
    : ob::OptimizationObjective(si), model_(std::move(model)) {
  description_ = model_->options().objective == SequenceObjectiveKind::Paper
                     ? "sum of (1 - mu_T) at the initial grasp and every regrasp"
                     : "max of (1 - mu_T) over the motion";
  // See the file comment: no threshold is ever met; the planner stops on its iteration count.
  setCostThreshold(ob::Cost(-std::numeric_limits<double>::infinity()));
}

ob::Cost SequenceObjective::motionCost(const ob::State* s1, const ob::State* s2) const {
  const GraspNode& a = SequenceStateSpace::node(s1);
  const GraspNode& b = SequenceStateSpace::node(s2);
  if (!model_->is_transition(a, b)) return infiniteCost();
  return ob::Cost(model_->edge_cost(b));
}

ob::Cost SequenceObjective::combineCosts(ob::Cost c1, ob::Cost c2) const {
  return ob::Cost(model_->combine(c1.value(), c2.value()));
}

SequenceGoal::SequenceGoal(const ob::SpaceInformationPtr& si, std::shared_ptr<SequenceModel> model)
    : ob::Goal(si), model_(std::move(model)) {}

bool SequenceGoal::isSatisfied(const ob::State* st) const {
  double d = 0.0;
  return isSatisfied(st, &d);
}

bool SequenceGoal::isSatisfied(const ob::State* st, double* distance) const {
  const GraspNode& n = SequenceStateSpace::node(st);
  if (distance) *distance = n.phase < -1 ? std::numeric_limits<double>::infinity()
                                         : static_cast<double>(model_->phase_count() - 1 - n.phase);
  return n.phase == model_->phase_count() - 1 && model_->info(n).valid;
}

void SequenceModel::reject(int phase, const std::string& cause, const std::string& detail) {
  last_failure_ = "phase " + std::to_string(phase) + ": " + detail;
  // The cause without where it happened ("at 35.000000 deg: ", "at pose: ") or its numbers in
  // parentheses, so that equal causes count together.
  std::string c = cause;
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
