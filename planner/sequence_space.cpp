// The sequence model (planner/sequence_space.hpp): the grasps, the switch angles (an even grid
// over a movable switch's range) and the feasibility samples of each phase, which extend beyond
// the switches by the handover half-widths (planner/handover.hpp); the cache keys of grasps and
// regrasps; a grasp's validity across its phase (check_grasp at every sample with the object's
// acceleration, planner/grasp_check.hpp) and its measure mu_T = sigma_min(N_T) / sigma_max(N_T)
// under the phase's T (core/MODEL.md, "The linear model and the measure"); the objective's edge
// costs; and the statistics of rejected candidates. The placements are in
// sequence_space_lattice.cpp, the regrasps in sequence_space_regrasp.cpp and the continuation
// analysis in sequence_space_analysis.cpp.
#include "planner/sequence_space.hpp"
#include "planner/worker_pool_internal.hpp"
#include "planner/sequence_space_internal.hpp"

#include "core/constants.hpp"
#include "core/io/scene_writer.hpp"
#include "core/measure.hpp"
#include "planner/handover.hpp"
#include "planner/schedule.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace regrasp::planner {

using sequence_internal::KeyBytes;
using sequence_internal::append_bits;
using sequence_internal::append_int;
using sequence_internal::append_node;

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
  // Insertion sort by finger (a grasp's fingers are distinct, so the order is the one any sort
  // gives; std::sort here trips GCC 12's -Warray-bounds on the 6-element array).
  for (int i = 1; i < count; ++i)
    for (int j = i; j > 0 && finger[order[j]] < finger[order[j - 1]]; --j) std::swap(order[j], order[j - 1]);
  GraspNode s = *this;
  for (int i = 0; i < count; ++i) {
    s.finger[i] = finger[order[i]];
    s.point[i] = point[order[i]];
    s.cell[i] = cell[order[i]];
  }
  *this = s;
}

// ---------------------------------------------------------------------------------------------
SequenceModel::~SequenceModel() = default;

