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
  // A task file's "elbow": "auto": the planner chooses the branch (planner/plan_task.hpp) and
  // writes it into the plan's task; elbow is then only a placeholder (+1).
  bool elbow_auto = false;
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

// Which mu_T (core/measure.hpp): the paper's, eq. (19), or the time-normalised one (block k of
// N scaled by tau^(2k), tau the grasp's characteristic time; MODEL.md). "raw" and
// "time_normalised" are the names files use; these two are the only conversions.
enum class MeasureScale { Raw, TimeNormalised };
const char* measure_scale_name(MeasureScale scale);
std::optional<MeasureScale> measure_scale_from_name(const std::string& name);

// A manipulation task: the hand and object (scene), the object's motion, the phases (each a
// weighting matrix T and the switch angle where it starts), how many fingers hold at once and,
// optionally, which ones hold first. This is what a task file says about the task itself
// (core/io/FORMATS.md "Task file"), what the verifier checks a plan against. How to plan it (the
// file's `planner` block) is the planner's: planner/task.hpp derives the task the planner takes,
// Task, from this one.
struct ManipulationTask {
  Scene scene;
  Motion motion;
  std::vector<Phase> phases;
  int grasp_size = 2;
  std::vector<int> initial_fingers;  // empty: the planner chooses
};

}  // namespace regrasp
