// One input of each fuzz target, shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp) and the
// regression test (tests/core/test_fuzz_regressions.cpp), so that a kept crash input goes through
// exactly the code the fuzzer ran.
//
// Every function takes the raw bytes of a file. What is allowed:
//   - io::InputError from the strict readers (parse_strict, parse_grasp, parse_task,
//     plan_from_json): the input is bad, the outcome is Rejected;
//   - an EvalStatus other than Ok from the measure (a grasp it cannot evaluate);
//   - io::InputError or std::invalid_argument from verify_plan (an embedded task it cannot
//     verify; `regrasp replay` reports both as "cannot verify").
// Everything else is a bug: a FuzzFailure (a property below does not hold, with what and where),
// any other exception, a crash, a sanitizer report, a hang.
//
// Properties checked on an accepted input:
//   grasp    the document dumped and re-read parses to the same document and to the same grasp
//            (or to the same error); the parsed grasp written back as a grasp file (io::grasp_to_json)
//            is accepted and reads back to the same grasp (rotations to 1e-12: the reader
//            normalises quaternions and axes);
//   task     the same for task files (task_json);
//   plan     validate_plan accepts what the reader accepted, plan_to_json does not refuse it,
//            its dump re-reads to an equal Plan and an equal document; the plan is verified as
//            `regrasp replay` does and its report holds finite numbers only;
//   measure  evaluate_measure on the parsed grasp gives, when Ok, a finite mu_T in [0, 1],
//            finite descending singular values with sigma_max > 0, finite unit singular
//            vectors and joint angles, the same bits when evaluated again (fresh and reused
//            workspace), and the `regrasp measure` output document passes check_finite; the
//            warm-started and the general-path evaluations give finite results too.
#pragma once

#include "core/io/atomic_write.hpp"
#include "core/io/json_reader.hpp"
#include "core/io/plan_io.hpp"
#include "core/io/json_numbers.hpp"
#include "core/io/scene_io.hpp"
#include "core/io/scene_writer.hpp"
#include "core/measure.hpp"
#include "core/verify.hpp"
#include "planner/task_io.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <optional>
#include <stdexcept>
#include <string>
#include <typeinfo>

namespace regrasp::fuzz {

using io::Json;

// A property of the harness does not hold: the input found a bug.
struct FuzzFailure : std::logic_error {
  using std::logic_error::logic_error;
};

enum class Outcome {
  Rejected,   // the strict reader refused the input (io::InputError)
  Accepted,   // read (and round-tripped); measure: evaluation reported a status; plan: not verifiable
  Evaluated,  // measure: mu_T computed; plan: verification report produced
};

inline const char* outcome_name(Outcome o) {
  switch (o) {
    case Outcome::Rejected: return "rejected";
    case Outcome::Accepted: return "accepted";
    case Outcome::Evaluated: return "evaluated";
  }
  return "?";
}

[[noreturn]] inline void fail(const std::string& what) { throw FuzzFailure(what); }
inline void require(bool ok, const std::string& what) {
  if (!ok) fail(what);
}

// ---------------------------------------------------------------------------------------------
// Field-by-field comparison of what the readers produce. Exact unless `rot_tol` > 0, which then
// applies (absolute) to the fields marked as rotations: unit quaternions, unit axes, R.

class Compare {
 public:
  explicit Compare(double rot_tol = 0.0) : rot_tol_(rot_tol) {}

