// `regrasp export PLAN.json --format joint-trajectory|csv -o OUT [--contacts FILE] [--object FILE]`
//
// Turns a plan file (FORMATS.md "Plan file") into what a joint controller consumes, plus the
// contact-mode schedule in a stream of its own.
//
// joint-trajectory: JSON shaped like ROS trajectory_msgs/JointTrajectory
//   {header {frame_id, stamp {sec, nanosec}}, joint_names,
//    points [{positions, velocities, accelerations, effort, time_from_start {sec, nanosec}}]}
//   one point per plan sample: positions = q, velocities = qd, accelerations = qdd, effort = tau;
//   time_from_start = the sample's t (plan time starts at 0 with the motion) rounded to the
//   nanosecond, nanosec in [0, 1e9). Times strictly increase and every array has
//   joint_names' length, as ros2_control's joint_trajectory_controller requires. A sample at or
//   beyond 2147483647 s (a ROS Duration's int32 sec) is refused with its path.
// csv: a header row `t,<j>...,<j velocity>...,<j acceleration>...,<j effort>...`, then one row per
//   sample. For a joint named `<finger>/q<k>` the columns are `<finger>/q<k>`, `<finger>/qd<k>`,
//   `<finger>/qdd<k>`, `<finger>/tau<k>` (other names get `/qd`, `/qdd`, `/tau` appended).
//   Numbers with 17 significant digits (exact round trip), t in seconds.
//
// Contact schedule (default file: OUT with its extension replaced by `.contacts.json`, or
// `.contacts.csv` for --format csv; --contacts overrides):
//   JSON {format "regrasp-contacts/1", dimension, fingers (hand order),
//         holds [{finger, point (body-fixed), t_start, t_end}]   which finger holds where, when
//         transits [{finger, t_start, t_end}]                     free-finger motions
//         events (the plan's events, unchanged)}
//     holds come from the plan's phases (consecutive phases where a finger keeps the same point
//     are merged); transits from the samples' `transit` lists (t_end = first sample no longer in
//     transit). Sorted by t_start, then hand order.
//   CSV  `finger,mode,t_start,t_end,point_x,point_y[,point_z]`, mode `hold` or `transit` (a
//     transit row leaves the point cells empty).
//
// Object stream (default file: OUT with its extension replaced by `.object.json`, or
// `.object.csv` for --format csv; --object overrides): what an object-level controller needs
// besides the joint trajectory and the schedule (planner/physics_controller.hpp):
//   JSON {format "regrasp-object/1", dimension, fingers (hand order),
//         samples [{t, pose, velocity, contact_forces [{finger, force, normal?}]}]}
//     one per plan sample: pose as in the plan (planar [x, y, phi]; spatial {position,
//     quaternion}), velocity (planar only) [xd, yd, phid] by central differences of the poses
//     (one-sided second order at the ends), the plan's contact forces on the object in U
//     (inside a handover window k + 1 of them).
//   CSV  `t,x,y,phi,xd,yd,phid,<finger>/fx,<finger>/fy,...` (spatial: `t,x,y,z,qw,qx,qy,qz` and
//     `/fx,/fy,/fz`), one row per sample; a finger that does not hold has empty force cells.
// The contact schedule's holds also carry t_contact / t_release: when the fingertip touches and
// leaves the object (a handover window's bounds; t_start / t_end without one).
//
// Every file is written atomically (core/io/atomic_write.hpp); a bad plan is one line on stderr
// with the JSON path, exit 1, and no output file.
#include "core/io/atomic_write.hpp"
#include "core/io/plan_io.hpp"
#include "planner/physics_controller.hpp"
#include "tools/cli.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace regrasp::cli {
namespace {

using io::Json;

struct ExportOptions {
  std::string plan;
  std::string format = "joint-trajectory";
  std::string out;
  std::string contacts;
  std::string object;
  std::string frame_id = "world";
};

struct Stamp {
  std::int64_t sec = 0;
  std::int64_t nanosec = 0;
  std::int64_t total() const { return sec * 1000000000LL + nanosec; }
};

Stamp to_stamp(double t) {
  const auto ns = static_cast<std::int64_t>(std::llround(t * 1e9));
  return Stamp{ns / 1000000000LL, ns % 1000000000LL};  // t >= 0 (plan reader), so ns >= 0
}

Json stamp_json(const Stamp& s) { return Json{{"sec", s.sec}, {"nanosec", s.nanosec}}; }

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string replace_extension(const std::string& path, const std::string& ext) {
  const auto slash = path.rfind('/');
  const auto dot = path.rfind('.');
  const bool has_ext = dot != std::string::npos && (slash == std::string::npos || dot > slash + 1);
  return (has_ext ? path.substr(0, dot) : path) + ext;
}

// Column name of a joint quantity: "f1/q2" -> "f1/qd2" for quantity "qd".
std::string column(const std::string& joint, const std::string& quantity) {
  const auto slash = joint.rfind('/');
  const std::string leaf = slash == std::string::npos ? joint : joint.substr(slash + 1);
  if (leaf.size() >= 2 && leaf[0] == 'q' &&
      std::all_of(leaf.begin() + 1, leaf.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return joint.substr(0, slash + 1) + quantity + leaf.substr(1);
  return joint + "/" + quantity;
}

// ROS's builtin_interfaces/Duration holds `sec` as an int32.
constexpr double kMaxStampSeconds = 2147483647.0;

std::vector<Stamp> sample_stamps(const Plan& plan) {
  std::vector<Stamp> stamps;
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    if (!(plan.samples[i].t < kMaxStampSeconds))  // also keeps t * 1e9 inside llround's range
      throw Failure("samples[" + std::to_string(i) + "].t: expected a time below 2147483647 s (a ROS " +
                    "Duration's int32 sec), found " + num(plan.samples[i].t));
    stamps.push_back(to_stamp(plan.samples[i].t));
    if (i > 0 && stamps[i].total() <= stamps[i - 1].total())
      throw Failure("samples[" + std::to_string(i) +
                    "].t: expected a time at least 1 ns after the previous sample's, found " +
                    num(plan.samples[i].t));
  }
  return stamps;
}

Json vec(const Eigen::VectorXd& v) { return Json(std::vector<double>(v.data(), v.data() + v.size())); }

Json joint_trajectory(const Plan& plan, const std::string& frame_id) {
  const std::vector<Stamp> stamps = sample_stamps(plan);
  Json points = Json::array();
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    const PlanSample& s = plan.samples[i];
    points.push_back({{"positions", vec(s.q)},
                      {"velocities", vec(s.qd)},
                      {"accelerations", vec(s.qdd)},
                      {"effort", vec(s.tau)},
                      {"time_from_start", stamp_json(stamps[i])}});
  }
  return Json{{"header", {{"frame_id", frame_id}, {"stamp", stamp_json(Stamp{})}}},
              {"joint_names", plan.joint_names},
              {"points", std::move(points)}};
}

std::string csv_trajectory(const Plan& plan) {
  std::string out = "t";
  for (const char* quantity : {"q", "qd", "qdd", "tau"})
    for (const auto& j : plan.joint_names) out += "," + column(j, quantity);
  out += "\n";
  for (const PlanSample& s : plan.samples) {
    out += num(s.t);
    for (const Eigen::VectorXd* v : {&s.q, &s.qd, &s.qdd, &s.tau})
      for (Eigen::Index k = 0; k < v->size(); ++k) out += "," + num((*v)[k]);
    out += "\n";
  }
  return out;
}

struct Hold {
  std::string finger;
  Eigen::VectorXd point;
  double t_start, t_end;
};
struct Transit {
  std::string finger;
  double t_start, t_end;
};

int hand_index(const std::vector<std::string>& fingers, const std::string& name) {
  return static_cast<int>(std::find(fingers.begin(), fingers.end(), name) - fingers.begin());
}

std::vector<Hold> holds(const Plan& plan) {
  std::vector<Hold> out;
  std::vector<Hold> open;  // holds still running at the end of the previous phase
  double prev_end = -1.0;
  for (const PlanPhase& ph : plan.phases) {
    std::vector<Hold> next;
    for (std::size_t k = 0; k < ph.fingers.size(); ++k) {
      auto it = std::find_if(open.begin(), open.end(), [&](const Hold& h) {
        return h.finger == ph.fingers[k] && h.point == ph.contacts[k];
      });
      if (it != open.end() && prev_end == ph.t_start) {
        Hold h = *it;
        h.t_end = ph.t_end;
        open.erase(it);
        next.push_back(h);
      } else {
        next.push_back(Hold{ph.fingers[k], ph.contacts[k], ph.t_start, ph.t_end});
      }
    }
    for (auto& h : open) out.push_back(h);  // ended with the previous phase
    open = std::move(next);
    prev_end = ph.t_end;
  }
  for (auto& h : open) out.push_back(h);
  const auto fingers = plan.finger_names();
  std::stable_sort(out.begin(), out.end(), [&](const Hold& a, const Hold& b) {
    if (a.t_start != b.t_start) return a.t_start < b.t_start;
    return hand_index(fingers, a.finger) < hand_index(fingers, b.finger);
  });
  return out;
}

std::vector<Transit> transits(const Plan& plan) {
  const auto fingers = plan.finger_names();
  std::vector<Transit> out;
  for (const auto& f : fingers) {
    std::optional<double> start;
    for (const PlanSample& s : plan.samples) {
      const bool moving = s.transit && std::find(s.transit->begin(), s.transit->end(), f) != s.transit->end();
      if (moving && !start) start = s.t;
      if (!moving && start) {
        out.push_back(Transit{f, *start, s.t});
        start.reset();
      }
    }
    if (start) out.push_back(Transit{f, *start, plan.samples.back().t});
  }
  std::stable_sort(out.begin(), out.end(), [&](const Transit& a, const Transit& b) {
    if (a.t_start != b.t_start) return a.t_start < b.t_start;
    return hand_index(fingers, a.finger) < hand_index(fingers, b.finger);
  });
  return out;
}

// When the fingertip of a hold actually touches and leaves: the handover window's t_contact of
// the regrasp that starts it, t_release of the release that ends it (t_start, t_end otherwise).
std::pair<double, double> touch_times(const Plan& plan, const Hold& h) {
  double t_contact = h.t_start, t_release = h.t_end;
  for (const PlanEvent& e : plan.events) {
    if (e.t == h.t_start && e.regrasp == h.finger) t_contact = e.window_start();
    if (e.t == h.t_end && e.release == h.finger) t_release = e.window_end();
  }
  return {t_contact, t_release};
}

Json contacts_json(const Plan& plan, const Json& plan_doc) {
  Json h = Json::array(), tr = Json::array();
  for (const Hold& x : holds(plan)) {
    const auto [t_contact, t_release] = touch_times(plan, x);
    h.push_back({{"finger", x.finger},
                 {"point", vec(x.point)},
                 {"t_start", x.t_start},
                 {"t_end", x.t_end},
                 {"t_contact", t_contact},
                 {"t_release", t_release}});
  }
  for (const Transit& x : transits(plan))
    tr.push_back({{"finger", x.finger}, {"t_start", x.t_start}, {"t_end", x.t_end}});
  return Json{{"format", "regrasp-contacts/1"},
              {"dimension", plan.dimension},
              {"fingers", plan.finger_names()},
              {"holds", std::move(h)},
              {"transits", std::move(tr)},
              {"events", plan_doc.at("events")}};
}

std::string contacts_csv(const Plan& plan) {
  std::string out = "finger,mode,t_start,t_end,point_x,point_y";
  if (plan.dimension == 3) out += ",point_z";
  out += "\n";
  struct Row {
    double t;
    int finger;
    std::string text;
  };
  std::vector<Row> rows;
  const auto fingers = plan.finger_names();
  for (const Hold& x : holds(plan)) {
    std::string r = x.finger + ",hold," + num(x.t_start) + "," + num(x.t_end);
    for (Eigen::Index k = 0; k < x.point.size(); ++k) r += "," + num(x.point[k]);
    rows.push_back({x.t_start, hand_index(fingers, x.finger), r});
  }
  for (const Transit& x : transits(plan)) {
    std::string r = x.finger + ",transit," + num(x.t_start) + "," + num(x.t_end);
    for (int k = 0; k < plan.dimension; ++k) r += ",";
    rows.push_back({x.t_start, hand_index(fingers, x.finger), r});
  }
  std::stable_sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    return a.t != b.t ? a.t < b.t : a.finger < b.finger;
  });
  for (const Row& r : rows) out += r.text + "\n";
  return out;
}

