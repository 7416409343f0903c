#include "core/collision.hpp"

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/segment.hpp>

#include <fcl/geometry/shape/convex.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/distance.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace regrasp {

namespace bg = boost::geometry;

namespace {

using BPoint = bg::model::d2::point_xy<double>;
using BSegment = bg::model::segment<BPoint>;

BPoint bp(const Vec2& p) { return BPoint(p.x(), p.y()); }

double planar_segment_segment(const Vec2& a0, const Vec2& a1, const Vec2& b0, const Vec2& b1) {
  const BSegment sa(bp(a0), bp(a1)), sb(bp(b0), bp(b1));
  if (!bg::intersects(sa, sb)) return bg::distance(sa, sb);
  const double d = std::min({bg::distance(bp(a0), sb), bg::distance(bp(a1), sb),
                             bg::distance(bp(b0), sa), bg::distance(bp(b1), sa)});
  return -d;
}

// FCL capsule (axis z, centred) placed along [a, b].
fcl::Transform3d capsule_pose(const Vec3& a, const Vec3& b) {
  fcl::Transform3d X = fcl::Transform3d::Identity();
  X.translation() = 0.5 * (a + b);
  const Vec3 d = b - a;
  if (d.norm() > 0.0)
    X.linear() = Eigen::Quaterniond::FromTwoVectors(Vec3::UnitZ(), d.normalized()).toRotationMatrix();
  return X;
}

// FCL's GJK and EPA (libccd) work to absolute tolerances: on a capsule many decades longer than
// it is thick, or on coordinates whose squares overflow, they fail an internal assertion (abort),
// throw std::logic_error or do not terminate (found by fuzzing verify_plan; a 1e-6 m capsule
// through the object failed from 5e4 m of length on). Geometry beyond these bounds is refused with
// std::invalid_argument instead of being passed to FCL.
constexpr double kMaxFclCoordinate = 1e6;  // m, any coordinate in U and the object's size
constexpr double kMaxFclAspect = 1e8;      // capsule length / radius

bool within_fcl_range(const Vec3& p) { return p.cwiseAbs().maxCoeff() <= kMaxFclCoordinate; }  // false for NaN

void check_fcl_capsule(const Vec3& a, const Vec3& b, double radius) {
  if (!within_fcl_range(a) || !within_fcl_range(b) || !((b - a).norm() <= kMaxFclAspect * radius))
    throw std::invalid_argument("clearance: a link capsule is beyond what the collision checker handles "
                                "(coordinates up to 1e6 m, length up to 1e8 times the radius)");
}

double fcl_signed_distance(const fcl::CollisionObjectd& o1, const fcl::CollisionObjectd& o2) {
  fcl::DistanceRequestd req;
  req.enable_signed_distance = true;
  req.gjk_solver_type = fcl::GST_LIBCCD;
  fcl::DistanceResultd res;
  fcl::distance(&o1, &o2, req, res);
  double d = res.min_distance;
  if (d > 0.0) return d;
  fcl::CollisionRequestd creq(8, true);
  fcl::CollisionResultd cres;
  fcl::collide(&o1, &o2, creq, cres);
  if (!cres.isCollision()) return std::max(d, 0.0);
  double depth = 0.0;
  for (std::size_t i = 0; i < cres.numContacts(); ++i)
    depth = std::max(depth, cres.getContact(i).penetration_depth);
  return std::min(d, -depth);
}

// The object's collision geometry from its shape's collider (core/shape.hpp SpatialCollider).
std::shared_ptr<fcl::CollisionGeometryd> fcl_object_geometry(const SpatialCollider& k) {
  using P = SpatialCollider::Primitive;
  switch (k.primitive) {
    case P::Box: return std::make_shared<fcl::Boxd>(k.size);
    case P::Cylinder: return std::make_shared<fcl::Cylinderd>(k.radius, k.height);
    case P::Sphere: return std::make_shared<fcl::Sphered>(k.radius);
    case P::Convex: break;
  }
  if (k.vertices.size() < 4 || k.triangles.size() < 4)
    throw std::invalid_argument("clearance: a convex collider needs at least 4 vertices and 4 triangles");
  auto vertices = std::make_shared<std::vector<fcl::Vector3d>>(k.vertices.begin(), k.vertices.end());
  auto faces = std::make_shared<std::vector<int>>();
  for (const std::array<int, 3>& t : k.triangles) {
    faces->push_back(3);
    for (const int i : t) {
      if (i < 0 || i >= static_cast<int>(k.vertices.size()))
        throw std::invalid_argument("clearance: a convex collider's triangle names vertex " + std::to_string(i) +
                                    " of " + std::to_string(k.vertices.size()));
      faces->push_back(i);
    }
  }
  return std::make_shared<fcl::Convexd>(vertices, static_cast<int>(k.triangles.size()), faces);
}

// How much thicker FCL's capsule of a link is than the link (a zero radius is modelled as
// kMinFclRadius): added back to every distance FCL gives for it.
double fcl_radius_excess(const LinkCapsule& L) { return std::max(L.radius, kMinFclRadius) - L.radius; }

// A link as an FCL capsule, fcl_radius_excess thicker than the link.
fcl::CollisionObjectd fcl_capsule(const LinkCapsule& L) {
  const double r = std::max(L.radius, kMinFclRadius);
  check_fcl_capsule(L.a, L.b, r);
  return fcl::CollisionObjectd(std::make_shared<fcl::Capsuled>(r, (L.b - L.a).norm()), capsule_pose(L.a, L.b));
}

double capsule_object_distance(const LinkCapsule& L, const fcl::CollisionObjectd& object) {
  return fcl_signed_distance(fcl_capsule(L), object) + fcl_radius_excess(L);
}

fcl::CollisionObjectd fcl_object(const SpatialCollider& collider, const Pose& pose) {
  if (!within_fcl_range(pose.position) || !pose.R.allFinite())
    throw std::invalid_argument("clearance: the object's pose or size is beyond what the collision checker "
                                "handles (coordinates up to 1e6 m)");
  fcl::Transform3d X_UO = fcl::Transform3d::Identity();
  X_UO.linear() = pose.R;
  X_UO.translation() = pose.position;
  return fcl::CollisionObjectd(fcl_object_geometry(collider), X_UO);
}

// The link capsules of each state, computed by clearance() or given (CollisionOptions::links).
struct LinkSets {
  std::vector<const std::vector<LinkCapsule>*> sets;
  const std::vector<LinkCapsule>& operator[](std::size_t i) const { return *sets[i]; }
  std::size_t size() const { return sets.size(); }
};

}  // namespace

