// Boundary maps of core/shape.hpp: geometry, arc-length conventions and exact derivatives
// (checked against central finite differences, error O(h^2)).
#include "core/shape.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace regrasp {
namespace {

constexpr double kPi = 3.14159265358979323846;

ShapeSpec box2(double w, double h) {
  ShapeSpec s;
  s.type = ShapeType::Box;
  s.size = Vec3(w, h, 0.0);
  return s;
}
ShapeSpec circle(double r) {
  ShapeSpec s;
  s.type = ShapeType::Circle;
  s.radius = r;
  return s;
}
ShapeSpec polygon(std::vector<Vec2> v) {
  ShapeSpec s;
  s.type = ShapeType::Polygon;
  s.vertices = std::move(v);
  return s;
}
ShapeSpec box3(double a, double b, double c) {
  ShapeSpec s;
  s.type = ShapeType::Box;
  s.size = Vec3(a, b, c);
  return s;
}
ShapeSpec cylinder(double r, double h) {
  ShapeSpec s;
  s.type = ShapeType::Cylinder;
  s.radius = r;
  s.height = h;
  return s;
}
ShapeSpec sphere(double r) {
  ShapeSpec s;
  s.type = ShapeType::Sphere;
  s.radius = r;
  return s;
}

// Every planar shape; the ShapePlanar tests that loop over it check the PlanarCurve interface on
// each. A new planar shape goes here (an instance with its own proportions), and its conventions
// (where s = 0 lies, its face names) get a test like BoxConventions.
std::vector<ShapeSpec> planar_shapes() {
  return {box2(1.0, 2.0), circle(0.7),
          polygon({Vec2(0, -1), Vec2(1.2, 0), Vec2(0.3, 1.1), Vec2(-0.9, 0.4)})};
}
std::vector<ShapeSpec> spatial_shapes() { return {box3(1.0, 2.0, 0.6), cylinder(0.4, 1.5), sphere(0.8)}; }

TEST(ShapePlanar, BoxConventions) {
  const PlanarShape box(box2(1.0, 2.0));
  EXPECT_DOUBLE_EQ(box.perimeter(), 6.0);
  ASSERT_EQ(box.faces().size(), 4u);
  EXPECT_EQ(box.faces()[0].name, "right");
  EXPECT_EQ(box.faces()[1].name, "top");
  EXPECT_EQ(box.faces()[2].name, "left");
  EXPECT_EQ(box.faces()[3].name, "bottom");
  // s = 0 at the bottom-right corner, CCW: the right face goes up.
  const BoundaryPoint b0 = box.eval(0.0);
  EXPECT_TRUE(b0.p.isApprox(Vec2(0.5, -1.0)));
  EXPECT_TRUE(b0.dp_ds.isApprox(Vec2(0.0, 1.0)));
  // Inward normals (MODEL.md): right face points -x, top face -y.
  EXPECT_TRUE(box.eval(1.0).n.isApprox(Vec2(-1.0, 0.0)));
  EXPECT_TRUE(box.eval(2.5).n.isApprox(Vec2(0.0, -1.0)));
  EXPECT_TRUE(box.eval(2.5).p.isApprox(Vec2(0.0, 1.0)));
  EXPECT_TRUE(box.eval(4.0).n.isApprox(Vec2(1.0, 0.0)));
  EXPECT_TRUE(box.eval(5.5).n.isApprox(Vec2(0.0, 1.0)));
  // Wrapping.
  EXPECT_TRUE(box.eval(-0.5).p.isApprox(box.eval(5.5).p));
  EXPECT_TRUE(box.eval(7.0).p.isApprox(box.eval(1.0).p));
  EXPECT_DOUBLE_EQ(box.bounding_radius(), std::hypot(0.5, 1.0));
}

TEST(ShapePlanar, CornerMargin) {
  PlanarShape box(box2(1.0, 2.0));
  const double m = box.margin();
  EXPECT_GT(m, 0.0);
  const PlanarFace& right = box.face("right");
  EXPECT_DOUBLE_EQ(right.s_lo, m);
  EXPECT_DOUBLE_EQ(right.s_hi, 2.0 - m);
  EXPECT_FALSE(box.usable(0.5 * m));
  EXPECT_TRUE(box.usable(1.0));
  EXPECT_FALSE(box.usable(2.0 + 0.5 * m));  // just past the top-right corner
  box.set_margin(0.1);
  EXPECT_DOUBLE_EQ(box.face("top").s_lo, 2.1);
  EXPECT_DOUBLE_EQ(box.face("top").s_hi, 2.9);
  EXPECT_THROW(box.set_margin(0.5), std::invalid_argument);  // would empty the 1 m face
  EXPECT_THROW(box.set_margin(-1.0), std::invalid_argument);
  EXPECT_THROW(box.face("front"), std::out_of_range);
  const PlanarShape c(circle(1.0));
  EXPECT_TRUE(c.usable(0.0));  // no corners on a circle
}

TEST(ShapePlanar, RejectsBadSpecs) {
  EXPECT_THROW(PlanarShape(box2(0.0, 1.0)), std::invalid_argument);
  EXPECT_THROW(PlanarShape(circle(-1.0)), std::invalid_argument);
  EXPECT_THROW(PlanarShape(polygon({Vec2(0, 0), Vec2(1, 0)})), std::invalid_argument);
  // Clockwise.
  EXPECT_THROW(PlanarShape(polygon({Vec2(0, 0), Vec2(0, 1), Vec2(1, 0)})), std::invalid_argument);
  // Not convex.
  EXPECT_THROW(PlanarShape(polygon({Vec2(0, 0), Vec2(2, 0), Vec2(1, 0.2), Vec2(2, 2), Vec2(0, 2)})),
               std::invalid_argument);
  EXPECT_THROW(PlanarShape(sphere(1.0)), std::invalid_argument);
}

TEST(ShapePlanar, DerivativesMatchFiniteDifferences) {
  const double h = 1e-5;
  std::mt19937 rng(7);
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    std::uniform_real_distribution<double> uni(0.0, shape.perimeter());
    for (int trial = 0; trial < 50; ++trial) {
      const double s = uni(rng);
      const int f = shape.face_index_at(s);
      if (s - shape.faces()[f].s_begin < 2 * h || shape.faces()[f].s_end - s < 2 * h) continue;
      const BoundaryPoint b = shape.eval(s), bp = shape.eval(s + h), bm = shape.eval(s - h);
      const Vec2 dp = (bp.p - bm.p) / (2 * h), dn = (bp.n - bm.n) / (2 * h);
      EXPECT_LT((dp - b.dp_ds).norm(), 1e-8) << "s = " << s;
      EXPECT_LT((dn - b.dn_ds).norm(), 1e-8) << "s = " << s;
      EXPECT_NEAR(b.n.norm(), 1.0, 1e-14);
      EXPECT_NEAR(b.dp_ds.norm(), 1.0, 1e-14);  // arc length: unit speed
      EXPECT_NEAR(b.n.dot(b.dp_ds), 0.0, 1e-14);
      // Inward: a small step along n enters the shape.
      EXPECT_TRUE(shape.inside(b.p + 1e-3 * b.n));
      EXPECT_FALSE(shape.inside(b.p - 1e-3 * b.n));
    }
  }
}

