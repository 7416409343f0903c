// Reader of the optimisation file (format in optimizer_io.hpp).
#include "planner/optimizer_io.hpp"

#include "core/io/json_numbers.hpp"
#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace regrasp::planner {

namespace {

using io::Node;

std::vector<std::string> face_names(const Scene& scene) { return face_names(scene.object.shape, scene.dimension); }

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

FreeContact read_free_contact(const Node& node, const Scene& scene, std::vector<bool>& used) {
  node.allow_only({"finger", "point", "faces"});
  const Node fn = node.get("finger");
  const std::string name = fn.string();
  FreeContact c;
  c.finger = scene.finger_index(name);
  if (c.finger < 0) fn.fail("contact names unknown finger \"" + name + "\"");
  if (used[static_cast<std::size_t>(c.finger)]) fn.fail("finger \"" + name + "\" is in contact twice");
  used[static_cast<std::size_t>(c.finger)] = true;
  if (auto faces = node.find("faces")) {
    const std::vector<std::string> names = face_names(scene);
    if (faces->size() == 0) faces->fail("expected at least one face name (or omit \"faces\")");
    for (std::size_t i = 0; i < faces->size(); ++i) {
      const Node f = faces->at(i);
      const std::string fname = f.string();
      if (std::find(names.begin(), names.end(), fname) == names.end())
        f.fail("unknown face \"" + fname + "\" (faces of this shape: " + join(names) + ")");
      if (std::find(c.faces.begin(), c.faces.end(), fname) != c.faces.end())
        f.fail("face \"" + fname + "\" is listed twice");
      c.faces.push_back(fname);
    }
  }
  return c;
}

int pose_component(const Node& node, int dimension) {
  const std::string s = node.string();
  const std::vector<std::string> names = dimension == 2 ? std::vector<std::string>{"x", "y", "phi"}
                                                        : std::vector<std::string>{"x", "y", "z", "rx", "ry", "rz"};
  const auto it = std::find(names.begin(), names.end(), s);
  if (it == names.end()) node.fail("unknown pose component \"" + s + "\" (expected one of " + join(names) + ")");
  return static_cast<int>(it - names.begin());
}

MapAxis read_axis(const Node& node, MapAxis axis) {
  node.allow_only({"lo", "hi", "count"});
  if (auto lo = node.find("lo")) axis.lo = lo->number();
  if (auto hi = node.find("hi")) axis.hi = hi->number();
  if (auto n = node.find("count")) {
    axis.count = n->integer();
    if (axis.count < 2 || axis.count > 10000) n->fail("expected a count from 2 to 10000");
  }
  if (!(axis.lo < axis.hi)) node.fail("expected lo < hi");
  return axis;
}

}  // namespace

