#include "core/io/scene_io.hpp"

#include "core/constants.hpp"
#include "core/shape.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <set>

namespace regrasp::io {

namespace {
constexpr double kUnitQuaternionTolerance = 1e-6;
constexpr double kAxisUnitTolerance = 1e-6;

Vec3 vec3_of(const Node& node, int dimension) {
  const Eigen::VectorXd v = node.vector(static_cast<std::size_t>(dimension));
  Vec3 out = Vec3::Zero();
  out.head(dimension) = v;
  return out;
}

Quat read_quaternion(const Node& node) {
  const Eigen::VectorXd q = node.vector(4);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kUnitQuaternionTolerance)
    node.fail("expected a unit quaternion [w, x, y, z], found norm " + std::to_string(norm));
  return Quat(q[0], q[1], q[2], q[3]).normalized();
}

Mat3 read_inertia3(const Node& node) {
  const Mat3 I = node.matrix3();
  if ((I - I.transpose()).cwiseAbs().maxCoeff() > 1e-9 * std::max(1.0, I.cwiseAbs().maxCoeff()))
    node.fail("inertia matrix is not symmetric");
  Eigen::SelfAdjointEigenSolver<Mat3> eig(I);
  if (!(eig.eigenvalues().minCoeff() > 0.0)) node.fail("inertia matrix is not positive definite");
  return I;
}

std::vector<JointLimit> read_joint_limits(const Node& node, int dofs) {
  node.expect_size(static_cast<std::size_t>(dofs));
  std::vector<JointLimit> out;
  for (int i = 0; i < dofs; ++i) {
    const Node lim = node.at(static_cast<std::size_t>(i));
    const Eigen::VectorXd v = lim.vector(2);
    if (!(v[0] < v[1])) lim.fail("expected [lo, hi] with lo < hi");
    out.push_back({v[0], v[1]});
  }
  return out;
}

std::vector<double> read_torque_limits(const Node& node, int dofs) {
  node.expect_size(static_cast<std::size_t>(dofs));
  std::vector<double> out;
  for (int i = 0; i < dofs; ++i) out.push_back(node.at(static_cast<std::size_t>(i)).positive());
  return out;
}

Finger read_planar_finger(const Node& node, bool elbow_auto_allowed) {
  node.allow_only({"name", "base", "base_angle", "links", "elbow", "joint_limits", "torque_limits",
                   "link_radius"});
  Finger f;
  f.name = node.get("name").string();
  const Eigen::VectorXd base = node.get("base").vector(2);
  f.base = base;
  if (auto a = node.find("base_angle")) f.base_angle = a->number();
  const Node links = node.get("links");
  links.expect_size(2);
  for (std::size_t i = 0; i < 2; ++i) {
    const Node l = links.at(i);
    l.allow_only({"length", "mass", "inertia", "com"});
    PlanarLink pl;
    pl.length = l.get("length").positive();
    pl.mass = l.get("mass").positive();
    pl.inertia = l.get("inertia").positive();
    if (auto c = l.find("com")) {
      pl.com = c->number();
      if (pl.com < 0.0 || pl.com > 1.0) c->fail("expected a fraction in [0, 1], found " + brief(c->value()));
    }
    f.planar_links.push_back(pl);
  }
  const Node elbow = node.get("elbow");
  if (elbow.value().is_string()) {
    if (elbow.value().get<std::string>() != "auto")
      elbow.fail("expected +1, -1 or \"auto\", found " + brief(elbow.value()));
    if (!elbow_auto_allowed)
      elbow.fail("\"auto\" is for the tasks of regrasp plan, which chooses the branch; here give +1 or -1");
    f.elbow_auto = true;
  } else {
    f.elbow = elbow.integer();
    if (f.elbow != 1 && f.elbow != -1)
      elbow.fail(std::string(elbow_auto_allowed ? "expected +1, -1 or \"auto\"" : "expected +1 or -1") + ", found " +
                 brief(elbow.value()));
  }
  if (auto jl = node.find("joint_limits")) f.joint_limits = read_joint_limits(*jl, 2);
  if (auto tl = node.find("torque_limits")) f.torque_limits = read_torque_limits(*tl, 2);
  if (auto r = node.find("link_radius")) f.link_radius = r->non_negative();
  make_planar_chain(f);
  return f;
}

Finger read_spatial_finger(const Node& node) {
  node.allow_only({"name", "base", "joints", "links", "tip", "q_seed", "joint_limits",
                   "torque_limits", "link_radius"});
  Finger f;
  f.name = node.get("name").string();
  const Node base = node.get("base");
  base.allow_only({"position", "quaternion"});
  f.base_position = vec3_of(base.get("position"), 3);
  if (auto q = base.find("quaternion")) f.base_rotation = read_quaternion(*q);
  const Node joints = node.get("joints");
  joints.expect_size(3);
  for (std::size_t i = 0; i < 3; ++i) {
    const Node j = joints.at(i);
    j.allow_only({"origin", "axis"});
    SpatialJoint sj;
    sj.origin = vec3_of(j.get("origin"), 3);
    const Node axis = j.get("axis");
    sj.axis = vec3_of(axis, 3);
    if (std::abs(sj.axis.norm() - 1.0) > kAxisUnitTolerance)
      axis.fail("expected a unit axis, found norm " + std::to_string(sj.axis.norm()));
    sj.axis.normalize();
    f.joints.push_back(sj);
  }
  const Node links = node.get("links");
  links.expect_size(3);
  for (std::size_t i = 0; i < 3; ++i) {
    const Node l = links.at(i);
    l.allow_only({"mass", "com", "inertia"});
    SpatialLink sl;
    sl.mass = l.get("mass").positive();
    sl.com = vec3_of(l.get("com"), 3);
    sl.inertia = read_inertia3(l.get("inertia"));
    f.links.push_back(sl);
  }
  f.tip = vec3_of(node.get("tip"), 3);
  if (auto qs = node.find("q_seed")) f.q_seed = vec3_of(*qs, 3);
  if (auto jl = node.find("joint_limits")) f.joint_limits = read_joint_limits(*jl, 3);
  if (auto tl = node.find("torque_limits")) f.torque_limits = read_torque_limits(*tl, 3);
  if (auto r = node.find("link_radius")) f.link_radius = r->non_negative();
  return f;
}

ShapeSpec read_shape(const Node& node, int dimension) {
  node.expect_object();
  const Node type = node.get("type");
  const std::string t = type.string();
  ShapeSpec s;
  if (t == "box") {
    node.allow_only({"type", "size"});
    s.type = ShapeType::Box;
    const Node size = node.get("size");
    size.expect_size(static_cast<std::size_t>(dimension));
    s.size = Vec3::Zero();
    for (int i = 0; i < dimension; ++i) s.size[i] = size.at(static_cast<std::size_t>(i)).positive();
  } else if (t == "circle" && dimension == 2) {
    node.allow_only({"type", "radius"});
    s.type = ShapeType::Circle;
    s.radius = node.get("radius").positive();
  } else if (t == "polygon" && dimension == 2) {
    node.allow_only({"type", "vertices"});
    s.type = ShapeType::Polygon;
    const Node vs = node.get("vertices");
    if (vs.size() < 3) vs.fail("expected at least 3 vertices, found " + std::to_string(vs.size()));
    for (std::size_t i = 0; i < vs.size(); ++i) s.vertices.push_back(vs.at(i).vector(2));
  } else if (t == "cylinder" && dimension == 3) {
    node.allow_only({"type", "radius", "height"});
    s.type = ShapeType::Cylinder;
    s.radius = node.get("radius").positive();
    s.height = node.get("height").positive();
  } else if (t == "sphere" && dimension == 3) {
    node.allow_only({"type", "radius"});
    s.type = ShapeType::Sphere;
    s.radius = node.get("radius").positive();
  } else {
    type.fail("unknown shape type \"" + t + "\" for dimension " + std::to_string(dimension) +
              (dimension == 2 ? " (expected box, circle or polygon)" : " (expected box, cylinder or sphere)"));
  }
  // Let the boundary map validate what it needs (convex CCW polygon, ...).
  try {
    if (dimension == 2) (void)PlanarShape(s);
    else (void)SpatialShape(s);
  } catch (const std::invalid_argument& e) {
    node.fail(e.what());
  }
  return s;
}

Object read_object(const Node& node, int dimension) {
  node.allow_only({"mass", "inertia", "shape", "friction"});
  Object o;
  o.mass = node.get("mass").positive();
  if (dimension == 2) o.inertia_planar = node.get("inertia").positive();
  else o.inertia = read_inertia3(node.get("inertia"));
  o.shape = read_shape(node.get("shape"), dimension);
  if (auto mu = node.find("friction")) o.friction = mu->positive();
  return o;
}
}  // namespace

