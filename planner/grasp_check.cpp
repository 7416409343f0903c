// Whole-grasp feasibility (MODEL.md "Feasibility", paper section IV-B). A grasp that cannot be
// evaluated (bad contacts, IK, singular J / W / M_sys) stops there; then joint limits, holding,
// force closure, clearance, servo stability and torque limits are all computed, even after one
// fails, so that the contact optimiser gets every constraint value from one call (unless
// FeasibilityOptions::stop_at_first_failure); `failure` is the first failing one in that order.
// Touching (clearance 0) passes with the default min_clearance 0.
#include "planner/grasp_check.hpp"

#include "core/stiffness.hpp"

#include "core/collision.hpp"
#include "core/contact.hpp"
#include "core/holding.hpp"
#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace regrasp::planner {

const char* failure_name(GraspFailure failure) {
  switch (failure) {
    case GraspFailure::None: return "none";
    case GraspFailure::BadGrasp: return "bad_grasp";
    case GraspFailure::Unreachable: return "unreachable";
    case GraspFailure::JointLimit: return "joint_limit";
    case GraspFailure::Singular: return "singular";
    case GraspFailure::NotHolding: return "not_holding";
    case GraspFailure::NotForceClosure: return "not_force_closure";
    case GraspFailure::Collision: return "collision";
    case GraspFailure::TorqueLimit: return "torque_limit";
    case GraspFailure::Unstable: return "unstable";
  }
  return "unknown";
}

std::string GraspCheck::message() const {
  const std::string where = contact >= 0 ? " (contact " + std::to_string(contact) + ")" : "";
  switch (failure) {
    case GraspFailure::None: return "feasible";
    case GraspFailure::BadGrasp: return "invalid grasp: unknown finger, finger used twice or wrong contact count" + where;
    case GraspFailure::Unreachable: return "contact point unreachable by its finger" + where;
    case GraspFailure::JointLimit: return "joint limit violated" + where;
    case GraspFailure::Singular: return "singular grasp: J, W or M_sys is rank deficient" + where;
    case GraspFailure::NotHolding:
      return "no internal force keeps every contact force inside its friction cone (best margin " +
             std::to_string(holding_margin) + " N)" + where;
    case GraspFailure::NotForceClosure:
      return "not force closure (Ferrari-Canny epsilon " + std::to_string(epsilon) + ")";
    case GraspFailure::Collision:
      return "finger links collide (clearance " + std::to_string(clearance) + " m)" + where;
    case GraspFailure::TorqueLimit: return "joint torque limit exceeded" + where;
    case GraspFailure::Unstable:
      return "grasp not stiff enough under the joint servos (stiffness ratio " + std::to_string(stiffness_ratio) + ")";
  }
  return "unknown failure";
}

struct GraspChecker::Shapes {
  std::optional<PlanarShape> planar;
  std::optional<SpatialShape> spatial;
};

GraspChecker::GraspChecker(const Scene& scene)
    : scene_(scene), ws_(std::make_unique<MeasureWorkspace>()), shapes_(std::make_unique<Shapes>()) {
  if (scene.dimension == 2)
    shapes_->planar.emplace(scene.object.shape);
  else
    shapes_->spatial.emplace(scene.object.shape);
}

GraspChecker::~GraspChecker() = default;

const PlanarShape* GraspChecker::planar_shape() const { return shapes_->planar ? &*shapes_->planar : nullptr; }

Vec3 GraspChecker::normal_at(const Vec3& p_OC) const {
  if (shapes_->planar) {
    const Vec2 n = shapes_->planar->normal_at(p_OC.head<2>());
    return Vec3(n.x(), n.y(), 0.0);
  }
  return shapes_->spatial->normal_at(p_OC);
}

