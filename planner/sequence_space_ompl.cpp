// The OMPL side of the sequence search: state space, sampler, validity checker, motion validator,
// objective and goal (planner/sequence_space_ompl.hpp).
#include "planner/sequence_space_ompl.hpp"

#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace regrasp::planner {
namespace ob = ompl::base;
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
    if (!b.holds(a.finger[i])) release.push_back(a.finger[i]);
  }
  for (int f = 0; f < m.finger_count(); ++f) {
    if (a.holds(f)) continue;
    all_regrasp.push_back(f);
    if (b.holds(f)) regrasp.push_back(f);
  }
  if (release.empty()) release = all_release;
  if (regrasp.empty()) regrasp = all_regrasp;
  if (release.empty() || regrasp.empty()) return;
  const std::size_t faces = static_cast<std::size_t>(m.candidate_count(a.phase + 1));
  const std::size_t combos = release.size() * regrasp.size() * faces;
  const std::size_t pick = std::min(combos - 1, static_cast<std::size_t>(hint * static_cast<double>(combos)));
  const int r = release[pick / (regrasp.size() * faces)];
  const int g = regrasp[(pick / faces) % regrasp.size()];
  int cell = static_cast<int>(pick % faces);
  // The regrasping finger goes to the sample's cell (and exit switch) for it, when it has one.
  // (its exit choice only when it is a grasp of the next phase).
  const int c = m.successor_candidate_of(b, g);
  if (c >= 0) cell = b.phase == a.phase + 1 && b.sw_in == a.sw_out ? c : c % m.cell_count();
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
  n.sort();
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

}  // namespace regrasp::planner
