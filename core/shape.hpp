// Boundary maps of the object's shape, in the object frame O (MODEL.md: O at the mass centre).
//
// Planar shapes (dimension 2) are closed convex curves parameterised by arc length s in
// [0, perimeter), counter-clockwise:
//   p_O(s)            boundary point
//   n_O(s)            inward unit normal (MODEL.md: the contact normal points into the object)
//   dp/ds, dn/ds      exact derivatives (dp/ds is the unit CCW tangent; dn/ds = -kappa dp/ds)
// Where s = 0 lies:
//   box [w, h]  at the bottom-right corner (w/2, -h/2); faces in order "right", "top", "left",
//               "bottom" (the box is the polygon of its four corners, CCW from that corner)
//   polygon     at vertices[0]; face "edge<i>" runs from vertices[i] to vertices[i+1]
//   circle      at (r, 0); one face "arc"
// s outside [0, perimeter) is wrapped. On a polygon vertex the edge that starts there is used
// (one-sided derivative); face intervals exclude a corner margin so that the optimiser never
// sees a vertex.
//
// Spatial shapes (dimension 3) are unions of smooth faces, each with a 2-parameter map (u, v):
//   box [a, b, c] (full side lengths)  faces "+x", "-x", "+y", "-y", "+z", "-z". On the face with
//       outward normal +-e_i, (u, v) are Cartesian coordinates along two axes t_u, t_v with
//       t_u x t_v = outward normal: +x (y, z), -x (z, y), +y (z, x), -y (x, z), +z (x, y), -z (y, x).
//   cylinder (axis O's z, `radius` r, `height` h)  "side": u = azimuth (rad, periodic), v = z;
//       "top" (z = h/2) and "bottom" (z = -h/2): (u, v) = (x, y) for top, (y, x) for bottom.
//   sphere (radius r)  "surface": u = longitude (rad, periodic), v = latitude in (-pi/2, pi/2),
//       p = r [cos v cos u, cos v sin u, sin v].
// Every face reports p_O, inward n_O and the partial derivatives d/du, d/dv of both.
//
// Margins: a face's usable domain excludes a band of width `margin` (metres, along the surface)
// next to its edges (and, on the sphere, the poles). Default: kDefaultMarginFraction times the
// shape's bounding radius (a polygon's at most a quarter of its shortest edge; the circle has no
// corners and no margin); set_margin() changes it and throws when the margin would empty a face.
//
// Each shape is one class behind one interface: planar ones behind PlanarCurve (shape_planar.cpp:
// BoxCurve, PolygonCurve, CircleCurve; make_planar_curve picks one from the ShapeSpec), spatial
// ones behind SpatialSurface (shape_spatial.cpp: BoxSurface, CylinderSurface, SphereSurface;
// make_spatial_surface). PlanarShape and SpatialShape are the value types callers use; each holds
// its shape's class and forwards to it. Code outside this module asks the shape (outline, extent,
// segment_distance, collider) instead of switching on ShapeType.
//
// Adding a planar shape: write its class in shape_planar.cpp (derive from PlanarCurve, or from
// PolygonCurve for a polygon with its own parameters, as BoxCurve does), state its
// parameterisation in its comment, and add its case to make_planar_curve; add its ShapeType and
// ShapeSpec fields (core/model.hpp), its reader (core/io/scene_io.cpp) and writer
// (core/io/scene_writer.cpp), its entry in core/io/FORMATS.md, and its drawing in
// tools/viewer/viewer.html. Its tests go with the others in tests/core/test_shape.cpp, whose
// planar_shapes() list runs every interface test on every shape.
//
// Adding a spatial shape is the same with SpatialSurface in shape_spatial.cpp, its case in
// make_spatial_surface and its entry in spatial_shapes(). Its collider() is an exact primitive
// when FCL has one, else a convex polyhedron (SpatialCollider::Primitive::Convex), which the
// collision checker handles as it is; collision.cpp needs no change.
#pragma once

#include "core/model.hpp"

#include <array>
#include <memory>
#include <string>
#include <vector>

namespace regrasp {

inline constexpr double kDefaultMarginFraction = 0.02;

// One point of a planar boundary (all in O).
struct BoundaryPoint {
  Vec2 p = Vec2::Zero();
  Vec2 n = Vec2::Zero();     // inward unit normal
  Vec2 dp_ds = Vec2::Zero();
  Vec2 dn_ds = Vec2::Zero();
};

// A named face and its arc-length interval; [s_lo, s_hi] already excludes the corner margin
// (s_hi may exceed the perimeter for a face that wraps past s = 0; only the circle's does).
struct PlanarFace {
  std::string name;
  double s_begin = 0.0;  // face start (no margin)
  double s_end = 0.0;    // face end (no margin)
  double s_lo = 0.0;     // usable interval: [s_begin + margin, s_end - margin] (circle: whole)
  double s_hi = 0.0;
};

// The shape as a convex collision primitive (object frame): a disc of `disc_radius` about O when
// `polygon` is empty, otherwise the convex counter-clockwise polygon `polygon`.
struct PlanarCollider {
  std::vector<Vec2> polygon;
  double disc_radius = 0.0;
};

// One planar shape: its boundary curve and what the rest of the library asks of it. Arc lengths
// passed in are already wrapped into [0, perimeter); points are finite (PlanarShape checks both).
class PlanarCurve {
 public:
  virtual ~PlanarCurve() = default;

