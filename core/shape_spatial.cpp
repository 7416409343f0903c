// Spatial shapes (core/shape.hpp); the planar ones are in shape_planar.cpp.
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

// Tangent axes (t_u, t_v) of the box faces +x, -x, +y, -y, +z, -z: t_u x t_v = outward normal.
constexpr int kBoxTu[6] = {1, 2, 2, 0, 0, 1};
constexpr int kBoxTv[6] = {2, 1, 0, 2, 1, 0};
const char* const kBoxFaceNames[6] = {"+x", "-x", "+y", "-y", "+z", "-z"};

}  // namespace

// ---------------------------------------------------------------------------------------------
// SpatialShape

SpatialShape::SpatialShape(const ShapeSpec& spec) : type_(spec.type) {
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  switch (spec.type) {
    case ShapeType::Box:
      if (!positive(spec.size.x()) || !positive(spec.size.y()) || !positive(spec.size.z()))
        throw std::invalid_argument("spatial box: expected size [x, y, z] > 0");
      half_ = spec.size / 2.0;
      bounding_radius_ = half_.norm();
      margin_ = std::min(kDefaultMarginFraction * bounding_radius_, 0.25 * spec.size.minCoeff());
      break;
    case ShapeType::Cylinder:
      if (!positive(spec.radius) || !positive(spec.height))
        throw std::invalid_argument("cylinder: expected radius > 0 and height > 0");
      radius_ = spec.radius;
      height_ = spec.height;
      bounding_radius_ = std::hypot(radius_, height_ / 2.0);
      margin_ = std::min({kDefaultMarginFraction * bounding_radius_, 0.25 * height_, 0.5 * radius_});
      break;
    case ShapeType::Sphere:
      if (!positive(spec.radius)) throw std::invalid_argument("sphere: expected radius > 0");
      radius_ = spec.radius;
      bounding_radius_ = radius_;
      margin_ = kDefaultMarginFraction * radius_;
      break;
    default:
      throw std::invalid_argument("spatial shape: expected box, cylinder or sphere");
  }
  build_faces();
}

void SpatialShape::set_margin(double margin) {
  if (!(margin >= 0.0) || !std::isfinite(margin))
    throw std::invalid_argument("shape margin: expected a finite value >= 0, found " +
                                std::to_string(margin));
  bool ok = true;
  if (type_ == ShapeType::Box) ok = margin < half_.minCoeff();
  if (type_ == ShapeType::Cylinder) ok = 2.0 * margin < height_ && margin < radius_;
  if (type_ == ShapeType::Sphere) ok = margin / radius_ < kPi / 2.0;
  if (!ok) throw std::invalid_argument("shape margin " + std::to_string(margin) + " leaves an empty face");
  margin_ = margin;
  build_faces();
}

