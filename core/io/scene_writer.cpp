#include "core/io/scene_writer.hpp"

#include "core/constants.hpp"
#include "core/io/json_numbers.hpp"

#include <stdexcept>

namespace regrasp::io {
namespace {

Json rows_json(const Mat3& m) {
  Json a = Json::array();
  for (int r = 0; r < 3; ++r) a.push_back(numbers_json(m.row(r).transpose()));
  return a;
}

Json quaternion_json(const Quat& q) { return Json::array({q.w(), q.x(), q.y(), q.z()}); }

Json finger_json(const Finger& f, int dimension) {
  Json out;
  out["name"] = f.name;
  if (dimension == 2) {
    out["base"] = numbers_json(f.base);
    out["base_angle"] = f.base_angle;
    Json links = Json::array();
    for (const PlanarLink& l : f.planar_links)
      links.push_back({{"length", l.length}, {"mass", l.mass}, {"inertia", l.inertia}, {"com", l.com}});
    out["links"] = links;
    if (f.elbow_auto)
      out["elbow"] = "auto";
    else
      out["elbow"] = f.elbow;
  } else {
    out["base"] = {{"position", numbers_json(f.base_position)}, {"quaternion", quaternion_json(f.base_rotation)}};
    Json joints = Json::array();
    for (const SpatialJoint& j : f.joints)
      joints.push_back({{"origin", numbers_json(j.origin)}, {"axis", numbers_json(j.axis)}});
    out["joints"] = joints;
    Json links = Json::array();
    for (const SpatialLink& l : f.links)
      links.push_back({{"mass", l.mass}, {"com", numbers_json(l.com)}, {"inertia", rows_json(l.inertia)}});
    out["links"] = links;
    out["tip"] = numbers_json(f.tip);
    out["q_seed"] = numbers_json(f.q_seed);
  }
  if (!f.joint_limits.empty()) {
    Json jl = Json::array();
    for (const JointLimit& l : f.joint_limits) jl.push_back(Json::array({l.lo, l.hi}));
    out["joint_limits"] = jl;
  }
  if (!f.torque_limits.empty()) out["torque_limits"] = f.torque_limits;
  out["link_radius"] = f.link_radius;
  return out;
}

Json shape_json(const ShapeSpec& s, int dimension) {
  switch (s.type) {
    case ShapeType::Box: return {{"type", "box"}, {"size", numbers_json(s.size.head(dimension))}};
    case ShapeType::Circle: return {{"type", "circle"}, {"radius", s.radius}};
    case ShapeType::Sphere: return {{"type", "sphere"}, {"radius", s.radius}};
    case ShapeType::Cylinder: return {{"type", "cylinder"}, {"radius", s.radius}, {"height", s.height}};
    case ShapeType::Polygon: {
      Json vs = Json::array();
      for (const Vec2& v : s.vertices) vs.push_back(numbers_json(v));
      return {{"type", "polygon"}, {"vertices", vs}};
    }
  }
  throw std::logic_error("scene_to_json: unknown shape type");
}

double degrees(double rad) { return rad * 180.0 / kPi; }

}  // namespace

Json scene_to_json(const Scene& s) {
  const int d = s.dimension;
  Json out;
  out["dimension"] = d;
  out["gravity"] = numbers_json(s.gravity.head(d));
  Json fingers = Json::array();
  for (const Finger& f : s.fingers) fingers.push_back(finger_json(f, d));
  out["hand"] = {{"fingers", fingers}};
  Json obj;
  obj["mass"] = s.object.mass;
  obj["inertia"] = d == 2 ? Json(s.object.inertia_planar) : rows_json(s.object.inertia);
  obj["shape"] = shape_json(s.object.shape, d);
  obj["friction"] = s.object.friction;
  out["object"] = obj;
  if (s.weights.size() > 0) out["weights"] = numbers_json(s.weights);
  out["output_point"] = numbers_json(s.output_point.head(d));
  return out;
}

Json pose_to_json(const Pose& p, int dimension) {
  if (dimension == 2) return Json::array({p.position.x(), p.position.y(), p.phi});
  return {{"position", numbers_json(p.position)}, {"quaternion", quaternion_json(Quat(p.R))}};
}

Json grasp_to_json(const GraspFile& g) {
  Json out = scene_to_json(g.scene);
  out["pose"] = pose_to_json(g.grasp.pose, g.scene.dimension);
  Json contacts = Json::array();
  for (const Contact& c : g.grasp.contacts) {
    const auto i = static_cast<std::size_t>(c.finger);
    contacts.push_back({{"finger", i < g.scene.fingers.size() ? g.scene.fingers[i].name : std::string("?")},
                        {"point", numbers_json(c.p_OC.head(g.scene.dimension))}});
  }
  out["contacts"] = contacts;
  return out;
}

Json manipulation_task_to_json(const ManipulationTask& t) {
  const int d = t.scene.dimension;
  Json out = scene_to_json(t.scene);
  Json motion;
  motion["start"] = pose_to_json(t.motion.start, d);
  motion["rotate_deg"] = degrees(t.motion.rotate);
  motion["duration"] = t.motion.duration;
  if (d == 3) motion["axis"] = numbers_json(t.motion.axis);
  out["motion"] = motion;
  Json phases = Json::array();
  for (const Phase& p : t.phases) {
    Json from = p.movable() ? Json::array({degrees(p.from_lo), degrees(p.from_hi)}) : Json(degrees(p.from));
    phases.push_back({{"from_deg", from}, {"weights", numbers_json(p.weights)}});
  }
  out["phases"] = phases;
  out["grasp_size"] = t.grasp_size;
  if (!t.initial_fingers.empty()) {
    Json names = Json::array();
    for (int i : t.initial_fingers) {
      const auto k = static_cast<std::size_t>(i);
      names.push_back(k < t.scene.fingers.size() ? t.scene.fingers[k].name : std::string("?"));
    }
    out["initial_fingers"] = names;
  }
  return out;
}

}  // namespace regrasp::io