  virtual ShapeType type() const = 0;
  virtual double perimeter() const = 0;
  virtual double bounding_radius() const = 0;  // max |p_O| on the boundary
  virtual double default_margin() const = 0;
  // The faces in arc-length order, the first starting at s = 0, with the usable intervals for
  // corner margin `margin` (throws std::invalid_argument when it leaves a face empty).
  virtual std::vector<PlanarFace> faces(double margin) const = 0;

  virtual BoundaryPoint eval(double s) const = 0;
  virtual double signed_distance(const Vec2& p_O) const = 0;
  virtual double project(const Vec2& p_O) const = 0;  // arc length, wrapped by the caller

  // Signed distance from segment [a, b] to the shape: > 0 apart, < 0 the penetration depth (the
  // shortest translation of the segment that separates them).
  virtual double segment_distance(const Vec2& a, const Vec2& b) const = 0;
  // Closed polyline along the boundary, CCW from s = 0, the last point repeating the first: a
  // polygon's vertices exactly; a curved boundary as `segments` chords.
  virtual std::vector<Vec2> outline(int segments) const = 0;
  // Largest side of the axis-aligned bounding box in O.
  virtual double extent() const = 0;
  virtual PlanarCollider collider() const = 0;
  // True when turning the shape about O leaves it unchanged (the circle): a drawing then needs a
  // mark to show the rotation.
  virtual bool rotationally_symmetric() const { return false; }

  // Polygon vertices (box: its corners, CCW from s = 0); empty for a curved shape.
  virtual const std::vector<Vec2>& vertices() const;
  virtual double radius() const { return 0.0; }  // circle
};

// The curve of a planar ShapeSpec. Throws std::invalid_argument for non-positive sizes, fewer
// than 3 polygon vertices, a polygon that is not strictly convex and counter-clockwise, or a
// spatial shape type.
std::shared_ptr<const PlanarCurve> make_planar_curve(const ShapeSpec& spec);

class PlanarShape {
 public:
  // Throws as make_planar_curve.
  explicit PlanarShape(const ShapeSpec& spec);

  ShapeType type() const { return curve_->type(); }
  double perimeter() const { return curve_->perimeter(); }
  double bounding_radius() const { return curve_->bounding_radius(); }  // max |p_O| on the boundary
  double margin() const { return margin_; }
  void set_margin(double margin);

  BoundaryPoint eval(double s) const { return curve_->eval(wrap(s)); }
  const std::vector<PlanarFace>& faces() const { return faces_; }
  const PlanarFace& face(const std::string& name) const;  // throws std::out_of_range
  int face_index_at(double s) const;                      // face containing s (wrapped)
  // True when s lies in the usable (margin-free) part of some face.
  bool usable(double s) const;

  // Signed distance from p_O to the boundary: negative inside, zero on, positive outside.
  double signed_distance(const Eigen::Ref<const Vec2>& p_O) const;
  double boundary_distance(const Eigen::Ref<const Vec2>& p_O) const;  // |signed_distance|
  bool inside(const Eigen::Ref<const Vec2>& p_O) const { return signed_distance(p_O) < 0.0; }
  // Arc length of the boundary point nearest to p_O (for p_O = O on a circle: s = 0).
  double project(const Eigen::Ref<const Vec2>& p_O) const;
  // Inward unit normal at the boundary point nearest to p_O: eval(project(p_O)).n.
  Vec2 normal_at(const Eigen::Ref<const Vec2>& p_O) const { return eval(project(p_O)).n; }

  // See PlanarCurve.
  double segment_distance(const Vec2& a, const Vec2& b) const { return curve_->segment_distance(a, b); }
  std::vector<Vec2> outline(int segments) const { return curve_->outline(segments); }
  double extent() const { return curve_->extent(); }
  PlanarCollider collider() const { return curve_->collider(); }
  bool rotationally_symmetric() const { return curve_->rotationally_symmetric(); }

  // Polygon vertices (box: its corners, CCW from s = 0); empty for the circle.
  const std::vector<Vec2>& vertices() const { return curve_->vertices(); }
  double radius() const { return curve_->radius(); }
  const PlanarCurve& curve() const { return *curve_; }

 private:
  double wrap(double s) const;

