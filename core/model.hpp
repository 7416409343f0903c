// Immutable descriptions of the hand, the object and a grasp (the "Model" half of the
// Model/Workspace split). Conventions: core/MODEL.md.
//
// Planar scenes (dimension 2): x_O = [x, y, phi] in R^3, fingers have 2 revolute joints.
// Spatial scenes (dimension 3): x_O = [p; phi] in R^6 with phi a rotation vector in U,
// fingers have 3 revolute joints.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

namespace regrasp {

// Compile-time bounds on every matrix of an evaluation, so that the workspace lives in fixed
// storage and evaluating mu_T never touches the heap.
inline constexpr int kMaxPoseDim = 6;   // dim x_O
inline constexpr int kMaxContacts = 6;  // fingers in contact at once
inline constexpr int kMaxFingerDofs = 3;
inline constexpr int kMaxJoints = kMaxContacts * kMaxFingerDofs;

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

// Planar link: length l, mass m, inertia I about its own mass centre, mass centre at `com`*l.
struct PlanarLink {
  double length = 1.0;
  double mass = 1.0;
  double inertia = 1.0;
  double com = 0.5;
};

// Spatial joint: link i's frame is link (i-1)'s frame translated by `origin` and rotated by q_i
// about the unit `axis`, both in the parent frame (URDF with a zero origin rotation).
struct SpatialJoint {
  Vec3 origin = Vec3::Zero();
  Vec3 axis = Vec3::UnitZ();
};

// Spatial link: mass, centre of mass and inertia (about the com) in the link's own frame.
struct SpatialLink {
  double mass = 1.0;
  Vec3 com = Vec3::Zero();
  Mat3 inertia = Mat3::Identity();
};

struct JointLimit {
  double lo = 0.0;
  double hi = 0.0;
};

// One finger: a serial chain of revolute joints ending in a point fingertip.
//
// Both kinds are stored as the same spatial chain (base_position, base_rotation, joints, links,
// tip); a planar finger's chain is derived from its planar description by
// make_planar_chain(): joints about z, link i along its own x axis, so q1 is link 1's angle from
// the base x axis and q2 link 2's angle relative to link 1 (MODEL.md).
struct Finger {
  std::string name;
  int dofs() const { return static_cast<int>(joints.size()); }
  // Planar description (dimension 2).
  Vec2 base = Vec2::Zero();
  double base_angle = 0.0;
  std::vector<PlanarLink> planar_links;  // 2 entries
  int elbow = 1;                          // sign of q2: the IK branch
  // The chain (spatial fingers give it directly).
  Vec3 base_position = Vec3::Zero();
  Quat base_rotation = Quat::Identity();
  std::vector<SpatialJoint> joints;  // 3 entries
  std::vector<SpatialLink> links;    // 3 entries
  Vec3 tip = Vec3::Zero();           // fingertip in the last link's frame
  Eigen::Vector3d q_seed = Eigen::Vector3d::Zero();
  // Both.
  std::vector<JointLimit> joint_limits;  // empty: unlimited
  std::vector<double> torque_limits;     // empty: unlimited
  double link_radius = 0.0;              // capsule radius of the links for collision checks
};

// Fills the chain of a planar finger from base, base_angle and planar_links.
void make_planar_chain(Finger& finger);

enum class ShapeType { Box, Circle, Polygon, Cylinder, Sphere };

// Geometry of the object as given in the file; boundary maps live in core/shape.hpp.
struct ShapeSpec {
  ShapeType type = ShapeType::Box;
  Eigen::Vector3d size = Eigen::Vector3d::Ones();  // box: planar [w, h] (z unused), spatial [x, y, z]
  double radius = 0.0;                              // circle, cylinder, sphere
  double height = 0.0;                              // cylinder, along O's z axis
  std::vector<Vec2> vertices;                       // polygon, counter-clockwise
};

struct Object {
  double mass = 1.0;
  double inertia_planar = 1.0;      // planar: scalar about the mass centre
  Mat3 inertia = Mat3::Identity();  // spatial: 3x3 in O
  ShapeSpec shape;
  double friction = 0.5;
};

// Hand, object and scene-wide settings shared by grasp and task files.
struct Scene {
  int dimension = 2;
  Vec3 gravity = Vec3(0.0, -9.81, 0.0);  // planar uses the first two components
  std::vector<Finger> fingers;
  Object object;
  Eigen::VectorXd weights;              // diagonal of T, size pose_dim()
  Vec3 output_point = Vec3::Zero();     // r_p, body-fixed (planar uses x, y)

