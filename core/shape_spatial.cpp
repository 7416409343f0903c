// Spatial shapes (core/shape.hpp): one class per shape behind SpatialSurface, and SpatialShape,
// the value type that forwards to them. The planar ones are in shape_planar.cpp. Conventions
// (faces, (u, v) maps, inward normals, margins) are in the header; the model is core/MODEL.md,
// the file format core/io/FORMATS.md.
#include "core/shape.hpp"

#include "core/constants.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace regrasp {

namespace {

constexpr double kTwoPi = 2.0 * kPi;

double wrap_angle(double u) {
  double w = std::fmod(u, kTwoPi);
  if (w < 0.0) w += kTwoPi;
  return w;
}

bool positive(double x) { return x > 0.0 && std::isfinite(x); }

// Signed distance of a point whose per-axis excess over the shape's half extents is q (a box's
// |p| - h, a cylinder's (rho - r, |z| - h/2)): outside the Euclidean norm of the positive part,
// inside the largest (least negative) component.
template <typename V>
double excess_distance(const V& q) {
  return q.cwiseMax(0.0).norm() + std::min(q.maxCoeff(), 0.0);
}

// Box of full side lengths (a, b, c), centred on O along O's axes. Faces +x, -x, +y, -y, +z, -z
// (index 2 i + {0: +, 1: -} for axis i); on the face of outward normal +-e_i,
//   p(u, v) = +-h_i e_i + u e_{tu} + v e_{tv},  n = -+e_i,  dp/du = e_{tu}, dp/dv = e_{tv}, dn = 0,
// with (tu, tv) = +x (y, z), -x (z, y), +y (z, x), -y (x, z), +z (x, y), -z (y, x), so that
// dp/du x dp/dv is the outward normal. Default margin: min(kDefaultMarginFraction * |h|, the
// shortest side / 4).
class BoxSurface : public SpatialSurface {
 public:
  explicit BoxSurface(const Vec3& size) {
    if (!positive(size.x()) || !positive(size.y()) || !positive(size.z()))
      throw std::invalid_argument("spatial box: expected size [x, y, z] > 0");
    half_ = size / 2.0;
  }

  ShapeType type() const override { return ShapeType::Box; }
  double bounding_radius() const override { return half_.norm(); }
  double default_margin() const override {
    return std::min(kDefaultMarginFraction * bounding_radius(), 0.5 * half_.minCoeff());
  }
  std::vector<SpatialFace> faces(double m) const override {
    if (!(m < half_.minCoeff())) throw empty_face(m);
    std::vector<SpatialFace> out;
    for (int i = 0; i < 6; ++i) {
      SpatialFace f;
      f.name = kNames[i];
      f.u_lo = -half_[kTu[i]] + m;
      f.u_hi = half_[kTu[i]] - m;
      f.v_lo = -half_[kTv[i]] + m;
      f.v_hi = half_[kTv[i]] - m;
      out.push_back(f);
    }
    return out;
  }
  SurfacePoint eval(int face, double u, double v) const override {
    SurfacePoint sp;
    const int axis = face / 2;
    const double sign = face % 2 == 0 ? 1.0 : -1.0;
    sp.p[axis] = sign * half_[axis];
    sp.p[kTu[face]] = u;
    sp.p[kTv[face]] = v;
    sp.n[axis] = -sign;
    sp.dp_du[kTu[face]] = 1.0;
    sp.dp_dv[kTv[face]] = 1.0;
    return sp;
  }
  double signed_distance(const Vec3& p) const override { return excess_distance(Vec3(p.cwiseAbs() - half_)); }
  SurfaceCoord project(const Vec3& p) const override {
    const Vec3 q = p.cwiseAbs() - half_;
    int axis = 0;
    q.maxCoeff(&axis);
    SurfaceCoord c;
    c.face = 2 * axis + (p[axis] >= 0.0 ? 0 : 1);
    const Vec3 clamped = p.cwiseMax(-half_).cwiseMin(half_);
    c.u = clamped[kTu[c.face]];
    c.v = clamped[kTv[c.face]];
    return c;
  }
  SpatialCollider collider() const override {
    SpatialCollider k;
    k.primitive = SpatialCollider::Primitive::Box;
    k.size = 2.0 * half_;
    return k;
  }

 private:
  static constexpr int kTu[6] = {1, 2, 2, 0, 0, 1};
  static constexpr int kTv[6] = {2, 1, 0, 2, 1, 0};
  static constexpr const char* kNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};

  static std::invalid_argument empty_face(double m) {
    return std::invalid_argument("shape margin " + std::to_string(m) + " leaves an empty face");
  }

  Vec3 half_;
};

// Cylinder of radius r and height h about O's z axis, centred on O.
//   "side"   u = azimuth (periodic), v = z:  p = (r cos u, r sin u, v), n = -(cos u, sin u, 0),
//            dp/du = r (-sin u, cos u, 0), dp/dv = e_z, dn/du = (sin u, -cos u, 0);
//   "top"    (u, v) = (x, y) at z = h/2, n = -e_z;  "bottom" (u, v) = (y, x) at z = -h/2, n = e_z;
//            both disks u^2 + v^2 <= (r - margin)^2.
// Default margin: min(kDefaultMarginFraction * bounding radius, h / 4, r / 2).
class CylinderSurface : public SpatialSurface {
 public:
  CylinderSurface(double radius, double height) : r_(radius), h_(height) {
    if (!positive(radius) || !positive(height))
      throw std::invalid_argument("cylinder: expected radius > 0 and height > 0");
  }