TEST(ShapePlanar, ProjectAndDistance) {
  std::mt19937 rng(11);
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    std::uniform_real_distribution<double> uni(0.0, shape.perimeter());
    for (int trial = 0; trial < 50; ++trial) {
      const double s = uni(rng);
      if (!shape.usable(s)) continue;  // away from corners the nearest point is unique
      const BoundaryPoint b = shape.eval(s);
      EXPECT_LT(shape.boundary_distance(b.p), 1e-12);
      const double d = 0.01;
      // Inside by d along the normal (less than the margin from any corner and the
      // inscribed radius of the test shapes), outside by d against it.
      EXPECT_NEAR(shape.signed_distance(b.p + d * b.n), -d, 1e-12);
      EXPECT_NEAR(shape.signed_distance(b.p - d * b.n), d, 1e-12);
      EXPECT_NEAR(shape.project(b.p - d * b.n), s, 1e-9);
      EXPECT_NEAR(shape.project(b.p + d * b.n), s, 1e-9);
    }
  }
  const PlanarShape box(box2(1.0, 2.0));
  // Outside a corner: distance to the corner.
  EXPECT_NEAR(box.signed_distance(Vec2(0.8, 1.4)), std::hypot(0.3, 0.4), 1e-14);
  EXPECT_NEAR(box.signed_distance(Vec2(0.0, 0.0)), -0.5, 1e-14);
  EXPECT_NEAR(box.project(Vec2(0.8, 1.4)), 2.0, 1e-14);  // the top-right corner
}