Vec3 read_point(const Node& node, int dimension) { return vec3_of(node, dimension); }

MeasureScale read_measure_scale(const Node& node, const Scene& scene) {
  const std::optional<MeasureScale> m = measure_scale_from_name(node.string());
  if (!m) node.fail("expected \"raw\" or \"time_normalised\", found " + brief(node.value()));
  // The characteristic time comes from the gravity stiffness G (core/measure.hpp).
  if (*m == MeasureScale::TimeNormalised && scene.gravity.head(scene.dimension).squaredNorm() == 0.0)
    node.fail("the time-normalised measure needs gravity (its time scale is 1 / sqrt(rho(Lambda_O G))), found gravity zero");
  return *m;
}

Eigen::VectorXd read_weights(const Node& node, int dimension) {
  const std::size_t n = dimension == 2 ? 3 : 6;
  node.expect_size(n);
  Eigen::VectorXd w(static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) w[static_cast<Eigen::Index>(i)] = node.at(i).positive();
  return w;
}

Scene read_scene(const Node& root, bool weights_required, bool elbow_auto_allowed) {
  root.expect_object();
  Scene s;
  if (auto d = root.find("dimension")) {
    s.dimension = d->integer();
    if (s.dimension != 2 && s.dimension != 3) d->fail("expected 2 or 3, found " + brief(d->value()));
  }
  s.gravity = s.dimension == 2 ? Vec3(0.0, -9.81, 0.0) : Vec3(0.0, 0.0, -9.81);
  if (auto g = root.find("gravity")) s.gravity = vec3_of(*g, s.dimension);
  if (auto d = root.find("description")) (void)d->string();

  const Node hand = root.get("hand");
  hand.allow_only({"fingers"});
  const Node fingers = hand.get("fingers");
  if (fingers.size() == 0) fingers.fail("expected at least one finger");
  std::set<std::string> names;
  for (std::size_t i = 0; i < fingers.size(); ++i) {
    const Node fn = fingers.at(i);
    Finger f = s.dimension == 2 ? read_planar_finger(fn, elbow_auto_allowed) : read_spatial_finger(fn);
    if (!names.insert(f.name).second) fn.get("name").fail("duplicate finger name \"" + f.name + "\"");
    s.fingers.push_back(std::move(f));
  }
  s.object = read_object(root.get("object"), s.dimension);
  if (weights_required || root.has("weights")) s.weights = read_weights(root.get("weights"), s.dimension);
  if (auto op = root.find("output_point")) s.output_point = vec3_of(*op, s.dimension);
  return s;
}