namespace {

GraspFailure failure_of(EvalCode code) {
  switch (code) {
    case EvalCode::Ok: return GraspFailure::None;
    case EvalCode::BadGrasp: return GraspFailure::BadGrasp;
    case EvalCode::Unreachable: return GraspFailure::Unreachable;
    case EvalCode::SingularJacobian:
    case EvalCode::DegenerateGrasp:
    case EvalCode::SingularSystem:
    case EvalCode::NoTimeScale: return GraspFailure::Singular;
  }
  return GraspFailure::BadGrasp;
}

// Holding (eq. 4) and force closure at the evaluated grasp in `sys`.
ContactConditions contact_conditions(const Scene& scene, const Workspace& sys,
                                     const Eigen::MatrixXd& normals_U,
                                     const FeasibilityOptions& options) {
  ContactConditions cc;
  cc.valid = true;
  const int c = sys.c, k = sys.k;
  // The forces a plan uses (core/holding.hpp); holding asks that the LP's best reaches the margin.
  const HoldingForces h = holding_forces(sys, options.object_acceleration, normals_U, scene.object.friction,
                                         options.force_margins(), options.f_min);
  cc.holding_margin = h.best.margin;
  cc.lambda = h.finite() ? h.lambda : h.best.lambda;
  cc.contact_forces = h.finite() ? h.f_C : h.best.f_C;
  if (!(h.best.margin >= options.holding_margin)) {
    cc.failure = GraspFailure::NotHolding;
    cc.contact = h.best.limiting_contact;
  }
  if (options.check_force_closure && !(options.stop_at_first_failure && cc.failure != GraspFailure::None)) {
    Eigen::MatrixXd points(c, k);
    for (int i = 0; i < k; ++i) points.col(i) = sys.a[static_cast<std::size_t>(i)].head(c);
    ForceClosureOptions fo;
    fo.mu = scene.object.friction;  // a property of the grasp: the nominal cones (MODEL.md)
    fo.characteristic_length = characteristic_length(scene.object.shape, scene.dimension);
    const ForceClosureResult fc = force_closure(points, normals_U, fo);
    cc.epsilon = fc.epsilon;
    if (cc.failure == GraspFailure::None && !(fc.force_closure() && fc.epsilon >= options.min_epsilon))
      cc.failure = GraspFailure::NotForceClosure;
  }
  return cc;
}

}  // namespace