  int pose_dim() const { return dimension == 2 ? 3 : 6; }
  int contact_dim() const { return dimension; }  // force components per point contact
  int finger_index(const std::string& name) const;
};

// Object pose. Planar: position (x, y), angle phi. Spatial: position and rotation R_UO.
struct Pose {
  Vec3 position = Vec3::Zero();
  double phi = 0.0;               // planar
  Mat3 R = Mat3::Identity();      // spatial (planar: rotation about z by phi, kept in sync)

  static Pose planar(double x, double y, double phi);
  static Pose spatial(const Vec3& p, const Quat& q);
  // x_O <- x_O (+) dx: positions add, rotations compose as R <- exp([dphi]x) R (MODEL.md).
  Pose perturbed(const Eigen::Ref<const Eigen::VectorXd>& dx, int dimension) const;
};

struct Contact {
  int finger = -1;            // index into Scene::fingers
  Vec3 p_OC = Vec3::Zero();   // body-fixed contact point (planar uses x, y)
};

struct Grasp {
  Pose pose;
  std::vector<Contact> contacts;
};

// A regrasp task (FORMATS.md, task file).
struct Motion {
  Pose start;
  double rotate = 0.0;    // signed rotation about the mass centre (rad, CCW > 0); file: rotate_deg
  Vec3 axis = Vec3::UnitZ();  // spatial rotation axis in U (planar: z)
  double duration = 1.0;  // s
};

struct Phase {
  double from = 0.0;         // object angle at which the phase starts (rad, unsigned: rotated
                             // since the start); file: from_deg
  // Movable switch: from_deg given as a range [lo, hi]; the planner chooses `from` in it. Equal
  // to `from` when the switch is fixed.
  double from_lo = 0.0;
  double from_hi = 0.0;
  bool movable() const { return from_hi > from_lo; }
  Eigen::VectorXd weights;   // T for the phase
};

// Cone margin (N) a plan's contact forces keep (PlannerSettings::squeeze_margin), inside the
// friction cone narrowed by the friction margin, at the worst load of the mass margin: a floor
// that keeps every holding contact loaded. Unless the task sets it, it scales with the load:
// kDefaultSqueezeWeightFraction of the object's weight m |g|, and at least kDefaultSqueezeMargin
// newtons (default_squeeze_margin). A fixed 1 N left a contact of a 3 kg polygon at 3 N, which
// joint torque noise of 2 % unloads; the margins that scale with the uncertainty of the model are
// the two fractions below.
inline constexpr double kDefaultSqueezeMargin = 1.0;
inline constexpr double kDefaultSqueezeWeightFraction = 0.1;
// Planned contact forces stay inside the cone of mu (1 - friction_margin) (PlannerSettings).
inline constexpr double kDefaultFrictionMargin = 0.25;
// Holding stays feasible, with the plan's internal force, for the object's mass and inertia each
// scaled by any factor in [1 - mass_margin, 1 + mass_margin] (PlannerSettings).
inline constexpr double kDefaultMassMargin = 0.15;

// The margins the holding forces of a plan keep (core/MODEL.md "Robust holding"): contact forces
// f_C = W# (S (M_O x_O'' + g_O)) + E lambda with one internal force lambda for every load scale
// S = diag(s_m (translation), s_I (rotation)), s_m, s_I in {1 - mass, 1 + mass} and 1, inside the
// cones of mu (1 - friction) with at least `squeeze` newtons of cone margin.
struct ForceMargins {
  double squeeze = kDefaultSqueezeMargin;  // N
  double friction = kDefaultFrictionMargin;  // fraction of mu, in [0, 1)
  double mass = kDefaultMassMargin;          // fraction of the mass and of the inertia, in [0, 1)
};
// Handover window length (s) by default (PlannerSettings::handover_time).
inline constexpr double kDefaultHandoverTime = 0.1;

// What the sequence search optimises (the task file's planner.objective, core/io/FORMATS.md):
//   Paper  "paper":  the sum of mu_T at the initial grasp and at every regrasp, each under its
//                    phase's T (the paper's choice);
//   MinMu  "min_mu": the smallest mu_T over the whole motion.
enum class Objective { Paper, MinMu };

// The file's name of an objective, and the objective of a name (std::nullopt for any other).
const char* objective_name(Objective objective);
std::optional<Objective> objective_from_name(const std::string& name);

// Which mu_T (core/measure.hpp): the paper's, eq. (19), or the time-normalised one (block k of
// N scaled by tau^(2k), tau the grasp's characteristic time; MODEL.md). "raw" and
// "time_normalised" are the names files use; these two are the only conversions.
enum class MeasureScale { Raw, TimeNormalised };
const char* measure_scale_name(MeasureScale scale);
std::optional<MeasureScale> measure_scale_from_name(const std::string& name);

struct PlannerSettings {
  unsigned seed = 1;
  double time_limit = 60.0;  // s, wall-clock safeguard: reaching it is an error, never a different plan
  int iterations = 0;        // 0: planner default (iteration-based termination when > 0)
  double sample_rate = 100.0;  // Hz
  Objective objective = Objective::Paper;
  // The mu_T that the search, the contact optimiser and the objective use (the plan reports both).
  MeasureScale measure = MeasureScale::Raw;
  // The search's contact lattice: each face of the object split into this many cells; the
  // search picks cells, the contact optimiser places each contact within its cell.
  int cells_per_face = 12;
  // Every regrasp must raise mu_T (after, under the new phase's T, above before, under the old).
  // Off by default: the paper observes it on the baton, it is not a physical requirement.
  bool require_improvement = false;
  // Handover window (s): a regrasp is an interval of about this length centred on the switch, in
  // which the regrasping finger arrives and loads, the internal force moves from the outgoing
  // grasp's to the incoming grasp's and the releasing finger unloads and leaves
  // (planner/handover.hpp). 0: instantaneous regrasps.
  double handover_time = kDefaultHandoverTime;
  // Regrasps the planner may insert inside a phase (same T) when the given switches admit no
  // sequence.
  int max_extra_regrasps = 2;
  // Joint servos the plan will be executed with (rad/s, 0: not modelled): every grasp must stay
  // statically stable under joint PD of this natural frequency (core/stiffness.hpp), keeping at
  // least min_stiffness_ratio of the servos' own stiffness. The physics replay uses it as its
  // default tracking frequency.
  double servo_frequency = 0.0;
  double min_stiffness_ratio = 0.25;
  // Cone margin (N) of the plan's contact forces: the internal force is the smallest squeeze that
  // reaches it (planner/schedule.hpp), in the narrowed cones at the worst load (ForceMargins).
  // Unset: default_squeeze_margin of the task's object (squeeze_margin(const Task&)).
  std::optional<double> squeeze_margin;
  // Uncertainty the plan's holding forces are robust to (ForceMargins): the friction coefficient
  // may be lower by this fraction, the object's mass and inertia off by this fraction.
  double friction_margin = kDefaultFrictionMargin;
  double mass_margin = kDefaultMassMargin;
};

struct Task {
  Scene scene;
  Motion motion;
  std::vector<Phase> phases;
  int grasp_size = 2;
  std::vector<int> initial_fingers;  // empty: the planner chooses
  PlannerSettings planner;
};

// The squeeze margin when a task does not set one: kDefaultSqueezeWeightFraction of the object's
// weight, at least kDefaultSqueezeMargin (N).
inline double default_squeeze_margin(const Scene& scene) {
  return std::max(kDefaultSqueezeMargin, kDefaultSqueezeWeightFraction * scene.object.mass * scene.gravity.norm());
}
// The squeeze margin a task plans with: its own, else the default for its object.
inline double squeeze_margin(const Task& task) {
  return task.planner.squeeze_margin ? *task.planner.squeeze_margin : default_squeeze_margin(task.scene);
}

}  // namespace regrasp