void require_named_elbows(const Scene& scene, const std::string& root_path) {
  for (std::size_t i = 0; i < scene.fingers.size(); ++i)
    if (scene.fingers[i].elbow_auto)
      throw InputError(child_path(child_path(child_path(child_path(root_path, "hand"), "fingers"), i), "elbow"),
                       "a plan's task names each elbow (+1 or -1), the branch the plan was made with; "
                       "\"auto\" is for the tasks of regrasp plan");
}

Pose read_pose(const Node& node, int dimension) {
  if (dimension == 2) {
    const Eigen::VectorXd v = node.vector(3);
    return Pose::planar(v[0], v[1], v[2]);
  }
  node.expect_object();
  if (node.has("rpy")) {
    node.allow_only({"position", "rpy"});
    const Eigen::VectorXd rpy = node.get("rpy").vector(3);
    const Quat q = Eigen::AngleAxisd(rpy[2], Vec3::UnitZ()) * Eigen::AngleAxisd(rpy[1], Vec3::UnitY()) *
                   Eigen::AngleAxisd(rpy[0], Vec3::UnitX());
    return Pose::spatial(vec3_of(node.get("position"), 3), q);
  }
  node.allow_only({"position", "quaternion"});
  return Pose::spatial(vec3_of(node.get("position"), 3), read_quaternion(node.get("quaternion")));
}