// The object stream: per sample the object's pose (and, planar, its velocity) and the contact
// forces of the fingers that hold.
Json object_json(const Plan& plan) {
  const std::vector<Eigen::Vector3d> v =
      plan.dimension == 2 ? planner::plan_object_velocities(plan) : std::vector<Eigen::Vector3d>();
  Json samples = Json::array();
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    const PlanSample& s = plan.samples[i];
    Json forces = Json::array();
    for (const PlanContactForce& c : s.contact_forces) {
      Json f = {{"finger", c.finger}, {"force", vec(c.force)}};
      if (c.normal) f["normal"] = vec(*c.normal);
      forces.push_back(std::move(f));
    }
    Json x = {{"t", s.t}};
    if (plan.dimension == 2) {
      x["pose"] = {s.pose.position.x(), s.pose.position.y(), s.pose.phi};
      x["velocity"] = {v[i].x(), v[i].y(), v[i].z()};
    } else {
      x["pose"] = {{"position", vec(s.pose.position)}, {"quaternion", vec(s.pose.quaternion)}};
    }
    x["contact_forces"] = std::move(forces);
    samples.push_back(std::move(x));
  }
  return Json{{"format", "regrasp-object/1"},
              {"dimension", plan.dimension},
              {"fingers", plan.finger_names()},
              {"samples", std::move(samples)}};
}