OptimizeFile parse_optimize_file(const io::Json& doc) {
  const Node root(doc, "");
  root.allow_only({"dimension", "gravity", "hand", "object", "weights", "output_point", "description", "pose",
                   "contacts", "free_pose", "feasibility", "measure", "optimizer", "map"});
  OptimizeFile f;
  f.scene = read_scene(root, /*weights_required=*/true, /*elbow_auto_allowed=*/false);
  const Scene& scene = f.scene;
  OptimizeRequest& r = f.request;
  r.pose = io::read_pose(root.get("pose"), scene.dimension);
  r.weights = scene.weights;

  const Node contacts = root.get("contacts");
  if (contacts.size() == 0) contacts.fail("expected at least one contact");
  if (contacts.size() > static_cast<std::size_t>(kMaxContacts))
    contacts.fail("at most " + std::to_string(kMaxContacts) + " contacts are supported");
  std::vector<bool> used(scene.fingers.size(), false);
  std::vector<int> order;  // finger of each contact in file order (for the map)
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const Node c = contacts.at(i);
    c.expect_object();
    const std::optional<Node> point = c.find("point");
    if (point && point->value().is_string()) {
      if (point->string() != "free") point->fail("expected a point [..] or \"free\", found " + io::brief(point->value()));
      r.free.push_back(read_free_contact(c, scene, used));
      order.push_back(r.free.back().finger);
    } else {
      if (c.has("faces")) c.get("faces").fail("\"faces\" is only allowed with \"point\": \"free\"");
      r.fixed.push_back(io::read_contact(c, scene, used));
      order.push_back(r.fixed.back().finger);
    }
  }

  if (auto fp = root.find("free_pose")) {
    std::set<int> seen;
    for (std::size_t i = 0; i < fp->size(); ++i) {
      const Node e = fp->at(i);
      e.allow_only({"component", "lo", "hi"});
      FreePoseComponent p;
      p.index = pose_component(e.get("component"), scene.dimension);
      if (!seen.insert(p.index).second) e.get("component").fail("pose component listed twice");
      p.lo = e.get("lo").number();
      p.hi = e.get("hi").number();
      if (!(p.lo < p.hi)) e.fail("expected lo < hi");
      r.free_pose.push_back(p);
    }
  }

  if (auto fe = root.find("feasibility")) {
    fe->allow_only({"f_min", "holding_margin", "min_epsilon", "min_clearance", "check_collisions",
                    "check_force_closure", "object_acceleration"});
    FeasibilityOptions& o = r.feasibility;
    if (auto v = fe->find("f_min")) o.f_min = v->non_negative();
    if (auto v = fe->find("holding_margin")) o.holding_margin = v->non_negative();
    if (auto v = fe->find("min_epsilon")) o.min_epsilon = v->non_negative();
    if (auto v = fe->find("min_clearance")) o.min_clearance = v->non_negative();
    if (auto v = fe->find("check_collisions")) o.check_collisions = v->boolean();
    if (auto v = fe->find("check_force_closure")) o.check_force_closure = v->boolean();
    if (auto v = fe->find("object_acceleration"))
      o.object_acceleration = v->vector(static_cast<std::size_t>(scene.pose_dim()));
  }

  if (auto m = root.find("measure")) r.feasibility.measure = io::read_measure_scale(*m, scene);

  if (auto op = root.find("optimizer")) {
    op->allow_only({"starts", "max_iterations", "samples_per_variable"});
    auto positive_count = [](const Node& n) {
      const int v = n.integer();
      if (v < 1) n.fail("expected an integer >= 1");
      return v;
    };
    if (auto v = op->find("starts")) r.starts = positive_count(*v);
    if (auto v = op->find("max_iterations")) r.max_iterations = positive_count(*v);
    if (auto v = op->find("samples_per_variable")) r.samples_per_variable = positive_count(*v);
  }

  // Map defaults, then the "map" block.
  if (scene.dimension == 2 && scene.object.shape.type == ShapeType::Box && order.size() >= 2) {
    const PlanarShape shape(scene.object.shape);
    const PlanarFace& left = shape.face("left");
    const double a = shape.eval(left.s_lo).p.y(), b = shape.eval(left.s_hi).p.y();
    f.map.y_c = {std::min(a, b), std::max(a, b), 200};
    double reach = 1e300;
    for (int k = 0; k < 2; ++k) {
      const Finger& fi = scene.fingers[static_cast<std::size_t>(order[static_cast<std::size_t>(k)])];
      reach = std::min(reach, fi.planar_links[0].length + fi.planar_links[1].length);
    }
    f.map.y_t = {std::min(0.2, 0.5 * reach), reach, 200};
    f.map.left = order[0];
    f.map.right = order[1];
  }
  if (auto m = root.find("map")) {
    m->allow_only({"y_t", "y_c", "threads"});
    if (scene.dimension != 2) m->fail("the pinch map is planar only");
    if (scene.object.shape.type != ShapeType::Box) m->fail("the pinch map needs a box object");
    if (order.size() < 2) m->fail("the pinch map needs two contacts (the two fingers of the pinch)");
    if (auto a = m->find("y_t")) f.map.y_t = read_axis(*a, f.map.y_t);
    if (auto a = m->find("y_c")) f.map.y_c = read_axis(*a, f.map.y_c);
    if (auto t = m->find("threads")) {
      f.map.threads = t->integer();
      if (f.map.threads < 0 || f.map.threads > 256) t->fail("expected 0 (automatic) to 256 threads");
    }
    f.has_map = true;
  }
  return f;
}

OptimizeFile read_optimize_file(const std::string& filename) { return parse_optimize_file(io::read_file_strict(filename)); }

namespace {

io::Json pose_json(const Pose& p, int dimension) {
  if (dimension == 2) return {p.position.x(), p.position.y(), p.phi};
  const Quat q(p.R);
  return {{"position", {p.position.x(), p.position.y(), p.position.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace

io::Json optimize_result_to_json(const OptimizeFile& f, const OptimizeResult& result) {
  const Scene& s = f.scene;
  io::Json out;
  io::Json contacts = io::Json::array();
  const std::size_t nfixed = f.request.fixed.size();
  for (std::size_t i = 0; i < result.contacts.size(); ++i) {
    const Contact& c = result.contacts[i];
    io::Json cj;
    cj["finger"] = s.fingers[static_cast<std::size_t>(c.finger)].name;
    cj["point"] = io::numbers_json(c.p_OC.head(s.dimension));
    cj["free"] = i >= nfixed;
    if (i >= nfixed) cj["face"] = result.faces[i - nfixed];
    const Eigen::Index c2 = s.contact_dim();
    cj["force"] = io::numbers_json(result.check.contact_forces.segment(c2 * static_cast<Eigen::Index>(i), c2));
    cj["joint_angles"] = io::numbers_json(result.check.q.row(static_cast<Eigen::Index>(i)).transpose());
    contacts.push_back(cj);
  }
  out["contacts"] = contacts;
  out["pose"] = pose_json(result.pose, s.dimension);
  out["mu_T"] = result.mu_T;
  if (f.request.feasibility.measure != MeasureScale::Raw) out["measure"] = measure_scale_name(f.request.feasibility.measure);
  out["internal_force"] = io::numbers_json(result.check.lambda);
  out["holding_margin"] = result.check.holding_margin;
  out["epsilon"] = result.check.epsilon;
  if (std::isfinite(result.check.clearance)) out["clearance"] = result.check.clearance;
  out["torques"] = io::numbers_json(result.check.tau);
  out["status"] = planner::status_name(result.status);
  out["ipopt_status"] = result.ipopt_status;
  out["evaluations"] = result.evaluations;
  out["sample_evaluations"] = result.samples;
  out["starts"] = result.starts_used;
  return out;
}

}  // namespace regrasp::planner