Contact read_contact(const Node& node, const Scene& scene, std::vector<bool>& used) {
  node.allow_only({"finger", "point"});
  const Node fn = node.get("finger");
  const std::string name = fn.string();
  Contact c;
  c.finger = scene.finger_index(name);
  if (c.finger < 0) fn.fail("contact names unknown finger \"" + name + "\"");
  if (used[static_cast<std::size_t>(c.finger)]) fn.fail("finger \"" + name + "\" is in contact twice");
  used[static_cast<std::size_t>(c.finger)] = true;
  const Node pn = node.get("point");
  c.p_OC = vec3_of(pn, scene.dimension);
  const double d = scene.dimension == 2
                       ? PlanarShape(scene.object.shape).boundary_distance(c.p_OC.head<2>())
                       : SpatialShape(scene.object.shape).boundary_distance(c.p_OC);
  if (!(d <= kContactOnBoundaryTolerance))
    pn.fail("contact point is not on the object's boundary (distance " + std::to_string(d) + ")");
  return c;
}

GraspFile parse_grasp(const Json& doc) {
  const Node root(doc, "");
  root.allow_only({"dimension", "gravity", "hand", "object", "weights", "output_point", "description",
                   "pose", "contacts"});
  GraspFile g;
  g.scene = read_scene(root, /*weights_required=*/true, /*elbow_auto_allowed=*/false);
  g.grasp.pose = read_pose(root.get("pose"), g.scene.dimension);
  const Node contacts = root.get("contacts");
  if (contacts.size() == 0) contacts.fail("expected at least one contact");
  if (contacts.size() > static_cast<std::size_t>(kMaxContacts))
    contacts.fail("at most " + std::to_string(kMaxContacts) + " contacts are supported");
  std::vector<bool> used(g.scene.fingers.size(), false);
  for (std::size_t i = 0; i < contacts.size(); ++i)
    g.grasp.contacts.push_back(read_contact(contacts.at(i), g.scene, used));
  return g;
}

GraspFile read_grasp_file(const std::string& filename) { return parse_grasp(read_file_strict(filename)); }

ManipulationTask parse_manipulation_task(const Json& doc) { return parse_manipulation_task_at(doc, ""); }

ManipulationTask parse_manipulation_task_at(const Json& doc, const std::string& root_path) {
  return read_manipulation_task(Node(doc, root_path));
}