SequenceModel::SequenceModel(const Task& task, SequenceOptions options, PlaceContacts place)
    : task_(task), options_(std::move(options)), place_(std::move(place)) {
  for (const Finger& f : task_.scene.fingers)
    if (f.elbow_auto)
      throw std::invalid_argument("sequence model: finger \"" + f.name +
                                  "\" has \"elbow\": \"auto\"; plan_task chooses it (elbow_assignments, with_elbows)");
  if (!place_) place_ = [](const OptimizeRequest& r) { return optimize_contacts(r); };
  using Placer = OptimizeResult (*)(const OptimizeRequest&);
  const Placer* target = place_.target<Placer>();
  lattice_ = target && *target == &place_at_cell_centres && task_.scene.dimension == 2;
  if (task_.scene.dimension == 2) {
    face_names_ = face_names(task_.scene.object.shape, 2);
    face_count_ = std::max<int>(1, static_cast<int>(face_names_.size()));
    build_cell_points();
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
  ps.lead = std::min(lead, ps.from);
  ps.tail = std::max(tail, ps.to);
  if (lead < ps.from) add(lead, ps.from, true);
  ps.i_start = static_cast<int>(ps.poses.size()) - (ps.poses.empty() ? 0 : 1);
  add(ps.from, ps.to, ps.poses.empty());
  ps.i_end = static_cast<int>(ps.poses.size()) - 1;
  if (tail > ps.to) add(ps.to, tail, false);
  // What a shared placement's key says of its phase (share()): the angles, and T with them.
  KeyBytes angles, weights;
  for (const double v : {ps.lead, ps.from, ps.to, ps.tail}) append_bits(angles, v);
  const Eigen::VectorXd& T = task_.phases[static_cast<std::size_t>(phase)].weights;
  append_int(weights, static_cast<int>(T.size()));
  for (Eigen::Index i = 0; i < T.size(); ++i) append_bits(weights, T[i]);
  ps.angles_key = angles.str();
  ps.phase_key = weights.str() + ps.angles_key;
  return samples_.emplace(key, std::move(ps)).first->second;
}

std::shared_ptr<SharedPlacements> make_shared_placements() { return std::make_shared<SharedPlacements>(); }

const std::string& SequenceModel::samples_signature(int phase, int sw_in, int sw_out) {
  return samples(phase, sw_in, sw_out).angles_key;
}

const std::string& SequenceModel::phase_signature(int phase, int sw_in, int sw_out) {
  return samples(phase, sw_in, sw_out).phase_key;
}

std::string SequenceModel::shared_context() const {
  // The scene as its file says it but for the elbows (a placement reads only its own fingers',
  // which its key names), then the motion, the lattice and the feasibility options (everything a
  // placement reads besides its phase).
  io::Json scene = io::scene_to_json(task_.scene);
  if (scene.contains("hand") && scene["hand"].contains("fingers"))
    for (io::Json& f : scene["hand"]["fingers"]) f.erase("elbow");
  std::string c = scene.dump();
  const Motion& m = task_.motion;
  const FeasibilityOptions& f = options_.feasibility;
  for (const double v : {m.start.position.x(), m.start.position.y(), m.start.position.z(), m.start.phi, m.rotate,
                         m.duration, m.axis.x(), m.axis.y(), m.axis.z(), options_.check_step,
                         options_.placement_holding_margin, f.f_min, f.holding_margin, f.min_epsilon, f.min_clearance,
                         f.obstacle_clearance, f.servo_frequency, f.min_stiffness_ratio, f.squeeze_margin,
                         f.friction_margin, f.mass_margin})
    sequence_internal::append_bits(c, v);
  for (const int v : {options_.face_windows, options_.optimizer_starts, options_.optimizer_samples,
                      static_cast<int>(options_.dynamic_holding), static_cast<int>(f.check_collisions),
                      static_cast<int>(f.check_force_closure), static_cast<int>(f.measure),
                      static_cast<int>(f.obstacles.size()), static_cast<int>(lattice_)})
    append_int(c, v);
  return c;
}

void SequenceModel::share(std::shared_ptr<SharedPlacements> store) {
  if (!store) {
    shared_.reset();
    return;
  }
  if (!lattice_) throw std::logic_error("SequenceModel::share: only lattice models share placements");
  const std::string context = shared_context();
  if (store->context.empty()) store->context = context;  // the first model to share it
  if (store->context != context)
    throw std::logic_error("SequenceModel::share: the store holds placements of another scene, motion or options");
  shared_ = std::move(store);
}

void SequenceModel::node_key(const GraspNode& n, KeyBytes& key) const { append_node(key, n); }

void SequenceModel::state_key(const GraspNode& n, KeyBytes& key) const {
  append_node(key, n);
  if (n.released >= 0) {
    append_int(key, -3);
    append_int(key, n.released);
    for (int d = 0; d < 3; ++d) append_bits(key, n.released_point[d]);
  }
}

void SequenceModel::pair_key(const GraspNode& a, const GraspNode& b, KeyBytes& key) const {
  append_node(key, a);
  append_int(key, -4);
  append_node(key, b);
}

const SequenceModel::NodeInfo& SequenceModel::info(const GraspNode& node) { return info(node, false); }

const SequenceModel::NodeInfo& SequenceModel::info(const GraspNode& node, bool placed) {
  KeyBytes key;
  node_key(node, key);
  if (const NodeInfo* known = info_cache_.find(key.view())) return *known;
  NodeInfo ni;
  if (node.phase < 0 || node.phase >= phase_count() || node.count != grasp_size() || node.sw_in < 0 ||
      node.sw_in >= switch_choices(node.phase) || node.sw_out < 0 || node.sw_out >= exit_choices(node.phase)) {
    ni.why = "not a grasp of the task";
    return *info_cache_.try_emplace(key.view(), ni).first;
  }
  if (!checker_) checker_ = std::make_unique<GraspChecker>(task_.scene);
  return *info_cache_.try_emplace(key.view(), evaluate_info(node, samples(node), *checker_, checks_, placed)).first;
}

SequenceModel::NodeInfo SequenceModel::evaluate_info(const GraspNode& node, const PhaseSamples& ps,
                                                     GraspChecker& checker, int& checks, bool placed) const {
  NodeInfo ni;
  const std::vector<Contact> contacts = node.contacts();
  const Eigen::VectorXd& T = task_.phases[static_cast<std::size_t>(node.phase)].weights;
  ni.valid = true;
  ni.mu_min = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < ps.poses.size() && ni.valid; ++i) {
    FeasibilityOptions opt = options_.feasibility;
    // Force closure does not depend on the pose (the wrenches turn with the object): checked once.
    opt.check_force_closure = opt.check_force_closure && i == 0 && !placed;
    opt.check_collisions = opt.check_collisions && !placed;
    opt.stop_at_first_failure = true;  // only the verdict and its cause are kept
    if (options_.dynamic_holding) opt.object_acceleration = ps.accels[i];
    const int idx = static_cast<int>(i);
    // mu_T inside the phase (not in a handover window, which checks holding only), from the
    // same evaluation as the check's.
    const bool measured = idx >= ps.i_start && idx <= ps.i_end;
    ++checks;
    const GraspCheck chk = checker.check(ps.poses[i], contacts, measured ? T : Eigen::VectorXd(), opt);
    if (!chk.ok() || (measured && !std::isfinite(chk.mu_T))) {
      ni.valid = false;
      ni.why = "at " + std::to_string(ps.poses[i].phi * 180.0 / kPi) + " deg: " +
               (chk.ok() ? std::string("mu_T is not finite") : chk.message());
      break;
    }
    if (!measured) continue;
    if (idx == ps.i_start) ni.mu_start = chk.mu_T;
    if (idx == ps.i_end) ni.mu_end = chk.mu_T;
    ni.mu_min = std::min(ni.mu_min, chk.mu_T);
  }
  if (!ni.valid) ni.mu_min = 0.0;
  return ni;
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