  void num(const std::string& what, double a, double b, bool rotation = false) {
    if (mismatch_) return;
    const bool same = rotation && rot_tol_ > 0.0 ? std::abs(a - b) <= rot_tol_ : a == b;
    if (!same) mismatch_ = what + ": " + repr(a) + " vs " + repr(b);
  }
  void integer(const std::string& what, long long a, long long b) {
    if (!mismatch_ && a != b) mismatch_ = what + ": " + std::to_string(a) + " vs " + std::to_string(b);
  }
  void str(const std::string& what, const std::string& a, const std::string& b) {
    if (!mismatch_ && a != b) mismatch_ = what + ": \"" + a + "\" vs \"" + b + "\"";
  }
  template <class A, class B>
  void mat(const std::string& what, const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b,
           bool rotation = false) {
    if (mismatch_) return;
    if (a.rows() != b.rows() || a.cols() != b.cols()) {
      mismatch_ = what + ": size " + std::to_string(a.rows()) + "x" + std::to_string(a.cols()) + " vs " +
                  std::to_string(b.rows()) + "x" + std::to_string(b.cols());
      return;
    }
    for (Eigen::Index i = 0; i < a.rows(); ++i)
      for (Eigen::Index j = 0; j < a.cols(); ++j)
        num(what + "(" + std::to_string(i) + "," + std::to_string(j) + ")", a(i, j), b(i, j), rotation);
  }
  bool sizes(const std::string& what, std::size_t a, std::size_t b) {
    if (!mismatch_ && a != b) mismatch_ = what + ": " + std::to_string(a) + " vs " + std::to_string(b) + " entries";
    return !mismatch_;
  }

  const std::optional<std::string>& mismatch() const { return mismatch_; }