GraspCheck GraspChecker::check(const Pose& pose, const std::vector<Contact>& contacts,
                               const Eigen::VectorXd& weights, const FeasibilityOptions& options,
                               ContactConditions* cache) {
  GraspCheck r;
  const Scene& scene = scene_;
  const Grasp grasp{pose, contacts};
  if (weights.size() != 0 && weights.size() != scene.pose_dim()) {
    r.failure = GraspFailure::BadGrasp;
    return r;
  }
  const EvalStatus st = weights.size() != 0 ? evaluate_measure(scene, grasp, weights, *ws_, false, options.measure)
                                            : evaluate_dynamics(scene, grasp, ws_->sys, false);
  if (!st.ok()) {
    r.failure = failure_of(st.code);
    r.contact = st.contact;
    return r;
  }
  r.evaluable = true;
  const Workspace& sys = ws_->sys;
  const int c = sys.c, k = sys.k, n = sys.n;
  if (weights.size() != 0) r.mu_T = ws_->mu_T;
  auto first = [&r](GraspFailure f, int contact) {
    if (r.failure == GraspFailure::None) {
      r.failure = f;
      r.contact = contact;
    }
  };
  const auto done = [&r, &options] { return options.stop_at_first_failure && r.failure != GraspFailure::None; };

  // Joint limits.
  r.q.resize(k, c);
  for (int i = 0; i < k; ++i) {
    const auto s = static_cast<std::size_t>(i);
    const Finger& finger = scene.fingers[static_cast<std::size_t>(contacts[s].finger)];
    for (int j = 0; j < c; ++j) {
      const double q = sys.q[s][j];
      r.q(i, j) = q;
      if (!finger.joint_limits.empty()) {
        const JointLimit& lim = finger.joint_limits[static_cast<std::size_t>(j)];
        if (q < lim.lo || q > lim.hi) first(GraspFailure::JointLimit, i);
      }
    }
  }

  if (done()) return r;

  // Holding and force closure (cached per orientation when asked).
  ContactConditions computed;
  const ContactConditions* cc = cache && cache->valid ? cache : nullptr;
  if (!cc) {
    Eigen::MatrixXd normals(c, k);
    for (int i = 0; i < k; ++i) {
      const Vec3 n_O = normal_at(contacts[static_cast<std::size_t>(i)].p_OC);
      const Vec3 n_U = pose.R * n_O;  // planar: R is the rotation about z by phi, n_O.z() = 0
      normals.col(i) = n_U.head(c);
    }
    computed = contact_conditions(scene, sys, normals, options);
    // Cached only when complete (force closure is skipped after a holding failure when stopping
    // at the first failure).
    if (cache && !options.stop_at_first_failure) *cache = computed;
    cc = &computed;
  }
  r.holding_margin = cc->holding_margin;
  r.lambda = cc->lambda;
  r.contact_forces = cc->contact_forces;
  r.epsilon = cc->epsilon;
  if (cc->failure != GraspFailure::None) first(cc->failure, cc->contact);
  if (done()) return r;

  // Collision clearance of the contacting fingers' links (object and finger-finger).
  r.clearance = std::numeric_limits<double>::infinity();
  if (options.check_collisions) {
    std::vector<FingerState> states(static_cast<std::size_t>(k));
    for (int i = 0; i < k; ++i) {
      const auto s = static_cast<std::size_t>(i);
      states[s].finger = contacts[s].finger;
      states[s].q = sys.q[s];
      states[s].in_contact = true;
    }
    CollisionOptions with_object;
    with_object.planar_shape = planar_shape();
    const ClearanceResult cr = clearance(scene, pose, states, with_object);
    r.clearance = cr.clearance - options.min_clearance;
    int worst = cr.state_a;
    // Link-link clearance to each obstacle finger, measured against its own threshold; the
    // reported clearance is the smallest excess over the threshold that applies.
    CollisionOptions pair_only;
    pair_only.with_object = false;
    pair_only.planar_shape = with_object.planar_shape;
    for (const FingerState& obstacle : options.obstacles)
      for (std::size_t s = 0; s < states.size(); ++s) {
        const double c = clearance(scene, pose, {states[s], obstacle}, pair_only).clearance - options.obstacle_clearance;
        if (c < r.clearance) {
          r.clearance = c;
          worst = static_cast<int>(s);
        }
      }
    r.clearance += options.min_clearance;
    if (r.clearance < options.min_clearance) first(GraspFailure::Collision, worst);
  }
  if (done()) return r;

  // Stability under the joint servos, with the forces a plan would use.
  if (options.servo_frequency > 0.0 && scene.dimension == 2) {
    const GraspStiffness gs =
        cc->contact_forces.size() == c * k && cc->contact_forces.allFinite()
            ? grasp_stiffness(scene, pose, contacts, cc->contact_forces, options.servo_frequency)
            : GraspStiffness{};
    r.stiffness_ratio = gs.evaluable ? gs.ratio : 0.0;
    if (!gs.evaluable || !(gs.ratio >= options.min_stiffness_ratio)) first(GraspFailure::Unstable, -1);
  }
  if (done()) return r;

  // Torques: tau = M_sys [xdd; lambda] + g_sys (eq. 6 at rest).
  Eigen::VectorXd state = Eigen::VectorXd::Zero(sys.nj);
  if (options.object_acceleration.size() == n) state.head(n) = options.object_acceleration;
  if (r.lambda.size() == sys.nj - n) state.tail(sys.nj - n) = r.lambda;
  r.tau = sys.M_sys * state + sys.g_sys;
  for (int i = 0; i < k; ++i) {
    const Finger& finger = scene.fingers[static_cast<std::size_t>(contacts[static_cast<std::size_t>(i)].finger)];
    if (finger.torque_limits.empty()) continue;
    for (int j = 0; j < c; ++j)
      if (std::abs(r.tau[c * i + j]) > finger.torque_limits[static_cast<std::size_t>(j)])
        first(GraspFailure::TorqueLimit, i);
  }
  return r;
}

GraspCheck check_grasp(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                       const Eigen::VectorXd& weights, const FeasibilityOptions& options) {
  GraspChecker checker(scene);
  return checker.check(pose, contacts, weights, options);
}

}  // namespace regrasp::planner