std::vector<LinkCapsule> finger_links(const Finger& finger, const Eigen::Ref<const FingerVec>& q) {
  if (!q.allFinite()) throw std::invalid_argument("finger_links: joint angles are not finite");
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  const int d = finger.dofs();
  std::vector<LinkCapsule> links(static_cast<std::size_t>(d));
  for (int i = 0; i < d; ++i) {
    links[i].a = fk.joint_origin[i];
    links[i].b = i + 1 < d ? fk.joint_origin[i + 1] : fk.tip;
    links[i].radius = finger.link_radius;
  }
  return links;
}

ClearanceResult clearance(const Scene& scene, const Pose& pose, const std::vector<FingerState>& fingers,
                          const CollisionOptions& options) {
  const int nf = static_cast<int>(scene.fingers.size());
  if (!options.links.empty() && options.links.size() != fingers.size())
    throw std::invalid_argument("clearance: " + std::to_string(options.links.size()) + " link sets for " +
                                std::to_string(fingers.size()) + " finger states");
  std::vector<std::vector<LinkCapsule>> computed;
  for (const FingerState& s : fingers) {
    if (s.finger < 0 || s.finger >= nf)
      throw std::invalid_argument("clearance: finger index " + std::to_string(s.finger) + " out of range");
    if (options.links.empty()) computed.push_back(finger_links(scene.fingers[s.finger], s.q));
  }
  LinkSets links;
  if (options.links.empty())
    for (const std::vector<LinkCapsule>& c : computed) links.sets.push_back(&c);
  else
    links.sets = options.links;
  ClearanceResult out;
  auto consider = [&](double c, int sa, int la, int sb, int lb) {
    if (c < out.clearance) out = ClearanceResult{c, sa, la, sb, lb};
  };
  // The part of link l of state i checked against the object (tip exclusion on the distal link).
  // A tip touches when its finger is in contact, or when a free finger's tip (arriving at a
  // contact or leaving one) is within the exclusion length of the object's surface:
  // touching[i] is filled by each branch below with its shape's signed distance.
  const auto exclusion = [&](std::size_t i) {
    const LinkCapsule& L = links[i].back();
    return options.tip_exclusion >= 0.0 ? options.tip_exclusion : kDefaultTipExclusionFraction * (L.b - L.a).norm();
  };
  std::vector<bool> touching(fingers.size(), false);
  auto object_part = [&](int i, int l, Vec3& a, Vec3& b) {
    const LinkCapsule& L = links[i][l];
    a = L.a;
    b = L.b;
    if (!touching[static_cast<std::size_t>(i)] || l + 1 != static_cast<int>(links[i].size())) return true;
    const double len = (L.b - L.a).norm();
    const double ex = exclusion(static_cast<std::size_t>(i));
    if (ex >= len) return false;
    b = L.b - ex * (L.b - L.a) / len;
    return true;
  };

  if (scene.dimension == 2) {
    std::optional<PlanarShape> own;
    const PlanarShape& shape = options.planar_shape ? *options.planar_shape : own.emplace(scene.object.shape);
    const Eigen::Rotation2Dd R_UO(pose.phi);
    const Vec2 p_UO = pose.position.head<2>();
    auto to_O = [&](const Vec3& p_U) -> Vec2 { return R_UO.inverse() * (p_U.head<2>() - p_UO); };
    for (std::size_t i = 0; i < links.size(); ++i)
      touching[i] = fingers[i].in_contact ||
                    (!links[i].empty() && std::abs(shape.signed_distance(to_O(links[i].back().b))) <= exclusion(i));
    for (std::size_t i = 0; i < links.size() && options.with_object; ++i)
      for (std::size_t l = 0; l < links[i].size(); ++l) {
        Vec3 a, b;
        if (!object_part(static_cast<int>(i), static_cast<int>(l), a, b)) continue;
        consider(shape.segment_distance(to_O(a), to_O(b)) - links[i][l].radius,
                 static_cast<int>(i), static_cast<int>(l), -1, -1);
      }
    if (options.finger_finger)
      for (std::size_t i = 0; i < links.size(); ++i)
        for (std::size_t j = i + 1; j < links.size(); ++j)
          for (std::size_t l = 0; l < links[i].size(); ++l)
            for (std::size_t m = 0; m < links[j].size(); ++m) {
              const LinkCapsule &A = links[i][l], &B = links[j][m];
              const double c = planar_segment_segment(A.a.head<2>(), A.b.head<2>(), B.a.head<2>(),
                                                      B.b.head<2>()) - A.radius - B.radius;
              consider(c, static_cast<int>(i), static_cast<int>(l), static_cast<int>(j), static_cast<int>(m));
            }
    return out;
  }
  if (scene.dimension != 3) throw std::invalid_argument("clearance: expected dimension 2 or 3");
  const SpatialShape shape(scene.object.shape);
  if (!(shape.bounding_radius() <= kMaxFclCoordinate))
    throw std::invalid_argument("clearance: the object's pose or size is beyond what the collision checker "
                                "handles (coordinates up to 1e6 m)");
  const fcl::CollisionObjectd object = fcl_object(shape.collider(), pose);
  for (std::size_t i = 0; i < links.size(); ++i)
    touching[i] = fingers[i].in_contact ||
                  (!links[i].empty() &&
                   std::abs(shape.signed_distance(Vec3(pose.R.transpose() * (links[i].back().b - pose.position)))) <=
                       exclusion(i));
  for (std::size_t i = 0; i < links.size() && options.with_object; ++i)
    for (std::size_t l = 0; l < links[i].size(); ++l) {
      Vec3 a, b;
      if (!object_part(static_cast<int>(i), static_cast<int>(l), a, b)) continue;
      consider(capsule_object_distance({a, b, links[i][l].radius}, object), static_cast<int>(i),
               static_cast<int>(l), -1, -1);
    }
  if (options.finger_finger)
    for (std::size_t i = 0; i < links.size(); ++i)
      for (std::size_t j = i + 1; j < links.size(); ++j)
        for (std::size_t l = 0; l < links[i].size(); ++l)
          for (std::size_t m = 0; m < links[j].size(); ++m) {
            const LinkCapsule &A = links[i][l], &B = links[j][m];
            consider(fcl_signed_distance(fcl_capsule(A), fcl_capsule(B)) + fcl_radius_excess(A) + fcl_radius_excess(B),
                     static_cast<int>(i), static_cast<int>(l), static_cast<int>(j), static_cast<int>(m));
          }
  return out;
}