// outline(n) is a closed CCW polyline with its vertices on the boundary and its chords inside:
// a polygon's own vertices, the circle's n chords.
TEST(ShapePlanar, OutlineClosesOnTheBoundary) {
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    const std::vector<Vec2> pts = shape.outline(72);
    ASSERT_GE(pts.size(), 4u);
    EXPECT_LT((pts.front() - pts.back()).norm(), 1e-12);
    EXPECT_LT((pts.front() - shape.eval(0.0).p).norm(), 1e-12);  // starts at s = 0
    for (std::size_t i = 0; i + 1 < pts.size(); ++i) {
      EXPECT_LT(shape.boundary_distance(pts[i]), 1e-12) << i;
      EXPECT_LE(shape.signed_distance(0.5 * (pts[i] + pts[i + 1])), 1e-12) << i;
      const Vec2 e0 = pts[i + 1] - pts[i], e1 = pts[(i + 2) % (pts.size() - 1)] - pts[i + 1];
      EXPECT_GT(e0.x() * e1.y() - e0.y() * e1.x(), 0.0) << i;  // left turns: CCW
    }
    if (shape.vertices().empty()) {
      EXPECT_EQ(pts.size(), 73u);
    } else {
      EXPECT_EQ(pts.size(), shape.vertices().size() + 1);
      for (std::size_t i = 0; i < shape.vertices().size(); ++i) EXPECT_TRUE(pts[i] == shape.vertices()[i]) << i;
    }
  }
}

// extent() is the larger side of the bounding box of the boundary, sampled densely.
TEST(ShapePlanar, ExtentIsTheBoundingBox) {
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    Vec2 lo = shape.eval(0.0).p, hi = lo;
    const int n = 20000;
    for (int i = 0; i < n; ++i) {
      const Vec2 p = shape.eval(shape.perimeter() * i / n).p;
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    for (const Vec2& v : shape.vertices()) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    EXPECT_NEAR(shape.extent(), (hi - lo).maxCoeff(), 1e-7);
  }
  EXPECT_EQ(PlanarShape(box2(1.0, 2.0)).extent(), 2.0);
  EXPECT_EQ(PlanarShape(circle(0.7)).extent(), 1.4);
}

// segment_distance(a, b) against the signed distance sampled densely along the segment: equal when
// they are apart, and for the circle also when they overlap (its depth is that of the deepest
// point); a polygon's overlap is the separating depth, at least the deepest point's.
TEST(ShapePlanar, SegmentDistanceMatchesSampling) {
  std::mt19937 rng(13);
  std::uniform_real_distribution<double> uni(-2.0, 2.0);
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    const bool round = shape.vertices().empty();
    int apart = 0, overlapping = 0;
    for (int trial = 0; trial < 200; ++trial) {
      const Vec2 a(uni(rng), uni(rng)), b(uni(rng), uni(rng));
      const int n = 20000;
      double sampled = std::numeric_limits<double>::infinity();
      for (int i = 0; i <= n; ++i) sampled = std::min(sampled, shape.signed_distance(a + (b - a) * i / n));
      const double tol = (b - a).norm() / n;  // the signed distance is 1-Lipschitz
      const double d = shape.segment_distance(a, b);
      if (sampled > tol) {
        ++apart;
        EXPECT_NEAR(d, sampled, tol) << trial;
      } else if (sampled < -tol) {
        ++overlapping;
        EXPECT_LT(d, 0.0) << trial;
        if (round) EXPECT_NEAR(d, sampled, tol) << trial;
        else EXPECT_LE(d, sampled + tol) << trial;
      }
    }
    EXPECT_GT(apart, 20);
    EXPECT_GT(overlapping, 20);
  }
}

// collider() is the shape itself: a polygon's vertices, or the circle's disc about O.
TEST(ShapePlanar, ColliderIsTheShape) {
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    const PlanarCollider c = shape.collider();
    EXPECT_TRUE(c.polygon == shape.vertices());
    EXPECT_EQ(c.disc_radius, c.polygon.empty() ? shape.radius() : 0.0);
    EXPECT_EQ(shape.rotationally_symmetric(), c.polygon.empty());
  }
  EXPECT_EQ(PlanarShape(circle(0.7)).collider().disc_radius, 0.7);
}