 private:
  static std::string repr(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
  }
  double rot_tol_;
  std::optional<std::string> mismatch_;
};

inline void compare_finger(Compare& c, const std::string& w, const Finger& a, const Finger& b) {
  c.str(w + ".name", a.name, b.name);
  c.mat(w + ".base", a.base, b.base);
  c.num(w + ".base_angle", a.base_angle, b.base_angle);
  if (c.sizes(w + ".planar_links", a.planar_links.size(), b.planar_links.size()))
    for (std::size_t i = 0; i < a.planar_links.size(); ++i) {
      const std::string l = w + ".planar_links[" + std::to_string(i) + "]";
      c.num(l + ".length", a.planar_links[i].length, b.planar_links[i].length);
      c.num(l + ".mass", a.planar_links[i].mass, b.planar_links[i].mass);
      c.num(l + ".inertia", a.planar_links[i].inertia, b.planar_links[i].inertia);
      c.num(l + ".com", a.planar_links[i].com, b.planar_links[i].com);
    }
  c.integer(w + ".elbow", a.elbow, b.elbow);
  c.mat(w + ".base_position", a.base_position, b.base_position);
  c.mat(w + ".base_rotation", a.base_rotation.coeffs(), b.base_rotation.coeffs(), true);
  if (c.sizes(w + ".joints", a.joints.size(), b.joints.size()))
    for (std::size_t i = 0; i < a.joints.size(); ++i) {
      const std::string j = w + ".joints[" + std::to_string(i) + "]";
      c.mat(j + ".origin", a.joints[i].origin, b.joints[i].origin);
      c.mat(j + ".axis", a.joints[i].axis, b.joints[i].axis, true);
    }
  if (c.sizes(w + ".links", a.links.size(), b.links.size()))
    for (std::size_t i = 0; i < a.links.size(); ++i) {
      const std::string l = w + ".links[" + std::to_string(i) + "]";
      c.num(l + ".mass", a.links[i].mass, b.links[i].mass);
      c.mat(l + ".com", a.links[i].com, b.links[i].com);
      c.mat(l + ".inertia", a.links[i].inertia, b.links[i].inertia);
    }
  c.mat(w + ".tip", a.tip, b.tip);
  c.mat(w + ".q_seed", a.q_seed, b.q_seed);
  if (c.sizes(w + ".joint_limits", a.joint_limits.size(), b.joint_limits.size()))
    for (std::size_t i = 0; i < a.joint_limits.size(); ++i) {
      c.num(w + ".joint_limits[" + std::to_string(i) + "].lo", a.joint_limits[i].lo, b.joint_limits[i].lo);
      c.num(w + ".joint_limits[" + std::to_string(i) + "].hi", a.joint_limits[i].hi, b.joint_limits[i].hi);
    }
  if (c.sizes(w + ".torque_limits", a.torque_limits.size(), b.torque_limits.size()))
    for (std::size_t i = 0; i < a.torque_limits.size(); ++i)
      c.num(w + ".torque_limits[" + std::to_string(i) + "]", a.torque_limits[i], b.torque_limits[i]);
  c.num(w + ".link_radius", a.link_radius, b.link_radius);
}

inline void compare_scene(Compare& c, const Scene& a, const Scene& b) {
  c.integer("dimension", a.dimension, b.dimension);
  c.mat("gravity", a.gravity, b.gravity);
  if (c.sizes("fingers", a.fingers.size(), b.fingers.size()))
    for (std::size_t i = 0; i < a.fingers.size(); ++i)
      compare_finger(c, "fingers[" + std::to_string(i) + "]", a.fingers[i], b.fingers[i]);
  const Object &oa = a.object, &ob = b.object;
  c.num("object.mass", oa.mass, ob.mass);
  c.num("object.inertia_planar", oa.inertia_planar, ob.inertia_planar);
  c.mat("object.inertia", oa.inertia, ob.inertia);
  c.num("object.friction", oa.friction, ob.friction);
  c.integer("object.shape.type", static_cast<int>(oa.shape.type), static_cast<int>(ob.shape.type));
  c.mat("object.shape.size", oa.shape.size, ob.shape.size);
  c.num("object.shape.radius", oa.shape.radius, ob.shape.radius);
  c.num("object.shape.height", oa.shape.height, ob.shape.height);
  if (c.sizes("object.shape.vertices", oa.shape.vertices.size(), ob.shape.vertices.size()))
    for (std::size_t i = 0; i < oa.shape.vertices.size(); ++i)
      c.mat("object.shape.vertices[" + std::to_string(i) + "]", oa.shape.vertices[i], ob.shape.vertices[i]);
  c.mat("weights", a.weights, b.weights);
  c.mat("output_point", a.output_point, b.output_point);
}

inline void compare_pose(Compare& c, const std::string& w, const Pose& a, const Pose& b) {
  c.mat(w + ".position", a.position, b.position);
  c.num(w + ".phi", a.phi, b.phi);
  c.mat(w + ".R", a.R, b.R, true);
}

inline void compare_grasp(Compare& c, const io::GraspFile& a, const io::GraspFile& b) {
  compare_scene(c, a.scene, b.scene);
  compare_pose(c, "pose", a.grasp.pose, b.grasp.pose);
  if (c.sizes("contacts", a.grasp.contacts.size(), b.grasp.contacts.size()))
    for (std::size_t i = 0; i < a.grasp.contacts.size(); ++i) {
      const std::string w = "contacts[" + std::to_string(i) + "]";
      c.integer(w + ".finger", a.grasp.contacts[i].finger, b.grasp.contacts[i].finger);
      c.mat(w + ".point", a.grasp.contacts[i].p_OC, b.grasp.contacts[i].p_OC);
    }
}

inline void compare_task(Compare& c, const Task& a, const Task& b) {
  compare_scene(c, a.scene, b.scene);
  compare_pose(c, "motion.start", a.motion.start, b.motion.start);
  c.num("motion.rotate", a.motion.rotate, b.motion.rotate);
  c.mat("motion.axis", a.motion.axis, b.motion.axis, true);
  c.num("motion.duration", a.motion.duration, b.motion.duration);
  if (c.sizes("phases", a.phases.size(), b.phases.size()))
    for (std::size_t i = 0; i < a.phases.size(); ++i) {
      c.num("phases[" + std::to_string(i) + "].from", a.phases[i].from, b.phases[i].from);
      c.num("phases[" + std::to_string(i) + "].from_lo", a.phases[i].from_lo, b.phases[i].from_lo);
      c.num("phases[" + std::to_string(i) + "].from_hi", a.phases[i].from_hi, b.phases[i].from_hi);
      c.mat("phases[" + std::to_string(i) + "].weights", a.phases[i].weights, b.phases[i].weights);
    }
  c.integer("grasp_size", a.grasp_size, b.grasp_size);
  if (c.sizes("initial_fingers", a.initial_fingers.size(), b.initial_fingers.size()))
    for (std::size_t i = 0; i < a.initial_fingers.size(); ++i)
      c.integer("initial_fingers[" + std::to_string(i) + "]", a.initial_fingers[i], b.initial_fingers[i]);
  c.integer("planner.seed", a.planner.seed, b.planner.seed);
  c.num("planner.time_limit", a.planner.time_limit, b.planner.time_limit);
  c.integer("planner.iterations", a.planner.iterations, b.planner.iterations);
  c.num("planner.sample_rate", a.planner.sample_rate, b.planner.sample_rate);
  c.str("planner.objective", regrasp::objective_name(a.planner.objective), regrasp::objective_name(b.planner.objective));
  c.str("planner.measure", regrasp::measure_scale_name(a.planner.measure), regrasp::measure_scale_name(b.planner.measure));
  c.integer("planner.cells_per_face", a.planner.cells_per_face, b.planner.cells_per_face);
  c.integer("planner.require_improvement", a.planner.require_improvement, b.planner.require_improvement);
  c.num("planner.servo_frequency", a.planner.servo_frequency, b.planner.servo_frequency);
  c.num("planner.min_stiffness_ratio", a.planner.min_stiffness_ratio, b.planner.min_stiffness_ratio);
  c.num("planner.friction_margin", a.planner.friction_margin, b.planner.friction_margin);
  c.num("planner.mass_margin", a.planner.mass_margin, b.planner.mass_margin);
  c.num("planner.handover_time", a.planner.handover_time, b.planner.handover_time);
  c.integer("planner.max_extra_regrasps", a.planner.max_extra_regrasps, b.planner.max_extra_regrasps);
  c.integer("planner.squeeze_margin given", a.planner.squeeze_margin.has_value(), b.planner.squeeze_margin.has_value());
  c.num("planner.squeeze_margin", squeeze_margin(a), squeeze_margin(b));
}

// ---------------------------------------------------------------------------------------------
// Writing what was read back as a file (the project has readers only for grasp and task files).

// The task keeps its angles in radians; deg -> rad -> deg is not exact, so rotate_deg and the
// phases' from_deg are copied from the document the task was read from. Everything else is
// io::task_to_json's (core/io/scene_writer.hpp), which this checks against the reader.
inline Json task_json(const Task& t, const Json& source) {
  Json out = io::task_to_json(t);
  out["motion"]["rotate_deg"] = source.at("motion").at("rotate_deg");
  for (std::size_t i = 0; i < t.phases.size(); ++i) out["phases"][i]["from_deg"] = source.at("phases").at(i).at("from_deg");
  return out;
}

// ---------------------------------------------------------------------------------------------
// Helpers.

inline std::optional<Json> parse_or_reject(const std::string& text) {
  try {
    return io::parse_strict(text);
  } catch (const io::InputError&) {
    return std::nullopt;
  }
}

// parse_strict of text the project itself produced (a dump of an accepted document): must succeed.
inline Json reparse(const std::string& text, const char* what) {
  try {
    return io::parse_strict(text);
  } catch (const io::InputError& e) {
    fail(std::string(what) + " does not re-read: " + e.what());
  }
}

inline std::string dump(const Json& doc, const char* what) {
  try {
    return doc.dump();
  } catch (const Json::exception& e) {
    fail(std::string(what) + " cannot be dumped: " + e.what());
  }
}

// Reads `doc` with `read`; the InputError message if it is rejected.
template <class T, class Read>
std::optional<std::string> read_or_error(Read&& read, const Json& doc, T& out) {
  try {
    out = read(doc);
    return std::nullopt;
  } catch (const io::InputError& e) {
    return std::string(e.what());
  }
}

// Dump and re-read of an accepted document: same document, then the same reader result (value
// or error message). Returns the reader's error for `doc`, if any.
template <class T, class Read, class Cmp>
std::optional<std::string> json_round_trip(const Json& doc, Read&& read, Cmp&& compare, T& value, const char* kind) {
  const Json doc2 = reparse(dump(doc, kind), kind);
  require(doc2 == doc, std::string(kind) + ": the dumped document re-reads to a different document");
  T value2{};
  const std::optional<std::string> e1 = read_or_error<T>(read, doc, value);
  const std::optional<std::string> e2 = read_or_error<T>(read, doc2, value2);
  require(e1 == e2, std::string(kind) + ": the dumped document reads differently: '" + e1.value_or("accepted") +
                        "' vs '" + e2.value_or("accepted") + "'");
  if (e1) return e1;
  Compare c;
  compare(c, value, value2);
  require(!c.mismatch(),
          std::string(kind) + ": the dumped document reads to a different value: " + c.mismatch().value_or(""));
  return std::nullopt;
}

inline bool finite(const Eigen::Ref<const Eigen::MatrixXd>& m) { return m.allFinite(); }

// ---------------------------------------------------------------------------------------------
// The targets.

// Grasp file reader: scene_io parse_grasp.
inline Outcome grasp_one(const std::string& text) {
  const std::optional<Json> doc = parse_or_reject(text);
  if (!doc) return Outcome::Rejected;
  io::GraspFile g;
  if (json_round_trip(*doc, io::parse_grasp, compare_grasp, g, "grasp")) return Outcome::Rejected;
  // The grasp written back as a grasp file reads back to itself.
  const Json written = io::grasp_to_json(g);
  io::GraspFile g2;
  const Json written_doc = reparse(dump(written, "grasp_json"), "grasp_json");
  const std::optional<std::string> e = read_or_error<io::GraspFile>(io::parse_grasp, written_doc, g2);
  require(!e, "grasp written back is rejected: " + e.value_or("") + "\n" + written.dump().substr(0, 2000));
  Compare c(1e-12);
  compare_grasp(c, g, g2);
  require(!c.mismatch(), "grasp written back reads to a different grasp: " + c.mismatch().value_or(""));
  return Outcome::Accepted;
}

// Task file reader: scene_io parse_task.
inline Outcome task_one(const std::string& text) {
  const std::optional<Json> doc = parse_or_reject(text);
  if (!doc) return Outcome::Rejected;
  Task t;
  if (json_round_trip(*doc, io::parse_task, compare_task, t, "task")) return Outcome::Rejected;
  const Json written = task_json(t, *doc);
  Task t2;
  const Json written_doc = reparse(dump(written, "task_json"), "task_json");
  const std::optional<std::string> e = read_or_error<Task>(io::parse_task, written_doc, t2);
  require(!e, "task written back is rejected: " + e.value_or("") + "\n" + written.dump().substr(0, 2000));
  Compare c(1e-12);
  compare_task(c, t, t2);
  require(!c.mismatch(), "task written back reads to a different task: " + c.mismatch().value_or(""));
  return Outcome::Accepted;
}

// Plan file reader and writer: plan_io, then verification as `regrasp replay` does it.
inline Outcome plan_one(const std::string& text) {
  const std::optional<Json> doc = parse_or_reject(text);
  if (!doc) return Outcome::Rejected;
  Plan p;
  const auto read_plan = [](const Json& d) { return io::plan_from_json(d); };
  if (read_or_error<Plan>(read_plan, *doc, p)) return Outcome::Rejected;
  Json written;
  try {
    io::validate_plan(p);
    written = io::plan_to_json(p);
  } catch (const io::InputError& e) {
    fail(std::string("validate_plan refuses a plan the reader accepted: ") + e.what());
  } catch (const io::OutputError& e) {
    fail(std::string("plan_to_json refuses a plan the reader accepted: ") + e.what() + " at " + e.path);
  }
  std::string text2;
  try {
    text2 = io::dump_json_checked(written, 1);
  } catch (const io::OutputError& e) {
    fail(std::string("dump_json_checked refuses the written plan: ") + e.what());
  }
  const Json doc2 = reparse(text2, "written plan");
  Plan p2;
  const std::optional<std::string> e = read_or_error<Plan>(read_plan, doc2, p2);
  require(!e, "written plan is rejected: " + e.value_or(""));
  require(p2 == p, "written plan reads to a different Plan");
  require(io::plan_to_json(p2) == written, "written plan writes to a different document");

  VerifyReport report;
  try {
    report = verify_plan(p);
  } catch (const io::InputError&) {
    return Outcome::Accepted;
  } catch (const std::invalid_argument&) {
    return Outcome::Accepted;
  }
  try {
    (void)io::dump_json_checked(report_to_json(report), 1);
  } catch (const io::OutputError& e) {
    fail(std::string("verification report is not finite: ") + e.what() + " at " + e.path);
  }
  (void)format_report(report);
  return Outcome::Evaluated;
}

// Checks of one evaluation that returned Ok; `what` names the evaluation.
inline void check_measure(const MeasureWorkspace& ws, const Grasp& grasp, const std::string& what) {
  const int n = ws.sys.n;
  require(n == 3 || n == 6, what + ": dim x_O = " + std::to_string(n));
  require(std::isfinite(ws.mu_T), what + ": mu_T is not finite");
  require(ws.mu_T >= 0.0 && ws.mu_T <= 1.0, what + ": mu_T outside [0, 1]: " + std::to_string(ws.mu_T));
  require(ws.sigma.size() >= n, what + ": fewer singular values than dim x_O");
  for (int i = 0; i < n; ++i) {
    require(std::isfinite(ws.sigma[i]), what + ": singular value " + std::to_string(i) + " is not finite");
    require(ws.sigma[i] >= 0.0, what + ": singular value " + std::to_string(i) + " is negative");
    if (i > 0) require(ws.sigma[i] <= ws.sigma[i - 1], what + ": singular values not descending");
  }
  require(ws.sigma[0] > 0.0, what + ": sigma_max is zero");
  require(ws.U.rows() >= n && ws.U.cols() >= n, what + ": U too small");
  for (int i = 0; i < n; ++i) {
    require(ws.U.col(i).head(n).allFinite(), what + ": singular vector " + std::to_string(i) + " is not finite");
    require(std::abs(ws.U.col(i).head(n).norm() - 1.0) < 1e-6,
            what + ": singular vector " + std::to_string(i) + " is not a unit vector");
  }
  const MeasureResult r = result_of(ws);
  require(r.joint_angles.rows() == static_cast<Eigen::Index>(grasp.contacts.size()),
          what + ": joint angles per contact");
  require(finite(r.joint_angles), what + ": joint angles are not finite");
  require(finite(r.singular_values) && finite(r.most_accurate) && finite(r.least_accurate),
          what + ": result is not finite");
}

// What `regrasp measure` prints, through the checked writer (refuses NaN and infinity).
inline void check_measure_output(const MeasureWorkspace& ws, const io::GraspFile& g) {
  const MeasureResult r = result_of(ws);
  Json out;
  out["mu_T"] = r.mu_T;
  out["singular_values"] = io::numbers_json(r.singular_values);
  out["directions"] = {{"most_accurate", io::numbers_json(r.most_accurate)}, {"least_accurate", io::numbers_json(r.least_accurate)}};
  Json q = Json::object();
  for (std::size_t i = 0; i < g.grasp.contacts.size(); ++i)
    q[g.scene.fingers[static_cast<std::size_t>(g.grasp.contacts[i].finger)].name] =
        io::numbers_json(r.joint_angles.row(static_cast<Eigen::Index>(i)).transpose());
  out["joint_angles"] = q;
  out["weights"] = io::numbers_json(g.scene.weights);
  try {
    (void)io::dump_json_checked(out, 2);
  } catch (const io::OutputError& e) {
    fail(std::string("measure output is not finite: ") + e.what() + " at " + e.path);
  }
}

inline void check_status(const EvalStatus& st, const Grasp& grasp, const std::string& what) {
  require(st.code == EvalCode::BadGrasp || st.code == EvalCode::Unreachable || st.code == EvalCode::SingularJacobian ||
              st.code == EvalCode::DegenerateGrasp || st.code == EvalCode::SingularSystem,
          what + ": unknown status code");
  require(st.contact >= -1 && st.contact < static_cast<int>(grasp.contacts.size()), what + ": status names contact " +
                                                                                        std::to_string(st.contact));
  require(!st.message().empty(), what + ": empty status message");
}

// Bitwise equality of two Ok evaluations.
inline void require_same(const MeasureWorkspace& a, const MeasureWorkspace& b, const std::string& what) {
  const int n = a.sys.n;
  bool same = b.sys.n == n && std::memcmp(&a.mu_T, &b.mu_T, sizeof(double)) == 0;
  for (int i = 0; same && i < n; ++i) same = std::memcmp(&a.sigma[i], &b.sigma[i], sizeof(double)) == 0;
  for (int i = 0; same && i < n; ++i)
    for (int j = 0; same && j < n; ++j) same = std::memcmp(&a.U(i, j), &b.U(i, j), sizeof(double)) == 0;
  require(same, what + ": a second evaluation of the same grasp gives different numbers");
}

// The measure on whatever reads as a grasp file.
inline Outcome measure_one(const std::string& text) {
  const std::optional<Json> doc = parse_or_reject(text);
  if (!doc) return Outcome::Rejected;
  io::GraspFile g;
  if (read_or_error<io::GraspFile>(io::parse_grasp, *doc, g)) return Outcome::Rejected;
  const Scene& scene = g.scene;
  const Grasp& grasp = g.grasp;

  MeasureWorkspace ws;
  const EvalStatus st = evaluate_measure(scene, grasp, scene.weights, ws);
  // The general bounded-size path (what the fast paths are tested against) on the same grasp.
  MeasureWorkspace wg;
  const EvalStatus sg = evaluate_measure_general(scene, grasp, scene.weights, wg);
  if (sg.ok()) check_measure(wg, grasp, "evaluate_measure_general");
  else check_status(sg, grasp, "evaluate_measure_general");
  if (!st.ok()) {
    check_status(st, grasp, "evaluate_measure");
    return Outcome::Accepted;
  }
  check_measure(ws, grasp, "evaluate_measure");
  check_measure_output(ws, g);

  // Same bits from a fresh workspace and from the reused one.
  MeasureWorkspace fresh;
  const EvalStatus st2 = evaluate_measure(scene, grasp, scene.weights, fresh);
  require(st2.ok(), "evaluate_measure: a second evaluation fails: " + st2.message());
  require_same(ws, fresh, "evaluate_measure (fresh workspace)");
  MeasureWorkspace reused = ws;
  const EvalStatus st3 = evaluate_measure(scene, grasp, scene.weights, reused);
  require(st3.ok(), "evaluate_measure: re-evaluation in the same workspace fails: " + st3.message());
  require_same(ws, reused, "evaluate_measure (reused workspace)");
  // Warm start (the optimiser's loop): IK from the previous solution.
  const EvalStatus sw = evaluate_measure(scene, grasp, scene.weights, reused, /*warm=*/true);
  if (sw.ok()) check_measure(reused, grasp, "evaluate_measure (warm)");
  else check_status(sw, grasp, "evaluate_measure (warm)");
  return Outcome::Evaluated;
}

inline Outcome run_target(const std::string& target, const std::string& text) {
  if (target == "fuzz_grasp") return grasp_one(text);
  if (target == "fuzz_task") return task_one(text);
  if (target == "fuzz_plan") return plan_one(text);
  if (target == "fuzz_measure") return measure_one(text);
  throw std::invalid_argument("unknown fuzz target " + target);
}

// LLVMFuzzerTestOneInput's body: anything but a normal return or a reader rejection aborts, so
// that libFuzzer keeps the input as a crash artifact.
template <class Fn>
int fuzz_one_or_abort(const char* target, Fn&& fn, const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    (void)fn(text);
    return 0;
  } catch (const FuzzFailure& e) {
    std::fprintf(stderr, "%s: property violated: %s\n", target, e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: unexpected exception %s: %s\n", target, typeid(e).name(), e.what());
  } catch (...) {
    std::fprintf(stderr, "%s: unexpected exception of unknown type\n", target);
  }
  std::fflush(stderr);
  std::abort();
}

}  // namespace regrasp::fuzz
