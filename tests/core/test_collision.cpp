// Link clearances (Boost.Geometry planar, FCL spatial), tip exclusion and reach limits
// (core/collision.hpp). Expected distances are worked out by hand from the link geometry.
#include "core/collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace regrasp {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Finger planar_finger(const Vec2& base, int elbow, double radius = 0.0) {
  Finger f;
  f.base = base;
  f.elbow = elbow;
  f.planar_links = {PlanarLink{}, PlanarLink{}};  // unit length, mass, inertia
  f.link_radius = radius;
  make_planar_chain(f);
  return f;
}

// MODEL.md's peg-in-hole hand: bases (-0.5, 0), (0.5, 0), elbows -1 / +1; a 1 x 1.2 box.
Scene peg_scene(double radius = 0.0) {
  Scene s;
  s.dimension = 2;
  s.fingers = {planar_finger(Vec2(-0.5, 0), -1, radius), planar_finger(Vec2(0.5, 0), 1, radius)};
  s.object.shape.type = ShapeType::Box;
  s.object.shape.size = Vec3(1.0, 1.2, 0.0);
  return s;
}

FingerState reach(const Scene& s, int finger, const Vec2& tip_U, bool in_contact = true) {
  FingerState st;
  st.finger = finger;
  st.in_contact = in_contact;
  const IkStatus ik = inverse_kinematics(s.fingers[finger], 2, Vec3(tip_U.x(), tip_U.y(), 0.0), st.q);
  EXPECT_EQ(ik, IkStatus::Ok);
  return st;
}

TEST(CollisionPlanar, PegGraspIsClearWithTipExclusion) {
  // Object centre (0, 1), tips at (+-0.5, 1.5) on the side faces (MODEL.md reference, y_c 0.5).
  const Scene s = peg_scene();
  const Pose pose = Pose::planar(0.0, 1.0, 0.0);
  const std::vector<FingerState> st = {reach(s, 0, Vec2(-0.5, 1.5)), reach(s, 1, Vec2(0.5, 1.5))};
  const ClearanceResult r = clearance(s, pose, st);
  EXPECT_TRUE(r.collision_free());
  // The nearest part is the end of the truncated distal link: 0.05 m (5% of the unit link) back
  // from the tip along the link, i.e. 0.05 * (link direction . outward face normal) from the face.
  const std::vector<LinkCapsule> links = finger_links(s.fingers[0], st[0].q);
  const Vec3 dir = (links[1].b - links[1].a).normalized();
  EXPECT_NEAR(r.clearance, 0.05 * dir.x(), 1e-12);
  EXPECT_EQ(r.state_b, -1);
  // Without the exclusion the touching tip is a contact: clearance 0.
  CollisionOptions none;
  none.tip_exclusion = 0.0;
  EXPECT_NEAR(clearance(s, pose, st, none).clearance, 0.0, 1e-12);
  // The same result with the object rotated by 90 deg and the box swapped accordingly.
  Scene s90 = s;
  s90.object.shape.size = Vec3(1.2, 1.0, 0.0);
  EXPECT_NEAR(clearance(s90, Pose::planar(0.0, 1.0, 90 * kDeg), st).clearance, r.clearance, 1e-12);
}

// A prebuilt shape (CollisionOptions::planar_shape) gives the same result as one built per call.
TEST(CollisionPlanar, PrebuiltShapeGivesTheSameClearance) {
  const Scene s = peg_scene(0.02);
  const PlanarShape shape(s.object.shape);
  CollisionOptions prebuilt;
  prebuilt.planar_shape = &shape;
  int compared = 0;
  for (double phi = -30.0; phi <= 30.0; phi += 15.0)
    for (double y = 0.5; y <= 1.5; y += 0.25) {
      const std::vector<FingerState> st = {reach(s, 0, Vec2(-0.5, 1.5)), reach(s, 1, Vec2(0.5, 1.3))};
      const Pose pose = Pose::planar(0.05, y, phi * kDeg);
      const ClearanceResult a = clearance(s, pose, st), b = clearance(s, pose, st, prebuilt);
      EXPECT_EQ(a.clearance, b.clearance);
      EXPECT_EQ(a.state_a, b.state_a);
      EXPECT_EQ(a.link_a, b.link_a);
      EXPECT_EQ(a.state_b, b.state_b);
      ++compared;
    }
  EXPECT_EQ(compared, 25);
}