// normal_at is the normal of the nearest boundary point, for points on, inside and outside the
// boundary; inward_normal_at agrees with the shapes' own normal_at, planar (z = 0) and spatial.
TEST(ShapeNormal, NormalAtIsTheNormalOfTheNearestPoint) {
  std::mt19937 rng(5);
  for (const ShapeSpec& spec : planar_shapes()) {
    const PlanarShape shape(spec);
    std::uniform_real_distribution<double> uni(0.0, shape.perimeter());
    for (int trial = 0; trial < 40; ++trial) {
      const double s = uni(rng);
      if (!shape.usable(s)) continue;
      const BoundaryPoint b = shape.eval(s);
      for (const double d : {0.0, 0.01, -0.01}) {
        EXPECT_LT((shape.normal_at(b.p + d * b.n) - b.n).norm(), 1e-12);
        const Vec3 n3 = inward_normal_at(spec, 2, Vec3(b.p.x() + d * b.n.x(), b.p.y() + d * b.n.y(), 0.3));
        EXPECT_LT((n3 - Vec3(b.n.x(), b.n.y(), 0.0)).norm(), 1e-12);
      }
    }
  }
  for (const ShapeSpec& spec : spatial_shapes()) {
    const SpatialShape shape(spec);
    for (int f = 0; f < static_cast<int>(shape.faces().size()); ++f) {
      const SpatialFace& face = shape.faces()[static_cast<std::size_t>(f)];
      const double u = face.disk ? 0.3 * face.disk_radius : 0.6 * face.u_lo + 0.4 * face.u_hi;
      const double v = face.disk ? -0.2 * face.disk_radius : 0.3 * face.v_lo + 0.7 * face.v_hi;
      const SurfacePoint sp = shape.eval(f, u, v);
      for (const double d : {0.0, 0.01, -0.01}) {
        EXPECT_LT((shape.normal_at(sp.p + d * sp.n) - sp.n).norm(), 1e-12) << "face " << f;
        EXPECT_LT((inward_normal_at(spec, 3, sp.p + d * sp.n) - sp.n).norm(), 1e-12);
      }
    }
  }
}

TEST(ShapeSpatial, DerivativesMatchFiniteDifferences) {
  const double h = 1e-5;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (const ShapeSpec& spec : spatial_shapes()) {
    const SpatialShape shape(spec);
    for (int f = 0; f < static_cast<int>(shape.faces().size()); ++f) {
      const SpatialFace& face = shape.faces()[f];
      for (int trial = 0; trial < 20; ++trial) {
        double u = face.u_lo + uni(rng) * (face.u_hi - face.u_lo);
        double v = face.v_lo + uni(rng) * (face.v_hi - face.v_lo);
        if (face.disk) {
          u *= 0.7;
          v *= 0.7;
        }
        const SurfacePoint p = shape.eval(f, u, v);
        const SurfacePoint pu = shape.eval(f, u + h, v), mu = shape.eval(f, u - h, v);
        const SurfacePoint pv = shape.eval(f, u, v + h), mv = shape.eval(f, u, v - h);
        EXPECT_LT(((pu.p - mu.p) / (2 * h) - p.dp_du).norm(), 1e-8) << face.name;
        EXPECT_LT(((pv.p - mv.p) / (2 * h) - p.dp_dv).norm(), 1e-8) << face.name;
        EXPECT_LT(((pu.n - mu.n) / (2 * h) - p.dn_du).norm(), 1e-8) << face.name;
        EXPECT_LT(((pv.n - mv.n) / (2 * h) - p.dn_dv).norm(), 1e-8) << face.name;
        EXPECT_NEAR(p.n.norm(), 1.0, 1e-14);
        EXPECT_NEAR(p.n.dot(p.dp_du), 0.0, 1e-12);
        EXPECT_NEAR(p.n.dot(p.dp_dv), 0.0, 1e-12);
        // The (u, v) frame is right-handed about the outward normal.
        EXPECT_LT(p.dp_du.cross(p.dp_dv).dot(p.n), 0.0) << face.name;
        EXPECT_LT(shape.boundary_distance(p.p), 1e-12);
        EXPECT_TRUE(shape.inside(p.p + 1e-3 * p.n)) << face.name;
        EXPECT_FALSE(shape.inside(p.p - 1e-3 * p.n)) << face.name;
        // Projection from just outside and just inside recovers the face point.
        for (double d : {-0.01, 0.01}) {
          const Vec3 q = p.p - d * p.n;
          EXPECT_NEAR(shape.signed_distance(q), d, 1e-12) << face.name;
          const SurfaceCoord c = shape.project(q);
          EXPECT_EQ(c.face, f) << face.name;
          EXPECT_LT((shape.eval(c.face, c.u, c.v).p - p.p).norm(), 1e-9) << face.name;
        }
      }
    }
  }
}