std::string object_csv(const Plan& plan) {
  const bool planar = plan.dimension == 2;
  const auto fingers = plan.finger_names();
  const std::vector<std::string> axes = planar ? std::vector<std::string>{"fx", "fy"}
                                               : std::vector<std::string>{"fx", "fy", "fz"};
  std::string out = planar ? "t,x,y,phi,xd,yd,phid" : "t,x,y,z,qw,qx,qy,qz";
  for (const auto& f : fingers)
    for (const auto& a : axes) out += "," + f + "/" + a;
  out += "\n";
  const std::vector<Eigen::Vector3d> v = planar ? planner::plan_object_velocities(plan) : std::vector<Eigen::Vector3d>();
  for (std::size_t i = 0; i < plan.samples.size(); ++i) {
    const PlanSample& s = plan.samples[i];
    out += num(s.t);
    if (planar) {
      for (double x : {s.pose.position.x(), s.pose.position.y(), s.pose.phi, v[i].x(), v[i].y(), v[i].z()}) out += "," + num(x);
    } else {
      for (int k = 0; k < 3; ++k) out += "," + num(s.pose.position[k]);
      for (int k = 0; k < 4; ++k) out += "," + num(s.pose.quaternion[k]);
    }
    for (const auto& f : fingers) {
      const auto it = std::find_if(s.contact_forces.begin(), s.contact_forces.end(),
                                   [&](const PlanContactForce& c) { return c.finger == f; });
      for (std::size_t k = 0; k < axes.size(); ++k)
        out += "," + (it == s.contact_forces.end() ? std::string() : num(it->force[static_cast<Eigen::Index>(k)]));
    }
    out += "\n";
  }
  return out;
}

