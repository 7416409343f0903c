// Collisions and reach: finger links against the object and against each other, joint and
// torque limits (the geometric part of the feasibility used by the optimiser and the planner).
//
// Links are capsules: the segment from joint origin i to joint origin i+1 (the last one to the
// fingertip), from forward_kinematics (core/kinematics.hpp), with radius Finger::link_radius
// (0: a plain segment).
//
// Clearance (metres): the signed distance between two bodies, positive when apart (their
// distance), negative when they overlap:
//   planar, object (Boost.Geometry): circle exact (segment-to-centre distance - r - radius);
//     box/polygon: distance when apart, minus the separating-axis penetration depth when the
//     segment crosses the convex polygon, minus the capsule radius.
//   planar, link vs link: segment distance - r_a - r_b; crossing segments count minus the
//     smallest endpoint-to-other-segment distance (a penetration proxy that is 0 at touching).
//   spatial (FCL 0.7, capsules vs the shape's collider: a box, cylinder or sphere primitive or a
//     convex polyhedron, core/shape.hpp SpatialCollider; and vs capsules): FCL's signed distance;
//     when FCL reports a collision without a negative distance, minus the deepest contact's
//     penetration depth. FCL needs a positive capsule radius: a zero radius is modelled with
//     kMinFclRadius and that radius is added back to the result.
// The distal link of a finger in contact touches the object at the contact point by
// construction: its last `tip_exclusion` metres (default kDefaultTipExclusionFraction of the
// distal link's length) are left out of the finger-object check. A distal link that passes
// through the object is still caught, since the rest of the segment then enters the object; a
// capsule of radius r meeting the surface at an angle below asin(r / tip_exclusion) is also
// reported (its side does touch the object). A finger not in contact whose fingertip is within
// that same length of the object's surface (arriving at a contact or leaving one) gets the same
// exclusion (a tip deeper inside is not touching but colliding); other fingers not in contact are
// checked whole. One rule for the planner's grasp and
// transit checks and the verifier, so that what one accepts the other does.
#pragma once

#include "core/kinematics.hpp"
#include "core/shape.hpp"

#include <limits>
#include <vector>

namespace regrasp {

inline constexpr double kDefaultTipExclusionFraction = 0.05;
inline constexpr double kMinFclRadius = 1e-6;

struct LinkCapsule {
  Vec3 a = Vec3::Zero();             // start (joint origin) in U
  Vec3 b = Vec3::Zero();             // end (next joint origin or fingertip) in U
  double radius = 0.0;
};

struct CollisionOptions {
  double tip_exclusion = -1.0;       // metres; < 0: kDefaultTipExclusionFraction * distal length
  bool finger_finger = true;         // also check pairs of fingers
  bool with_object = true;           // check links against the object
  // The object's planar shape, built once by a caller that checks many poses (it must be
  // PlanarShape(scene.object.shape)); null: built per call. Ignored for spatial scenes.
  const PlanarShape* planar_shape = nullptr;
  // The states' link capsules (finger_links of each state's q, in the states' order), for a
  // caller that checks the same finger configurations many times (planner/transit_environment.cpp);
  // empty: computed here. When given, one per state.
  std::vector<const std::vector<LinkCapsule>*> links;
};

struct FingerState {
  int finger = -1;                   // index into Scene::fingers
  FingerVec q = FingerVec::Zero();
  bool in_contact = true;            // its tip touches the object (tip exclusion applies)
};

// Link capsules of one finger at q (dofs() of them, proximal first).
std::vector<LinkCapsule> finger_links(const Finger& finger, const Eigen::Ref<const FingerVec>& q);

struct [[nodiscard]] ClearanceResult {
  double clearance = std::numeric_limits<double>::infinity();  // min over all checked pairs
  int state_a = -1;   // index into the FingerState list
  int link_a = -1;
  int state_b = -1;   // -1: the object
  int link_b = -1;
  bool collision_free() const { return clearance > 0.0; }
};

// Smallest clearance over every link vs the object (at `pose`) and, when enabled, every pair of
// links of different fingers. Throws std::invalid_argument for a bad finger index or a shape
// of the wrong dimension, and, spatial only, for geometry beyond what FCL handles: coordinates or
// an object size above 1e6 m, a capsule longer than 1e8 times its radius (kMinFclRadius for 0).
ClearanceResult clearance(const Scene& scene, const Pose& pose, const std::vector<FingerState>& fingers,
                          const CollisionOptions& options = {});

// The spatial distance between one link capsule (in U) and an object collider at `pose`, as
// clearance() computes it for every link it checks against the object (no tip exclusion here).
// Throws std::invalid_argument as clearance does, and for a convex collider with fewer than 4
// vertices or triangles or a triangle naming a vertex it lacks.
double link_object_clearance(const SpatialCollider& collider, const Pose& pose, const LinkCapsule& link);

// Reach. Margins are the smallest distance to a limit (rad, N m): > 0 inside, +inf when the
// finger has no limits. Throws std::invalid_argument when a limits list has the wrong size.
double joint_limit_margin(const Finger& finger, const Eigen::Ref<const FingerVec>& q);
double torque_limit_margin(const Finger& finger, const Eigen::Ref<const FingerVec>& tau);
inline bool within_joint_limits(const Finger& f, const Eigen::Ref<const FingerVec>& q) {
  return joint_limit_margin(f, q) >= 0.0;
}
inline bool within_torque_limits(const Finger& f, const Eigen::Ref<const FingerVec>& tau) {
  return torque_limit_margin(f, tau) >= 0.0;
}

}  // namespace regrasp