void SpatialShape::build_faces() {
  faces_.clear();
  const double m = margin_;
  if (type_ == ShapeType::Box) {
    for (int i = 0; i < 6; ++i) {
      SpatialFace f;
      f.name = kBoxFaceNames[i];
      f.u_lo = -half_[kBoxTu[i]] + m;
      f.u_hi = half_[kBoxTu[i]] - m;
      f.v_lo = -half_[kBoxTv[i]] + m;
      f.v_hi = half_[kBoxTv[i]] - m;
      faces_.push_back(f);
    }
  } else if (type_ == ShapeType::Cylinder) {
    SpatialFace side;
    side.name = "side";
    side.u_periodic = true;
    side.u_lo = 0.0;
    side.u_hi = kTwoPi;
    side.v_lo = -height_ / 2.0 + m;
    side.v_hi = height_ / 2.0 - m;
    faces_.push_back(side);
    for (const char* name : {"top", "bottom"}) {
      SpatialFace cap;
      cap.name = name;
      cap.disk = true;
      cap.disk_radius = radius_ - m;
      cap.u_lo = cap.v_lo = -cap.disk_radius;
      cap.u_hi = cap.v_hi = cap.disk_radius;
      faces_.push_back(cap);
    }
  } else {
    SpatialFace f;
    f.name = "surface";
    f.u_periodic = true;
    f.u_lo = 0.0;
    f.u_hi = kTwoPi;
    f.v_lo = -kPi / 2.0 + m / radius_;  // the margin keeps contacts off the poles
    f.v_hi = kPi / 2.0 - m / radius_;
    faces_.push_back(f);
  }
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
  SurfacePoint sp;
  if (type_ == ShapeType::Box) {
    const int axis = face / 2;
    const double sign = face % 2 == 0 ? 1.0 : -1.0;
    sp.p[axis] = sign * half_[axis];
    sp.p[kBoxTu[face]] = u;
    sp.p[kBoxTv[face]] = v;
    sp.n[axis] = -sign;
    sp.dp_du[kBoxTu[face]] = 1.0;
    sp.dp_dv[kBoxTv[face]] = 1.0;
    return sp;
  }
  if (type_ == ShapeType::Cylinder) {
    if (face == 0) {
      const double c = std::cos(u), s = std::sin(u);
      sp.p = Vec3(radius_ * c, radius_ * s, v);
      sp.n = Vec3(-c, -s, 0.0);
      sp.dp_du = Vec3(-radius_ * s, radius_ * c, 0.0);
      sp.dp_dv = Vec3::UnitZ();
      sp.dn_du = Vec3(s, -c, 0.0);
      return sp;
    }
    const bool top = face == 1;
    sp.p = top ? Vec3(u, v, height_ / 2.0) : Vec3(v, u, -height_ / 2.0);
    sp.n = top ? Vec3(0, 0, -1) : Vec3(0, 0, 1);
    sp.dp_du = top ? Vec3::UnitX() : Vec3::UnitY();
    sp.dp_dv = top ? Vec3::UnitY() : Vec3::UnitX();
    return sp;
  }
  const double cu = std::cos(u), su = std::sin(u), cv = std::cos(v), sv = std::sin(v);
  const Vec3 radial(cv * cu, cv * su, sv);
  sp.p = radius_ * radial;
  sp.n = -radial;
  sp.dp_du = radius_ * Vec3(-cv * su, cv * cu, 0.0);
  sp.dp_dv = radius_ * Vec3(-sv * cu, -sv * su, cv);
  sp.dn_du = -sp.dp_du / radius_;
  sp.dn_dv = -sp.dp_dv / radius_;
  return sp;
}

double SpatialShape::signed_distance(const Eigen::Ref<const Vec3>& p) const {
  if (!p.allFinite()) throw std::invalid_argument("signed_distance: point is not finite");
  if (type_ == ShapeType::Sphere) return p.norm() - radius_;
  Eigen::Vector3d q;
  int dims = 3;
  if (type_ == ShapeType::Box) {
    q = p.cwiseAbs() - half_;
  } else {
    q = Vec3(std::hypot(p.x(), p.y()) - radius_, std::abs(p.z()) - height_ / 2.0, 0.0);
    dims = 2;
  }
  const auto head = q.head(dims);
  const double outside = head.cwiseMax(0.0).norm();
  const double inside = std::min(head.maxCoeff(), 0.0);
  return outside + inside;
}

double SpatialShape::boundary_distance(const Eigen::Ref<const Vec3>& p_O) const {
  return std::abs(signed_distance(p_O));
}

SurfaceCoord SpatialShape::project(const Eigen::Ref<const Vec3>& p) const {
  if (!p.allFinite()) throw std::invalid_argument("project: point is not finite");
  SurfaceCoord c;
  if (type_ == ShapeType::Box) {
    const Vec3 q = p.cwiseAbs() - half_;
    int axis = 0;
    q.maxCoeff(&axis);
    c.face = 2 * axis + (p[axis] >= 0.0 ? 0 : 1);
    const Vec3 clamped = p.cwiseMax(-half_).cwiseMin(half_);
    c.u = clamped[kBoxTu[c.face]];
    c.v = clamped[kBoxTv[c.face]];
    return c;
  }
  if (type_ == ShapeType::Cylinder) {
    const double rho = std::hypot(p.x(), p.y());
    const double d_side = rho - radius_, d_cap = std::abs(p.z()) - height_ / 2.0;
    if (d_cap > d_side) {
      const bool top = p.z() >= 0.0;
      c.face = top ? 1 : 2;
      Vec2 xy(p.x(), p.y());
      if (rho > radius_) xy *= radius_ / rho;
      c.u = top ? xy.x() : xy.y();
      c.v = top ? xy.y() : xy.x();
    } else {
      c.face = 0;
      c.u = rho > 0.0 ? wrap_angle(std::atan2(p.y(), p.x())) : 0.0;
      c.v = std::clamp(p.z(), -height_ / 2.0, height_ / 2.0);
    }
    return c;
  }
  c.face = 0;
  const double rho = std::hypot(p.x(), p.y());
  c.u = rho > 0.0 ? wrap_angle(std::atan2(p.y(), p.x())) : 0.0;
  c.v = (rho > 0.0 || p.z() != 0.0) ? std::atan2(p.z(), rho) : 0.0;
  return c;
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
