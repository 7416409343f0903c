// Planar shapes (core/shape.hpp): one class per shape behind PlanarCurve, and PlanarShape, the
// value type that forwards to them. Conventions (arc length, faces, inward normals, margins) are
// in the header; the model is core/MODEL.md, the file format core/io/FORMATS.md.
#include "core/shape.hpp"

#include "core/constants.hpp"

#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <boost/geometry/geometries/segment.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace regrasp {

namespace bg = boost::geometry;

namespace {

using BPoint = bg::model::d2::point_xy<double>;
using BSegment = bg::model::segment<BPoint>;
using BPolygon = bg::model::polygon<BPoint, false /* counter-clockwise */>;

constexpr double kTwoPi = 2.0 * kPi;

BPoint bp(const Vec2& p) { return BPoint(p.x(), p.y()); }

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

// Distance from p to segment [a, b] and the segment parameter t in [0, 1] of the nearest point.
double point_segment_distance(const Vec2& p, const Vec2& a, const Vec2& b, double& t) {
  const Vec2 d = b - a;
  const double len2 = d.squaredNorm();
  t = len2 > 0.0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

bool finite2(const Eigen::Ref<const Vec2>& p) { return std::isfinite(p.x()) && std::isfinite(p.y()); }

double wrap_angle(double u) {
  double w = std::fmod(u, kTwoPi);
  if (w < 0.0) w += kTwoPi;
  return w;
}

// Separating-axis penetration depth of segment [a, b] into a convex CCW polygon (> 0 when they
// overlap): the smallest overlap of their projections over the polygon's edge normals and the
// segment's normal.
double sat_depth(const Vec2& a, const Vec2& b, const std::vector<Vec2>& poly) {
  std::vector<Vec2> axes;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Vec2 e = poly[(i + 1) % poly.size()] - poly[i];
    axes.emplace_back(Vec2(e.y(), -e.x()).normalized());
  }
  if ((b - a).norm() > 0.0) axes.emplace_back(Vec2(-(b - a).y(), (b - a).x()).normalized());
  double depth = std::numeric_limits<double>::infinity();
  for (const Vec2& u : axes) {
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (const Vec2& v : poly) {
      lo = std::min(lo, u.dot(v));
      hi = std::max(hi, u.dot(v));
    }
    const double s0 = std::min(u.dot(a), u.dot(b)), s1 = std::max(u.dot(a), u.dot(b));
    depth = std::min(depth, std::min(hi - s0, s1 - lo));
  }
  return depth;
}

// Convex polygon with vertices v_0 .. v_{m-1} (CCW). Arc length s = 0 at v_0; face i ("edge<i>"
// unless a subclass names them) is the edge e_i = v_{i+1} - v_i, s in [S_i, S_{i+1}) with
// S_i = sum_{j<i} |e_j|:
//   p(s) = v_i + (s - S_i) t_i,  t_i = e_i / |e_i|,  n(s) = (-t_i.y, t_i.x) (t_i turned left),
//   dp/ds = t_i, dn/ds = 0.
// On a vertex the edge that starts there is used. Default margin: min(kDefaultMarginFraction
// * bounding radius, |e|_min / 4).
class PolygonCurve : public PlanarCurve {
 public:
  // Checks the vertices: at least 3, finite, every turn a strict left turn.
  explicit PolygonCurve(std::vector<Vec2> vertices) : vertices_(std::move(vertices)) {
    const std::size_t m = vertices_.size();
    if (m < 3)
      throw std::invalid_argument("polygon: expected at least 3 vertices, found " + std::to_string(m));
    for (std::size_t i = 0; i < m; ++i) {
      if (!finite2(vertices_[i]))
        throw std::invalid_argument("polygon: vertex " + std::to_string(i) + " is not finite");
      const Vec2 e0 = vertices_[(i + 1) % m] - vertices_[i];
      const Vec2 e1 = vertices_[(i + 2) % m] - vertices_[(i + 1) % m];
      // Strict convexity and CCW order: every turn is a left turn (relative to edge lengths).
      if (!(cross2(e0, e1) > 1e-12 * e0.norm() * e1.norm()))
        throw std::invalid_argument("polygon: expected strictly convex counter-clockwise vertices, "
                                    "but the turn at vertex " + std::to_string((i + 1) % m) +
                                    " is not a left turn");
    }
    for (std::size_t i = 0; i < m; ++i) names_.push_back("edge" + std::to_string(i));
    init();
  }