  ShapeType type() const override { return ShapeType::Cylinder; }
  double bounding_radius() const override { return std::hypot(r_, h_ / 2.0); }
  double default_margin() const override {
    return std::min({kDefaultMarginFraction * bounding_radius(), 0.25 * h_, 0.5 * r_});
  }
  std::vector<SpatialFace> faces(double m) const override {
    if (!(2.0 * m < h_ && m < r_))
      throw std::invalid_argument("shape margin " + std::to_string(m) + " leaves an empty face");
    SpatialFace side;
    side.name = "side";
    side.u_periodic = true;
    side.u_lo = 0.0;
    side.u_hi = kTwoPi;
    side.v_lo = -h_ / 2.0 + m;
    side.v_hi = h_ / 2.0 - m;
    std::vector<SpatialFace> out{side};
    for (const char* name : {"top", "bottom"}) {
      SpatialFace cap;
      cap.name = name;
      cap.disk = true;
      cap.disk_radius = r_ - m;
      cap.u_lo = cap.v_lo = -cap.disk_radius;
      cap.u_hi = cap.v_hi = cap.disk_radius;
      out.push_back(cap);
    }
    return out;
  }
  SurfacePoint eval(int face, double u, double v) const override {
    SurfacePoint sp;
    if (face == 0) {
      const double c = std::cos(u), s = std::sin(u);
      sp.p = Vec3(r_ * c, r_ * s, v);
      sp.n = Vec3(-c, -s, 0.0);
      sp.dp_du = Vec3(-r_ * s, r_ * c, 0.0);
      sp.dp_dv = Vec3::UnitZ();
      sp.dn_du = Vec3(s, -c, 0.0);
      return sp;
    }
    const bool top = face == 1;
    sp.p = top ? Vec3(u, v, h_ / 2.0) : Vec3(v, u, -h_ / 2.0);
    sp.n = top ? Vec3(0, 0, -1) : Vec3(0, 0, 1);
    sp.dp_du = top ? Vec3::UnitX() : Vec3::UnitY();
    sp.dp_dv = top ? Vec3::UnitY() : Vec3::UnitX();
    return sp;
  }
  double signed_distance(const Vec3& p) const override {
    return excess_distance(Vec2(std::hypot(p.x(), p.y()) - r_, std::abs(p.z()) - h_ / 2.0));
  }
  SurfaceCoord project(const Vec3& p) const override {
    SurfaceCoord c;
    const double rho = std::hypot(p.x(), p.y());
    const double d_side = rho - r_, d_cap = std::abs(p.z()) - h_ / 2.0;
    if (d_cap > d_side) {
      const bool top = p.z() >= 0.0;
      c.face = top ? 1 : 2;
      Vec2 xy(p.x(), p.y());
      if (rho > r_) xy *= r_ / rho;
      c.u = top ? xy.x() : xy.y();
      c.v = top ? xy.y() : xy.x();
    } else {
      c.face = 0;
      c.u = rho > 0.0 ? wrap_angle(std::atan2(p.y(), p.x())) : 0.0;
      c.v = std::clamp(p.z(), -h_ / 2.0, h_ / 2.0);
    }
    return c;
  }
  SpatialCollider collider() const override {
    SpatialCollider k;
    k.primitive = SpatialCollider::Primitive::Cylinder;
    k.radius = r_;
    k.height = h_;
    return k;
  }

 private:
  double r_, h_;
};

// Sphere of radius r about O. One face "surface": u = longitude (periodic), v = latitude,
//   p = r (cos v cos u, cos v sin u, sin v),  n = -p / r,  dn/du = -dp/du / r, dn/dv = -dp/dv / r.
// The margin (metres along the surface) keeps v within (-pi/2 + margin / r, pi/2 - margin / r),
// off the poles where the map is singular. Default margin: kDefaultMarginFraction * r.
class SphereSurface : public SpatialSurface {
 public:
  explicit SphereSurface(double radius) : r_(radius) {
    if (!positive(radius)) throw std::invalid_argument("sphere: expected radius > 0");
  }