// Link capsules given by the caller (CollisionOptions::links) give the same result as those
// clearance() computes, to the last bit, at random joint angles and poses, fingers in and out of
// contact, with and without the pair checks; a wrong number of link sets is refused.
TEST(CollisionPlanar, GivenLinksGiveTheSameClearance) {
  const Scene s = peg_scene(0.02);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.0, 3.0), shift(-0.3, 0.3);
  int compared = 0, pairs_nearest = 0;
  for (int k = 0; k < 400; ++k) {
    std::vector<FingerState> st(2);
    for (int i = 0; i < 2; ++i) {
      st[i].finger = i;
      st[i].q = FingerVec(angle(rng), angle(rng), 0.0);
      st[i].in_contact = k % 3 == i;
    }
    const Pose pose = Pose::planar(shift(rng), 1.0 + shift(rng), angle(rng));
    const std::vector<LinkCapsule> l0 = finger_links(s.fingers[0], st[0].q), l1 = finger_links(s.fingers[1], st[1].q);
    for (const bool pairs : {true, false}) {
      CollisionOptions plain, given;
      plain.finger_finger = given.finger_finger = pairs;
      given.links = {&l0, &l1};
      const ClearanceResult a = clearance(s, pose, st, plain), b = clearance(s, pose, st, given);
      EXPECT_EQ(a.clearance, b.clearance) << k;
      EXPECT_EQ(a.state_a, b.state_a) << k;
      EXPECT_EQ(a.link_a, b.link_a) << k;
      EXPECT_EQ(a.state_b, b.state_b) << k;
      EXPECT_EQ(a.link_b, b.link_b) << k;
      pairs_nearest += a.state_b >= 0 ? 1 : 0;
      ++compared;
    }
  }
  EXPECT_EQ(compared, 800);
  EXPECT_GT(pairs_nearest, 0);  // some draws are decided by a pair of links, not the object
  CollisionOptions short_list;
  const std::vector<LinkCapsule> l0 = finger_links(s.fingers[0], FingerVec::Zero());
  short_list.links = {&l0};
  const std::vector<FingerState> two = {reach(s, 0, Vec2(-0.5, 1.5)), reach(s, 1, Vec2(0.5, 1.3))};
  EXPECT_THROW((void)clearance(s, Pose::planar(0.0, 1.0, 0.0), two, short_list), std::invalid_argument);
}

TEST(CollisionPlanar, DistalLinkThroughObjectIsCaught) {
  // The left finger reaching the right face passes through the object.
  const Scene s = peg_scene();
  const std::vector<FingerState> st = {reach(s, 0, Vec2(0.5, 1.5))};
  const ClearanceResult r = clearance(s, Pose::planar(0.0, 1.0, 0.0), st);
  EXPECT_FALSE(r.collision_free());
  EXPECT_LT(r.clearance, -0.05);
}

TEST(CollisionPlanar, PenetrationDepthAndCapsuleRadius) {
  // A straight finger from (-2, 0) along +x ends at the centre of a unit box: its distal link
  // covers x in [-1, 0]; the smallest translation that frees it is 0.5 (up, down or left).
  Scene s = peg_scene();
  s.object.shape.size = Vec3(1.0, 1.0, 0.0);
  s.fingers = {planar_finger(Vec2(-2.0, 0.0), 1)};
  FingerState st;
  st.finger = 0;
  st.in_contact = false;
  EXPECT_NEAR(clearance(s, Pose::planar(0, 0, 0), {st}).clearance, -0.5, 1e-12);
  // Moved 0.2 m left of the box: clearance 0.2; a 0.05 capsule radius takes 0.05 off.
  EXPECT_NEAR(clearance(s, Pose::planar(0.7, 0, 0), {st}).clearance, 0.2, 1e-12);
  s.fingers[0].link_radius = 0.05;
  EXPECT_NEAR(clearance(s, Pose::planar(0.7, 0, 0), {st}).clearance, 0.15, 1e-12);
}

TEST(CollisionPlanar, CircleObject) {
  Scene s = peg_scene();
  s.object.shape = ShapeSpec{};
  s.object.shape.type = ShapeType::Circle;
  s.object.shape.radius = 1.0;
  // A vertical straight finger at x = 2 from y = -1 to 1: distance 2 - 1 from the circle.
  s.fingers = {planar_finger(Vec2(2.0, -1.0), 1)};
  FingerState st;
  st.finger = 0;
  st.in_contact = false;
  st.q << 90 * kDeg, 0, 0;
  EXPECT_NEAR(clearance(s, Pose::planar(0, 0, 0), {st}).clearance, 1.0, 1e-12);
  EXPECT_NEAR(clearance(s, Pose::planar(1.5, 0, 0), {st}).clearance, -0.5, 1e-12);
}