  std::shared_ptr<const PlanarCurve> curve_;
  std::vector<PlanarFace> faces_;
  double margin_ = 0.0;
};

// One point of a spatial face (all in O).
struct SurfacePoint {
  Vec3 p = Vec3::Zero();
  Vec3 n = Vec3::Zero();  // inward unit normal
  Vec3 dp_du = Vec3::Zero();
  Vec3 dp_dv = Vec3::Zero();
  Vec3 dn_du = Vec3::Zero();
  Vec3 dn_dv = Vec3::Zero();
};

// Face parameter domain. Rectangular faces: [u_lo, u_hi] x [v_lo, v_hi] (u periodic for the
// cylinder side and the sphere). Disk faces (cylinder caps): u^2 + v^2 <= disk_radius^2.
// The *_lo/_hi and disk_radius are the usable domain, already shrunk by the margin.
struct SpatialFace {
  std::string name;
  bool disk = false;
  bool u_periodic = false;
  double u_lo = 0.0, u_hi = 0.0, v_lo = 0.0, v_hi = 0.0;
  double disk_radius = 0.0;
};

struct SurfaceCoord {
  int face = -1;
  double u = 0.0;
  double v = 0.0;
};

// The shape as a collision primitive (object frame, O at its centre), for the spatial collision
// checker (core/collision.hpp): a box of full side lengths `size`, a cylinder of `radius` and
// `height` about z, a sphere of `radius`, or the convex hull of `vertices` (the triangles list
// its faces, counter-clockwise seen from outside) for a shape with no exact primitive.
struct SpatialCollider {
  enum class Primitive { Box, Cylinder, Sphere, Convex };
  Primitive primitive = Primitive::Convex;
  Vec3 size = Vec3::Zero();
  double radius = 0.0;
  double height = 0.0;
  std::vector<Vec3> vertices;
  std::vector<std::array<int, 3>> triangles;
};

// One spatial shape: its faces and what the rest of the library asks of it. Face indices passed
// in are in range and (u, v) and points are finite (SpatialShape checks them).
class SpatialSurface {
 public:
  virtual ~SpatialSurface() = default;

  virtual ShapeType type() const = 0;
  virtual double bounding_radius() const = 0;  // max |p_O| on the surface
  virtual double default_margin() const = 0;
  // The faces in order, with the usable domains for edge margin `margin` (throws
  // std::invalid_argument when it leaves a face empty).
  virtual std::vector<SpatialFace> faces(double margin) const = 0;

  // The point of `face` at (u, v), which need not lie in the usable domain.
  virtual SurfacePoint eval(int face, double u, double v) const = 0;
  // Negative inside, zero on, positive outside (exact Euclidean distance to the surface).
  virtual double signed_distance(const Vec3& p_O) const = 0;
  // Face and parameters of the surface point nearest to p_O (ties broken by face order).
  virtual SurfaceCoord project(const Vec3& p_O) const = 0;
  virtual SpatialCollider collider() const = 0;
};

// The surface of a spatial ShapeSpec. Throws std::invalid_argument for non-positive sizes or a
// planar shape type.
std::shared_ptr<const SpatialSurface> make_spatial_surface(const ShapeSpec& spec);

class SpatialShape {
 public:
  // Throws as make_spatial_surface.
  explicit SpatialShape(const ShapeSpec& spec);

  ShapeType type() const { return surface_->type(); }
  double bounding_radius() const { return surface_->bounding_radius(); }
  double margin() const { return margin_; }
  void set_margin(double margin);

  const std::vector<SpatialFace>& faces() const { return faces_; }
  int face_index(const std::string& name) const;  // throws std::out_of_range

  // Throws std::out_of_range for a bad face index. (u, v) need not be in the usable domain.
  SurfacePoint eval(int face, double u, double v) const;
  bool usable(const SurfaceCoord& c) const;

  double signed_distance(const Eigen::Ref<const Vec3>& p_O) const;
  double boundary_distance(const Eigen::Ref<const Vec3>& p_O) const;
  bool inside(const Eigen::Ref<const Vec3>& p_O) const { return signed_distance(p_O) < 0.0; }
  // Face and parameters of the surface point nearest to p_O (ties broken by face order).
  SurfaceCoord project(const Eigen::Ref<const Vec3>& p_O) const;
  // Inward unit normal at the surface point nearest to p_O.
  Vec3 normal_at(const Eigen::Ref<const Vec3>& p_O) const {
    const SurfaceCoord c = project(p_O);
    return eval(c.face, c.u, c.v).n;
  }

  SpatialCollider collider() const { return surface_->collider(); }
  const SpatialSurface& surface() const { return *surface_; }

 private:
  std::shared_ptr<const SpatialSurface> surface_;
  std::vector<SpatialFace> faces_;
  double margin_ = 0.0;
};

// Inward unit normal of the object's shape (planar by `dimension` == 2: z = 0) at the boundary
// point nearest to p_O. Builds the shape: where many points of one shape are needed, keep a
// PlanarShape or SpatialShape and call its normal_at.
Vec3 inward_normal_at(const ShapeSpec& spec, int dimension, const Vec3& p_O);

// Names of the faces of the object's shape (planar or spatial by `dimension`), in face order.
std::vector<std::string> face_names(const ShapeSpec& spec, int dimension);

}  // namespace regrasp