  ShapeType type() const override { return ShapeType::Polygon; }
  double perimeter() const override { return s_vertex_.back(); }
  double bounding_radius() const override { return bounding_radius_; }
  double default_margin() const override { return default_margin_; }

  std::vector<PlanarFace> faces(double margin) const override {
    std::vector<PlanarFace> out;
    for (std::size_t i = 0; i + 1 < s_vertex_.size(); ++i) {
      if (!(2.0 * margin < s_vertex_[i + 1] - s_vertex_[i]))
        throw std::invalid_argument("shape margin " + std::to_string(margin) + " leaves nothing of face " +
                                    names_[i]);
      PlanarFace f;
      f.name = names_[i];
      f.s_begin = s_vertex_[i];
      f.s_end = s_vertex_[i + 1];
      f.s_lo = f.s_begin + margin;
      f.s_hi = f.s_end - margin;
      out.push_back(f);
    }
    return out;
  }

  BoundaryPoint eval(double w) const override {
    const auto it = std::upper_bound(s_vertex_.begin(), s_vertex_.end(), w);
    const int i = std::clamp(static_cast<int>(it - s_vertex_.begin()) - 1, 0, static_cast<int>(names_.size()) - 1);
    const Vec2& a = vertices_[i];
    const Vec2& c = vertices_[(i + 1) % vertices_.size()];
    const Vec2 t = (c - a) / (s_vertex_[i + 1] - s_vertex_[i]);
    BoundaryPoint b;
    b.p = a + (w - s_vertex_[i]) * t;
    b.n = Vec2(-t.y(), t.x());  // CCW boundary: the inward normal is the tangent turned left
    b.dp_ds = t;
    b.dn_ds.setZero();
    return b;
  }

  double signed_distance(const Vec2& p_O) const override {
    double d = std::numeric_limits<double>::infinity();
    bool in = true;
    const std::size_t m = vertices_.size();
    for (std::size_t i = 0; i < m; ++i) {
      const Vec2& a = vertices_[i];
      const Vec2& c = vertices_[(i + 1) % m];
      double t;
      d = std::min(d, point_segment_distance(p_O, a, c, t));
      if (!(cross2(c - a, p_O - a) > 0.0)) in = false;
    }
    return in ? -d : d;
  }

  double project(const Vec2& p_O) const override {
    double best = std::numeric_limits<double>::infinity(), s_best = 0.0;
    const std::size_t m = vertices_.size();
    for (std::size_t i = 0; i < m; ++i) {
      double t;
      const double d = point_segment_distance(p_O, vertices_[i], vertices_[(i + 1) % m], t);
      if (d < best) {
        best = d;
        s_best = s_vertex_[i] + t * (s_vertex_[i + 1] - s_vertex_[i]);
      }
    }
    return s_best;
  }

  // Boost.Geometry's distance when apart; the separating-axis depth when they overlap.
  double segment_distance(const Vec2& a, const Vec2& b) const override {
    const BSegment seg(bp(a), bp(b));
    BPolygon poly;
    for (const Vec2& v : vertices_) bg::append(poly.outer(), bp(v));
    bg::append(poly.outer(), bp(vertices_.front()));
    if (bg::intersects(seg, poly)) return -std::max(0.0, sat_depth(a, b, vertices_));
    return bg::distance(seg, poly);
  }

  std::vector<Vec2> outline(int /*segments*/) const override {
    std::vector<Vec2> pts = vertices_;
    pts.push_back(pts.front());
    return pts;
  }

  double extent() const override {
    Vec2 lo = vertices_.front(), hi = lo;
    for (const Vec2& v : vertices_) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    return (hi - lo).maxCoeff();
  }