TEST(CollisionPlanar, FingerVersusFinger) {
  const Scene s = peg_scene(0.1);
  const Pose far = Pose::planar(0.0, 10.0, 0.0);  // object out of the way
  FingerState a, b;
  a.finger = 0;
  b.finger = 1;
  a.in_contact = b.in_contact = false;
  // Straight fingers diverging upwards: the nearest points are the bases, 1 m apart,
  // less the two 0.1 m radii.
  a.q << 100 * kDeg, 0, 0;
  b.q << 80 * kDeg, 0, 0;
  ClearanceResult r = clearance(s, far, {a, b});
  EXPECT_NEAR(r.clearance, 0.8, 1e-12);
  EXPECT_EQ(r.state_a, 0);
  EXPECT_EQ(r.state_b, 1);
  // Straight fingers crossing at (0, 0.182): overlapping.
  a.q << 20 * kDeg, 0, 0;
  b.q << 160 * kDeg, 0, 0;
  r = clearance(s, far, {a, b});
  EXPECT_LT(r.clearance, -0.2);
  EXPECT_EQ(r.link_a, 0);
  EXPECT_EQ(r.link_b, 0);
  CollisionOptions no_pairs;
  no_pairs.finger_finger = false;
  EXPECT_TRUE(clearance(s, far, {a, b}, no_pairs).collision_free());
  FingerState bad;
  bad.finger = 5;
  EXPECT_THROW((void)clearance(s, far, {bad}), std::invalid_argument);
}

// Spatial finger: yaw about z at the base, then two pitch joints about y; unit links along x.
Finger spatial_finger(const Vec3& base) {
  Finger f;
  f.base_position = base;
  f.joints = {SpatialJoint{Vec3::Zero(), Vec3::UnitZ()}, SpatialJoint{Vec3::Zero(), Vec3::UnitY()},
              SpatialJoint{Vec3(1, 0, 0), Vec3::UnitY()}};
  f.links = {SpatialLink{}, SpatialLink{}, SpatialLink{}};
  f.tip = Vec3(1, 0, 0);
  return f;
}

Scene spatial_scene(ShapeType type) {
  Scene s;
  s.dimension = 3;
  s.gravity = Vec3(0, 0, -9.81);
  s.fingers = {spatial_finger(Vec3::Zero())};
  s.object.shape.type = type;
  s.object.shape.size = Vec3(1.0, 1.0, 1.0);
  s.object.shape.radius = 0.5;
  s.object.shape.height = 1.0;
  return s;
}

TEST(CollisionSpatial, CapsulesAgainstPrimitives) {
  FingerState st;
  st.finger = 0;
  st.in_contact = false;  // q = 0: links along x from 0 to 2
  for (ShapeType t : {ShapeType::Sphere, ShapeType::Box, ShapeType::Cylinder}) {
    const Scene s = spatial_scene(t);
    const Pose apart = Pose::spatial(Vec3(3.0, 0, 0), Quat::Identity());
    // All three have their surface 0.5 from the centre along x: 3 - 0.5 - 2.
    EXPECT_NEAR(clearance(s, apart, {st}).clearance, 0.5, 1e-6) << static_cast<int>(t);
    const Pose through = Pose::spatial(Vec3(1.5, 0, 0.3), Quat::Identity());
    EXPECT_LT(clearance(s, through, {st}).clearance, -1e-3) << static_cast<int>(t);
  }
  // Sphere centred 0.3 above the distal link's midpoint, radius 0.5: overlap 0.2.
  const Scene s = spatial_scene(ShapeType::Sphere);
  EXPECT_NEAR(clearance(s, Pose::spatial(Vec3(1.5, 0, 0.3), Quat::Identity()), {st}).clearance, -0.2, 1e-3);
}