ManipulationTask read_manipulation_task(const Node& root) {
  root.allow_only({"dimension", "gravity", "hand", "object", "weights", "output_point", "description",
                   "motion", "phases", "grasp_size", "initial_fingers", "planner"});
  // The planner's settings are planner/task_io.hpp's to read; here only their shape is checked.
  if (auto pl = root.find("planner")) pl->expect_object();
  ManipulationTask t;
  t.scene = read_scene(root, /*weights_required=*/false, /*elbow_auto_allowed=*/true);
  const int dim = t.scene.dimension;

  const Node motion = root.get("motion");
  motion.allow_only({"start", "rotate_deg", "duration", "axis"});
  t.motion.start = read_pose(motion.get("start"), dim);
  t.motion.rotate = motion.get("rotate_deg").number() * kPi / 180.0;
  t.motion.duration = motion.get("duration").positive();
  if (auto ax = motion.find("axis")) {
    if (dim == 2) ax->fail("a planar motion rotates about z; remove \"axis\"");
    t.motion.axis = vec3_of(*ax, 3);
    // stableNorm: the plain norm of an axis near 1e308 overflows, and normalising by it left a
    // zero axis; that of one near 1e-200 underflows to 0.
    if (!(t.motion.axis.stableNorm() > 0.0)) ax->fail("expected a non-zero axis");
    t.motion.axis.stableNormalize();
  }
  if (t.motion.rotate == 0.0) motion.get("rotate_deg").fail("expected a non-zero rotation");

  const Node phases = root.get("phases");
  if (phases.size() == 0) phases.fail("expected at least one phase");
  const double total_deg = std::abs(motion.get("rotate_deg").number());
  // Switch angles: magnitudes rotated since the start (0, 30, 80, ...) or, for a clockwise motion
  // (rotate_deg < 0), signed angles (0, -30, -80, ...); not a mix. A switch is a number (fixed)
  // or a range [lo, hi] (the planner chooses it).
  int sign_seen = 0;  // +1 magnitudes, -1 signed negative, 0 none yet
  std::size_t sign_phase = 0;
  double previous_hi = -1.0;
  for (std::size_t i = 0; i < phases.size(); ++i) {
    const Node ph = phases.at(i);
    ph.allow_only({"from_deg", "weights"});
    const Node from = ph.get("from_deg");
    double lo = 0.0, hi = 0.0;
    if (from.value().is_array()) {
      if (i == 0) from.fail("the first phase starts at 0; a range is for a switch");
      if (from.size() != 2) from.fail("expected a switch angle or a range [lo, hi] of two numbers");
      lo = from.at(0).number();
      hi = from.at(1).number();
    } else {
      lo = hi = from.number();
    }
    if (i == 0 && lo != 0.0) from.fail("the first phase must start at 0, found " + brief(from.value()));
    // The sign form of this phase: both ends of a range share it.
    for (const double v : {lo, hi}) {
      if (v == 0.0) continue;
      const int sg = v > 0.0 ? 1 : -1;
      if (sg < 0 && t.motion.rotate > 0.0)
        from.fail("a negative switch angle needs a clockwise motion (rotate_deg < 0)");
      if (sign_seen != 0 && sg != sign_seen)
        from.fail("phases[" + std::to_string(sign_phase) + "] gives switch angles as " +
                  (sign_seen > 0 ? "magnitudes" : "signed angles") + ", this phase as " +
                  (sg > 0 ? "magnitudes" : "signed angles") + ": use one form");
      if (sign_seen == 0) sign_phase = i;
      sign_seen = sg;
    }
    double mlo = std::abs(lo), mhi = std::abs(hi);
    if (mlo > mhi) std::swap(mlo, mhi);
    if (from.value().is_array() && !(mhi > mlo))
      from.fail("expected a range [lo, hi] with lo != hi, found " + brief(from.value()));
    if (i > 0 && !(mlo > previous_hi))
      from.fail("phases must have " + std::string(sign_seen < 0 ? "decreasing" : "increasing") +
                " from_deg, and ranges must not overlap: " + brief(from.value()) + " after " +
                std::to_string(sign_seen < 0 ? -previous_hi : previous_hi));
    if (i > 0 && !(mhi < total_deg))
      from.fail("switch angle " + brief(from.value()) + " is not inside the motion (|rotate_deg| = " +
                std::to_string(total_deg) + ")");
    previous_hi = mhi;
    Phase p;
    p.from_lo = mlo * kPi / 180.0;
    p.from_hi = mhi * kPi / 180.0;
    p.from = 0.5 * (p.from_lo + p.from_hi);
    p.weights = read_weights(ph.get("weights"), dim);
    t.phases.push_back(p);
  }

  t.grasp_size = dim == 2 ? 2 : 3;
  if (auto gs = root.find("grasp_size")) {
    const int g = gs->integer();
    if (g < 1 || g > kMaxContacts) gs->fail("expected 1 to " + std::to_string(kMaxContacts) + ", found " + brief(gs->value()));
    if (g * dim < t.scene.pose_dim()) gs->fail("too few contacts to hold the object: " + std::to_string(g));
    t.grasp_size = g;
  }
  if (t.grasp_size >= static_cast<int>(t.scene.fingers.size()) && phases.size() > 1)
    root.get("hand").get("fingers").fail("a regrasp needs a free finger: " + std::to_string(t.scene.fingers.size()) +
                                         " fingers for grasp_size " + std::to_string(t.grasp_size));
  if (auto inf = root.find("initial_fingers")) {
    if (inf->size() != static_cast<std::size_t>(t.grasp_size))
      inf->fail("expected " + std::to_string(t.grasp_size) + " finger names (grasp_size)");
    std::set<int> seen;
    for (std::size_t i = 0; i < inf->size(); ++i) {
      const Node fn = inf->at(i);
      const std::string name = fn.string();
      const int idx = t.scene.finger_index(name);
      if (idx < 0) fn.fail("unknown finger \"" + name + "\"");
      if (!seen.insert(idx).second) fn.fail("finger \"" + name + "\" listed twice");
      t.initial_fingers.push_back(idx);
    }
  }
  return t;
}

}  // namespace regrasp::io