  PlanarCollider collider() const override { return {vertices_, 0.0}; }
  const std::vector<Vec2>& vertices() const override { return vertices_; }

 protected:
  // For a subclass that checks its own parameters: the vertices are taken as given.
  PolygonCurve(std::vector<Vec2> vertices, std::vector<std::string> names)
      : vertices_(std::move(vertices)), names_(std::move(names)) {
    init();
  }

 private:
  void init() {
    s_vertex_.assign(1, 0.0);
    double min_edge = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < vertices_.size(); ++i) {
      const double len = (vertices_[(i + 1) % vertices_.size()] - vertices_[i]).norm();
      min_edge = std::min(min_edge, len);
      s_vertex_.push_back(s_vertex_.back() + len);
      bounding_radius_ = std::max(bounding_radius_, vertices_[i].norm());
    }
    // Clamped so that it leaves at least half of the shortest face usable.
    default_margin_ = std::min(kDefaultMarginFraction * bounding_radius_, 0.25 * min_edge);
  }

  std::vector<Vec2> vertices_;
  std::vector<std::string> names_;
  std::vector<double> s_vertex_;  // arc length at each vertex, plus the perimeter at the end
  double bounding_radius_ = 0.0;
  double default_margin_ = 0.0;
};

// Box [w, h] centred on O: the polygon of its corners (w/2, -h/2), (w/2, h/2), (-w/2, h/2),
// (-w/2, -h/2), so s = 0 at the bottom-right corner, faces "right", "top", "left", "bottom".
class BoxCurve : public PolygonCurve {
 public:
  BoxCurve(double w, double h) : PolygonCurve(corners(w, h), {"right", "top", "left", "bottom"}), w_(w), h_(h) {}

  ShapeType type() const override { return ShapeType::Box; }
  double extent() const override { return std::max(w_, h_); }

 private:
  static std::vector<Vec2> corners(double w, double h) {
    if (!(w > 0.0) || !(h > 0.0) || !std::isfinite(w) || !std::isfinite(h))
      throw std::invalid_argument("planar box: expected size [w, h] > 0, found [" + std::to_string(w) + ", " +
                                  std::to_string(h) + "]");
    return {Vec2(w / 2, -h / 2), Vec2(w / 2, h / 2), Vec2(-w / 2, h / 2), Vec2(-w / 2, -h / 2)};
  }

  double w_, h_;
};

// Circle of radius r about O, s = 0 at (r, 0), one face "arc" with no corners (margin 0). With
// the angle a = s / r:
//   p = r (cos a, sin a),  n = -(cos a, sin a),  dp/ds = (-sin a, cos a),  dn/ds = -dp/ds / r.
class CircleCurve : public PlanarCurve {
 public:
  explicit CircleCurve(double r) : r_(r) {
    if (!(r_ > 0.0) || !std::isfinite(r_))
      throw std::invalid_argument("circle: expected radius > 0, found " + std::to_string(r_));
  }

  ShapeType type() const override { return ShapeType::Circle; }
  double perimeter() const override { return kTwoPi * r_; }
  double bounding_radius() const override { return r_; }
  double default_margin() const override { return 0.0; }
  std::vector<PlanarFace> faces(double /*margin*/) const override {
    return {PlanarFace{"arc", 0.0, perimeter(), 0.0, perimeter()}};  // a circle has no corners
  }

  BoundaryPoint eval(double w) const override {
    const double a = w / r_;
    const Vec2 radial(std::cos(a), std::sin(a));
    const Vec2 tangent(-std::sin(a), std::cos(a));
    BoundaryPoint b;
    b.p = r_ * radial;
    b.n = -radial;
    b.dp_ds = tangent;
    b.dn_ds = -tangent / r_;  // d(-radial)/ds = -(1/r) tangent: curvature 1/r
    return b;
  }