// The collider is the shape: every face point is on the primitive's surface, and the primitive's
// size is the shape's (its farthest point from O is the bounding radius).
TEST(ShapeSpatial, ColliderIsTheShape) {
  for (const ShapeSpec& spec : spatial_shapes()) {
    const SpatialShape shape(spec);
    const SpatialCollider k = shape.collider();
    auto primitive_distance = [&](const Vec3& p) {
      switch (k.primitive) {
        case SpatialCollider::Primitive::Box: {
          const Vec3 q = p.cwiseAbs() - k.size / 2.0;
          return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
        }
        case SpatialCollider::Primitive::Cylinder: {
          const Vec2 q(std::hypot(p.x(), p.y()) - k.radius, std::abs(p.z()) - k.height / 2.0);
          return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
        }
        case SpatialCollider::Primitive::Sphere: return p.norm() - k.radius;
        default: ADD_FAILURE() << "no exact primitive"; return 0.0;
      }
    };
    double farthest = 0.0;
    for (int f = 0; f < static_cast<int>(shape.faces().size()); ++f) {
      const SpatialFace& face = shape.faces()[static_cast<std::size_t>(f)];
      for (int i = 0; i <= 4; ++i)
        for (int j = 0; j <= 4; ++j) {
          double u = face.u_lo + (face.u_hi - face.u_lo) * i / 4.0;
          double v = face.v_lo + (face.v_hi - face.v_lo) * j / 4.0;
          if (face.disk) {
            u *= 0.7;
            v *= 0.7;
          }
          const Vec3 p = shape.eval(f, u, v).p;
          EXPECT_NEAR(primitive_distance(p), 0.0, 1e-12) << face.name;
          farthest = std::max(farthest, p.norm());
        }
    }
    EXPECT_LE(farthest, shape.bounding_radius() + 1e-12);
    for (const Vec3& p : {Vec3(0.3, -0.2, 0.1), Vec3(2.0, 1.0, -0.5), Vec3(-0.1, 0.05, 0.9)})
      EXPECT_NEAR(primitive_distance(p), shape.signed_distance(p), 1e-12);
  }
}

TEST(ShapeSpatial, NamesMarginsAndErrors) {
  SpatialShape box(box3(1.0, 2.0, 0.6));
  ASSERT_EQ(box.faces().size(), 6u);
  EXPECT_EQ(box.face_index("-z"), 5);
  EXPECT_TRUE(box.eval(box.face_index("+x"), 0.1, 0.2).p.isApprox(Vec3(0.5, 0.1, 0.2)));
  EXPECT_TRUE(box.eval(box.face_index("+x"), 0.1, 0.2).n.isApprox(Vec3(-1, 0, 0)));
  box.set_margin(0.05);
  EXPECT_DOUBLE_EQ(box.faces()[box.face_index("+z")].u_hi, 0.45);
  EXPECT_FALSE(box.usable({box.face_index("+z"), 0.47, 0.0}));
  EXPECT_TRUE(box.usable({box.face_index("+z"), 0.43, 0.0}));
  EXPECT_THROW(box.set_margin(0.3), std::invalid_argument);
  EXPECT_THROW(box.eval(6, 0.0, 0.0), std::out_of_range);
  const SpatialShape cyl(cylinder(0.4, 1.5));
  EXPECT_EQ(cyl.faces()[cyl.face_index("side")].name, "side");
  EXPECT_TRUE(cyl.usable({0, 7.0, 0.0}));  // azimuth wraps
  EXPECT_NEAR(cyl.signed_distance(Vec3(0.7, 0.0, 1.15)), std::hypot(0.3, 0.4), 1e-14);
  const SpatialShape ball(sphere(0.8));
  EXPECT_FALSE(ball.usable({0, 0.0, kPi / 2.0}));  // pole
  EXPECT_THROW(SpatialShape(circle(1.0)), std::invalid_argument);
  EXPECT_THROW(SpatialShape(cylinder(0.0, 1.0)), std::invalid_argument);
}

}  // namespace
}  // namespace regrasp