void run_export(const ExportOptions& o) {
  Plan plan;
  try {
    plan = io::read_plan_file(o.plan);
  } catch (const io::InputError& e) {
    throw Failure(o.plan + ": " + e.what());
  }
  const Json plan_doc = io::plan_to_json(plan);
  std::vector<std::pair<std::string, std::string>> files;
  if (o.format == "joint-trajectory") {
    files.emplace_back(o.out, io::dump_json_checked(joint_trajectory(plan, o.frame_id), 1));
    files.emplace_back(o.contacts.empty() ? replace_extension(o.out, ".contacts.json") : o.contacts,
                       io::dump_json_checked(contacts_json(plan, plan_doc), 1));
    files.emplace_back(o.object.empty() ? replace_extension(o.out, ".object.json") : o.object,
                       io::dump_json_checked(object_json(plan), 1));
  } else {
    files.emplace_back(o.out, csv_trajectory(plan));
    files.emplace_back(o.contacts.empty() ? replace_extension(o.out, ".contacts.csv") : o.contacts,
                       contacts_csv(plan));
    files.emplace_back(o.object.empty() ? replace_extension(o.out, ".object.csv") : o.object, object_csv(plan));
  }
  if (files[0].first == files[1].first)
    throw Failure("--contacts: the contact schedule would overwrite the trajectory '" + files[0].first + "'");
  if (files[2].first == files[0].first || files[2].first == files[1].first)
    throw Failure("--object: the object stream would overwrite '" + files[2].first + "'");
  try {
    io::write_files_atomic(files);
  } catch (const io::OutputError& e) {
    throw Failure(e.what());
  }
}

void setup_export(CLI::App& sub) {
  auto o = std::make_shared<ExportOptions>();
  sub.add_option("plan", o->plan, "plan file (regrasp-plan/1)")->required();
  sub.add_option("--format", o->format, "joint-trajectory (ROS JointTrajectory JSON) or csv")
      ->check(CLI::IsMember({"joint-trajectory", "csv"}));
  sub.add_option("-o,--output", o->out, "output file")->required();
  sub.add_option("--contacts", o->contacts,
                 "contact schedule file (default: OUT with extension .contacts.json / .contacts.csv)");
  sub.add_option("--object", o->object,
                 "object stream file: poses, velocities, contact forces (default: OUT with extension .object.json / .object.csv)");
  sub.add_option("--frame-id", o->frame_id, "header.frame_id of the joint trajectory (default world)");
  sub.callback([o]() { run_export(*o); });
}

const bool registered = add_command("export", "export a plan for a joint controller (ROS JointTrajectory JSON or CSV)",
                                    &setup_export);

}  // namespace
}  // namespace regrasp::cli