  ShapeType type() const override { return ShapeType::Sphere; }
  double bounding_radius() const override { return r_; }
  double default_margin() const override { return kDefaultMarginFraction * r_; }
  std::vector<SpatialFace> faces(double m) const override {
    if (!(m / r_ < kPi / 2.0))
      throw std::invalid_argument("shape margin " + std::to_string(m) + " leaves an empty face");
    SpatialFace f;
    f.name = "surface";
    f.u_periodic = true;
    f.u_lo = 0.0;
    f.u_hi = kTwoPi;
    f.v_lo = -kPi / 2.0 + m / r_;
    f.v_hi = kPi / 2.0 - m / r_;
    return {f};
  }
  SurfacePoint eval(int, double u, double v) const override {
    SurfacePoint sp;
    const double cu = std::cos(u), su = std::sin(u), cv = std::cos(v), sv = std::sin(v);
    const Vec3 radial(cv * cu, cv * su, sv);
    sp.p = r_ * radial;
    sp.n = -radial;
    sp.dp_du = r_ * Vec3(-cv * su, cv * cu, 0.0);
    sp.dp_dv = r_ * Vec3(-sv * cu, -sv * su, cv);
    sp.dn_du = -sp.dp_du / r_;
    sp.dn_dv = -sp.dp_dv / r_;
    return sp;
  }
  double signed_distance(const Vec3& p) const override { return p.norm() - r_; }
  SurfaceCoord project(const Vec3& p) const override {
    SurfaceCoord c;
    c.face = 0;
    const double rho = std::hypot(p.x(), p.y());
    c.u = rho > 0.0 ? wrap_angle(std::atan2(p.y(), p.x())) : 0.0;
    c.v = (rho > 0.0 || p.z() != 0.0) ? std::atan2(p.z(), rho) : 0.0;
    return c;
  }
  SpatialCollider collider() const override {
    SpatialCollider k;
    k.primitive = SpatialCollider::Primitive::Sphere;
    k.radius = r_;
    return k;
  }

 private:
  double r_;
};

}  // namespace

std::shared_ptr<const SpatialSurface> make_spatial_surface(const ShapeSpec& spec) {
  switch (spec.type) {
    case ShapeType::Box: return std::make_shared<BoxSurface>(spec.size);
    case ShapeType::Cylinder: return std::make_shared<CylinderSurface>(spec.radius, spec.height);
    case ShapeType::Sphere: return std::make_shared<SphereSurface>(spec.radius);
    default: throw std::invalid_argument("spatial shape: expected box, cylinder or sphere");
  }
}

// ---------------------------------------------------------------------------------------------
// SpatialShape

SpatialShape::SpatialShape(const ShapeSpec& spec) : surface_(make_spatial_surface(spec)) {
  margin_ = surface_->default_margin();
  faces_ = surface_->faces(margin_);
}

void SpatialShape::set_margin(double margin) {
  if (!(margin >= 0.0) || !std::isfinite(margin))
    throw std::invalid_argument("shape margin: expected a finite value >= 0, found " +
                                std::to_string(margin));
  faces_ = surface_->faces(margin);  // throws before anything changes
  margin_ = margin;
}

int SpatialShape::face_index(const std::string& name) const {
  for (std::size_t i = 0; i < faces_.size(); ++i)
    if (faces_[i].name == name) return static_cast<int>(i);
  throw std::out_of_range("shape has no face named '" + name + "'");
}

bool SpatialShape::usable(const SurfaceCoord& c) const {
  if (c.face < 0 || c.face >= static_cast<int>(faces_.size())) return false;
  const SpatialFace& f = faces_[c.face];
  if (f.disk) return std::hypot(c.u, c.v) <= f.disk_radius;
  const double u = f.u_periodic ? wrap_angle(c.u) : c.u;
  return u >= f.u_lo && u <= f.u_hi && c.v >= f.v_lo && c.v <= f.v_hi;
}

SurfacePoint SpatialShape::eval(int face, double u, double v) const {
  if (face < 0 || face >= static_cast<int>(faces_.size()))
    throw std::out_of_range("surface face index " + std::to_string(face) + " out of range");
  if (!std::isfinite(u) || !std::isfinite(v))
    throw std::invalid_argument("surface parameters: expected finite (u, v)");
  return surface_->eval(face, u, v);
}

double SpatialShape::signed_distance(const Eigen::Ref<const Vec3>& p) const {
  if (!p.allFinite()) throw std::invalid_argument("signed_distance: point is not finite");
  return surface_->signed_distance(p);
}

double SpatialShape::boundary_distance(const Eigen::Ref<const Vec3>& p_O) const {
  return std::abs(signed_distance(p_O));
}

SurfaceCoord SpatialShape::project(const Eigen::Ref<const Vec3>& p) const {
  if (!p.allFinite()) throw std::invalid_argument("project: point is not finite");
  return surface_->project(p);
}

Vec3 inward_normal_at(const ShapeSpec& spec, int dimension, const Vec3& p_O) {
  if (dimension == 2) {
    const Vec2 n = PlanarShape(spec).normal_at(p_O.head<2>());
    return Vec3(n.x(), n.y(), 0.0);
  }
  return SpatialShape(spec).normal_at(p_O);
}

std::vector<std::string> face_names(const ShapeSpec& spec, int dimension) {
  std::vector<std::string> names;
  if (dimension == 2) {
    const PlanarShape shape(spec);  // not a temporary: faces() is a reference into it
    for (const PlanarFace& f : shape.faces()) names.push_back(f.name);
  } else {
    const SpatialShape shape(spec);
    for (const SpatialFace& f : shape.faces()) names.push_back(f.name);
  }
  return names;
}

}  // namespace regrasp