  double signed_distance(const Vec2& p_O) const override { return p_O.norm() - r_; }
  double project(const Vec2& p_O) const override {
    if (p_O.norm() == 0.0) return 0.0;
    return r_ * wrap_angle(std::atan2(p_O.y(), p_O.x()));
  }
  // Exact: the distance from O to the segment, less r.
  double segment_distance(const Vec2& a, const Vec2& b) const override {
    return bg::distance(BPoint(0.0, 0.0), BSegment(bp(a), bp(b))) - r_;
  }
  // segments + 1 points at angles 2 pi i / segments, i = 0 .. segments.
  std::vector<Vec2> outline(int segments) const override {
    std::vector<Vec2> pts;
    for (int i = 0; i <= segments; ++i) {
      const double a = 2.0 * kPi * i / segments;
      pts.emplace_back(r_ * std::cos(a), r_ * std::sin(a));
    }
    return pts;
  }
  double extent() const override { return 2.0 * r_; }
  PlanarCollider collider() const override { return {{}, r_}; }
  bool rotationally_symmetric() const override { return true; }
  double radius() const override { return r_; }

 private:
  double r_;
};

}  // namespace

const std::vector<Vec2>& PlanarCurve::vertices() const {
  static const std::vector<Vec2> none;
  return none;
}

std::shared_ptr<const PlanarCurve> make_planar_curve(const ShapeSpec& spec) {
  switch (spec.type) {
    case ShapeType::Box: return std::make_shared<BoxCurve>(spec.size.x(), spec.size.y());
    case ShapeType::Polygon: return std::make_shared<PolygonCurve>(spec.vertices);
    case ShapeType::Circle: return std::make_shared<CircleCurve>(spec.radius);
    default: throw std::invalid_argument("planar shape: expected box, circle or polygon");
  }
}

// ---------------------------------------------------------------------------------------------
// PlanarShape

PlanarShape::PlanarShape(const ShapeSpec& spec) : curve_(make_planar_curve(spec)) {
  margin_ = curve_->default_margin();
  faces_ = curve_->faces(margin_);
}

void PlanarShape::set_margin(double margin) {
  if (!(margin >= 0.0) || !std::isfinite(margin))
    throw std::invalid_argument("shape margin: expected a finite value >= 0, found " + std::to_string(margin));
  faces_ = curve_->faces(margin);  // throws before anything changes
  margin_ = margin;
}

double PlanarShape::wrap(double s) const {
  if (!std::isfinite(s)) throw std::invalid_argument("arc length: expected a finite value");
  const double perimeter = curve_->perimeter();
  double w = std::fmod(s, perimeter);
  if (w < 0.0) w += perimeter;
  if (w >= perimeter) w = 0.0;  // fmod rounding
  return w;
}

int PlanarShape::face_index_at(double s) const {
  const double w = wrap(s);
  const auto it = std::upper_bound(faces_.begin(), faces_.end(), w,
                                   [](double x, const PlanarFace& f) { return x < f.s_begin; });
  const int i = static_cast<int>(it - faces_.begin()) - 1;
  return std::clamp(i, 0, static_cast<int>(faces_.size()) - 1);
}

bool PlanarShape::usable(double s) const {
  const double w = wrap(s);
  const PlanarFace& f = faces_[face_index_at(w)];
  return w >= f.s_lo && w <= f.s_hi;
}

const PlanarFace& PlanarShape::face(const std::string& name) const {
  for (const auto& f : faces_)
    if (f.name == name) return f;
  throw std::out_of_range("shape has no face named '" + name + "'");
}

double PlanarShape::signed_distance(const Eigen::Ref<const Vec2>& p_O) const {
  if (!finite2(p_O)) throw std::invalid_argument("signed_distance: point is not finite");
  return curve_->signed_distance(p_O);
}

double PlanarShape::boundary_distance(const Eigen::Ref<const Vec2>& p_O) const {
  return std::abs(signed_distance(p_O));
}

double PlanarShape::project(const Eigen::Ref<const Vec2>& p_O) const {
  if (!finite2(p_O)) throw std::invalid_argument("project: point is not finite");
  return wrap(curve_->project(p_O));
}

}  // namespace regrasp