// A box given as a convex polyhedron (SpatialCollider::Primitive::Convex, the path a shape with
// no FCL primitive takes) gives the box primitive's clearance: the same distance when apart, an
// overlap when a link passes through it.
// The distances come from FCL's libccd solver (fcl_signed_distance sets GST_LIBCCD), whose GJK
// stops at its default distance tolerance of 1e-6 m; the box and the hull reach it through
// different support maps, hence the 1e-6 when apart. Penetration depths come from EPA and from
// the contact search, which differ between the two, so inside only the sign is compared.
TEST(CollisionSpatial, ConvexColliderMatchesThePrimitive) {
  SpatialCollider box;
  box.primitive = SpatialCollider::Primitive::Box;
  box.size = Vec3(0.6, 0.4, 0.3);
  SpatialCollider hull;
  hull.primitive = SpatialCollider::Primitive::Convex;
  for (int i = 0; i < 8; ++i)
    hull.vertices.emplace_back((i & 1 ? 0.3 : -0.3), (i & 2 ? 0.2 : -0.2), (i & 4 ? 0.15 : -0.15));
  // Two triangles per face, counter-clockwise seen from outside.
  hull.triangles = {{0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}, {0, 1, 5}, {0, 5, 4},
                    {2, 6, 7}, {2, 7, 3}, {0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}};
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Pose pose = Pose::spatial(Vec3(0.1, -0.2, 0.05), Quat(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized())));
  int apart = 0, through = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const LinkCapsule link{Vec3(uni(rng), uni(rng), uni(rng)), Vec3(uni(rng), uni(rng), uni(rng)), 0.02};
    const double exact = link_object_clearance(box, pose, link);
    const double convex = link_object_clearance(hull, pose, link);
    if (exact > 1e-3) {
      EXPECT_NEAR(convex, exact, 1e-6) << trial;
      ++apart;
    } else if (exact < -1e-3) {
      EXPECT_LT(convex, 0.0) << trial;
      ++through;
    }
  }
  EXPECT_GT(apart, 10);
  EXPECT_GT(through, 5);
  hull.triangles.resize(3);
  EXPECT_THROW((void)link_object_clearance(hull, pose, {Vec3(1, 1, 1), Vec3(2, 2, 2), 0.01}), std::invalid_argument);
}

TEST(CollisionSpatial, TipExclusionOnSphere) {
  const Scene s = spatial_scene(ShapeType::Sphere);
  FingerState st;
  st.finger = 0;
  st.in_contact = true;
  // Tip at (2, 0, 0) on a sphere of radius 0.5 centred at (2.5, 0, 0), link along the normal:
  // the truncated distal link ends 0.05 from the surface.
  const Pose pose = Pose::spatial(Vec3(2.5, 0, 0), Quat::Identity());
  EXPECT_NEAR(clearance(s, pose, {st}).clearance, 0.05, 1e-6);
  // A free finger whose tip is on the surface (arriving or leaving) gets the same exclusion.
  st.in_contact = false;
  EXPECT_NEAR(clearance(s, pose, {st}).clearance, 0.05, 1e-6);
  // One whose tip is 0.2 inside, beyond the exclusion length, is checked whole: overlap 0.2.
  EXPECT_NEAR(clearance(s, Pose::spatial(Vec3(2.3, 0, 0), Quat::Identity()), {st}).clearance, -0.2, 1e-6);
  // Just outside the exclusion length (the tip 0.06 off the surface) it is checked whole too.
  EXPECT_NEAR(clearance(s, Pose::spatial(Vec3(2.56, 0, 0), Quat::Identity()), {st}).clearance, 0.06, 1e-6);
}

TEST(CollisionLimits, JointAndTorqueMargins) {
  Finger f = planar_finger(Vec2::Zero(), 1);
  const FingerVec q(0.2, -0.5, 0.0);
  EXPECT_TRUE(std::isinf(joint_limit_margin(f, q)));
  f.joint_limits = {JointLimit{-1.0, 0.5}, JointLimit{-0.6, 1.0}};
  EXPECT_NEAR(joint_limit_margin(f, q), 0.1, 1e-15);
  EXPECT_TRUE(within_joint_limits(f, q));
  EXPECT_FALSE(within_joint_limits(f, FingerVec(0.6, 0.0, 0.0)));
  f.torque_limits = {2.0, 1.0};
  EXPECT_NEAR(torque_limit_margin(f, FingerVec(-1.5, 0.9, 0.0)), 0.1, 1e-15);
  EXPECT_FALSE(within_torque_limits(f, FingerVec(0.0, -1.2, 0.0)));
  f.torque_limits = {2.0};
  EXPECT_THROW(torque_limit_margin(f, q), std::invalid_argument);
}

}  // namespace
}  // namespace regrasp