double link_object_clearance(const SpatialCollider& collider, const Pose& pose, const LinkCapsule& link) {
  return capsule_object_distance(link, fcl_object(collider, pose));
}

double joint_limit_margin(const Finger& finger, const Eigen::Ref<const FingerVec>& q) {
  if (finger.joint_limits.empty()) return std::numeric_limits<double>::infinity();
  if (static_cast<int>(finger.joint_limits.size()) != finger.dofs())
    throw std::invalid_argument("finger " + finger.name + ": expected " + std::to_string(finger.dofs()) +
                                " joint limits, found " + std::to_string(finger.joint_limits.size()));
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < finger.dofs(); ++i)
    m = std::min({m, q[i] - finger.joint_limits[i].lo, finger.joint_limits[i].hi - q[i]});
  return m;
}

double torque_limit_margin(const Finger& finger, const Eigen::Ref<const FingerVec>& tau) {
  if (finger.torque_limits.empty()) return std::numeric_limits<double>::infinity();
  if (static_cast<int>(finger.torque_limits.size()) != finger.dofs())
    throw std::invalid_argument("finger " + finger.name + ": expected " + std::to_string(finger.dofs()) +
                                " torque limits, found " + std::to_string(finger.torque_limits.size()));
  double m = std::numeric_limits<double>::infinity();
  for (int i = 0; i < finger.dofs(); ++i) m = std::min(m, finger.torque_limits[i] - std::abs(tau[i]));
  return m;
}

}  // namespace regrasp
