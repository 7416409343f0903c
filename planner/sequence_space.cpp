// The sequence state space, its sampler, validity checker, motion validator, objective and goal.
#include "planner/sequence_space_ompl.hpp"

#include "core/collision.hpp"
#include "core/measure.hpp"
#include "core/shape.hpp"
#include "planner/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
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

bool SequenceModel::place(int phase, const std::vector<Contact>& fixed, const std::vector<int>& free,
                          GraspNode& out, const std::vector<Contact>& releasing, int candidate) {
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
  int digits = candidate;  // several free fingers: one whole face each, candidate in base F
  for (int f : free) {
    FreeContact fc;
    fc.finger = f;
    if (free.size() > 1 && candidate >= 0) {
      fc.faces.push_back(face_names_[static_cast<std::size_t>(digits % face_count_)]);
      digits /= face_count_;
    } else if (candidate >= 0 && candidate < candidate_count()) {
      const int w = options_.face_windows;
      fc.faces.push_back(face_names_[static_cast<std::size_t>(candidate / w)]);
      fc.window_lo = static_cast<double>(candidate % w) / w;
      fc.window_hi = static_cast<double>(candidate % w + 1) / w;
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
    }
    sort_node(node);
    ok = info(node).valid;
    if (!ok) last_failure_ = "phase " + std::to_string(phase) + ": " + info(node).why;
  } else {
    last_failure_ = "phase " + std::to_string(phase) + ": " + r.message;
  }
  if (ok) deepest_ = std::max(deepest_, phase);
  placement_cache_.emplace(key, std::make_pair(ok, node));
  out = node;
  return ok;
}

bool SequenceModel::initial(const std::vector<int>& fingers, GraspNode& out, int candidate) {
  std::vector<int> f = fingers;
  std::sort(f.begin(), f.end());
  return place(0, {}, f, out, {}, candidate);
}

int SequenceModel::initial_candidate_count() const {
  int n = 1;
  for (int i = 0; i < grasp_size(); ++i) n *= face_count_;
  return n;
}

bool SequenceModel::successor(const GraspNode& from, int release, int regrasp, GraspNode& out, int candidate) {
  if (from.phase < 0 || from.phase + 1 >= phase_count()) return false;
  if (!holds(from, release) || holds(from, regrasp)) return false;
  std::vector<Contact> fixed, releasing;
  for (const Contact& c : from.contacts()) (c.finger != release ? fixed : releasing).push_back(c);
  if (!place(from.phase + 1, fixed, {regrasp}, out, releasing, candidate)) return false;
  if (forbidden(from, out)) {
    last_failure_ = "phase " + std::to_string(out.phase) + ": no collision-free transit for this regrasp";
    return false;
  }
  if (!switch_clear(from, out)) {
    last_failure_ = "phase " + std::to_string(out.phase) + ": at the switch the regrasping finger \"" +
                    task_.scene.fingers[static_cast<std::size_t>(regrasp)].name + "\" collides with the releasing finger \"" +
                    task_.scene.fingers[static_cast<std::size_t>(release)].name + "\"";
    return false;
  }
  return true;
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
  return model_->phase_count() + 1.0 + model_->grasp_size() * 1.5;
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
}

double SequenceStateSpace::distance(const ob::State* sa, const ob::State* sb) const {
  const GraspNode& a = node(sa);
  const GraspNode& b = node(sb);
  // Weights: one phase step is 1; a finger present in one assignment only is 0.5 (so a regrasp,
  // which swaps one finger, costs 1 in assignment too); a common finger's contact moved by the
  // object's bounding radius is 0.5. Symmetric, zero exactly for equal grasps.
  double d = std::abs(a.phase - b.phase);
  int common = 0;
  for (int i = 0; i < a.count; ++i)
    for (int j = 0; j < b.count; ++j)
      if (a.finger[i] == b.finger[j]) {
        ++common;
        d += 0.5 * (a.point[i] - b.point[j]).norm() / radius_;
      }
  // The root has no assignment: samples of phase -1 are then nearest to it, which gives the
  // initial grasp its share of the extensions.
  if (a.count > 0 && b.count > 0) d += 0.5 * (a.count + b.count - 2 * common);
  return d;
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
    const int pick = std::min(n - 1, static_cast<int>(hint * n));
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
  const int face = static_cast<int>(pick % faces);
  if (!m.successor(a, r, g, out->node, face)) out->node.phase = -2;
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
  SequenceModel& m = sequence_space_->model();
  auto* s = state->as<SequenceStateSpace::StateType>();
  GraspNode& n = s->node;
  n = GraspNode();
  n.phase = rng_.uniformInt(-1, m.phase_count() - 1);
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
  }
  sort_node(n);
  s->hint = rng_.uniform01();
}

void SequenceStateSampler::sampleUniformNear(ob::State* state, const ob::State* near, double) {
  sampleUniform(state);
  const GraspNode& c = SequenceStateSpace::node(near);
  auto& n = state->as<SequenceStateSpace::StateType>()->node;
  n.phase = std::min(sequence_space_->model().phase_count() - 1, std::max(0, c.phase + 1));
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
  if (!model_->is_transition(a, b) || model_->forbidden(a, b) || !model_->switch_clear(a, b)) {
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

}  // namespace regrasp::planner
