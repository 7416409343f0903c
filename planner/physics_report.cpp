// The physics replay's report (PhysicsReport, planner/physics.hpp "Reported"): as JSON
// (physics_report_to_json, the `physics` member of `regrasp replay --report`) and as text
// (format_physics_report), and the text's number formats. Units as core/MODEL.md fixes them: SI,
// angles in radians except the JSON fields whose names end in `_deg`; every number finite
// (core/io/FORMATS.md: no NaN or infinity in a file).
#include "planner/physics_internal.hpp"

#include "core/constants.hpp"
#include "core/io/atomic_write.hpp"
#include "core/io/json_numbers.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace regrasp::planner {
namespace detail {

// ---- report text -------------------------------------------------------------------------------

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
std::string mm(double v) { return std::abs(v) < 1.0 ? fmt("%.3g", v * 1e3) + " mm" : fmt("%.3g", v) + " m"; }
std::string deg(double v) { return fmt("%.3g", v * 180.0 / kPi) + " deg"; }

}  // namespace detail

nlohmann::json physics_report_to_json(const PhysicsReport& r) {
  using nlohmann::json;
  auto vec = [](const Eigen::VectorXd& v) { return io::numbers_json(v); };
  json j;
  j["ok"] = r.ok();
  j["failures"] = r.failures;
  j["mujoco"] = r.mujoco_version;
  j["timestep"] = r.timestep;
  j["steps"] = r.steps;
  j["duration"] = r.duration;
  j["wall_seconds"] = r.wall_seconds;
  j["object_length"] = r.object_length;
  j["tip_radius"] = r.tip_radius;
  j["tolerances"] = {{"position", r.position_tolerance},
                     {"angle_deg", r.angle_tolerance * 180.0 / kPi},
                     {"slip", r.slip_tolerance},
                     {"contact_loss_time", r.contact_loss_time}};
  j["controller"] = r.controller;
  j["gains"] = {{"controller", r.controller},
                {"tracking_frequency", r.tracking_frequency},
                {"joint_names", r.joint_names},
                {"kp", vec(r.kp)},
                {"kd", vec(r.kd)}};
  if (r.controller == controller_name(PhysicsController::Object)) {
    const ObjectControlReport& c = r.object_control;
    j["gains"]["object"] = {{"frequency", c.gains.frequency},
                            {"damping", c.gains.damping},
                            {"force_gain", c.gains.force_gain},
                            {"free_reference", c.gains.free_computed_torque ? "quintic" : "cubic"},
                            {"steps", c.steps},
                            {"no_grasp_steps", c.no_grasp_steps},
                            {"max_squeeze", c.gains.max_squeeze},
                            {"squeezed_steps", c.squeezed_steps},
                            {"largest_squeeze", c.max_squeeze},
                            {"lambda_min", vec(c.lambda_min)},
                            {"lambda_max", vec(c.lambda_max)},
                            {"max_wrench", vec(c.max_wrench)}};
  }
  j["tracking_error"] = {{"max", r.max_tracking_error},
                         {"joint", r.max_tracking_error_joint >= 0 ? r.joint_names[r.max_tracking_error_joint] : ""},
                         {"t", r.max_tracking_error_t}};
  j["pose_error"] = {
      {"final", {{"position", r.final_position_error}, {"angle_deg", r.final_angle_error * 180.0 / kPi}}},
      {"max",
       {{"position", r.max_position_error},
        {"position_t", r.max_position_error_t},
        {"angle_deg", r.max_angle_error * 180.0 / kPi},
        {"angle_t", r.max_angle_error_t}}},
      {"final_pose", vec(r.final_pose)},
      {"final_plan_pose", vec(r.final_plan_pose)}};
  json contacts = json::array();
  for (const PhysicsContact& c : r.contacts)
    contacts.push_back({{"finger", c.finger},
                        {"t_start", c.t_start},
                        {"t_end", c.t_end},
                        {"contact", {c.contact.x(), c.contact.y()}},
                        {"max_slip", c.max_slip},
                        {"final_slip", c.final_slip},
                        {"max_offset", c.max_offset},
                        {"max_penetration", c.max_penetration},
                        {"max_penetration_t", c.max_penetration_t},
                        {"touch_offset", c.touch_offset},
                        {"rolling_bound", c.rolling_bound},
                        {"losses", c.losses},
                        {"longest_absence", c.longest_absence},
                        {"first_loss_t", c.first_loss_t},
                        {"force_rms_error", c.force_rms_error},
                        {"force_max_error", c.force_max_error},
                        {"plan_force_rms", c.plan_force_rms},
                        {"plan_min_margin", c.plan_min_margin},
                        {"plan_max_force", c.plan_max_force},
                        {"force_samples", c.force_samples},
                        {"slip_ok", c.slip_ok},
                        {"contact_ok", c.contact_ok}});
  j["contacts"] = contacts;
  j["torque_difference"] = {{"peak", r.torque_peak_all},
                            {"peak_joint", r.torque_peak_joint >= 0 ? r.joint_names[r.torque_peak_joint] : ""},
                            {"peak_t", r.torque_peak_t},
                            {"rms", r.torque_rms_all},
                            {"per_joint_peak", vec(r.torque_peak)},
                            {"per_joint_rms", vec(r.torque_rms)},
                            {"saturated_steps", r.saturated_steps}};
  json warnings = json::array();
  for (const PhysicsWarning& w : r.warnings) warnings.push_back({{"name", w.name}, {"count", w.count}, {"fatal", w.fatal}});
  j["warnings"] = warnings;
  if (!r.stopped.empty()) j["stopped"] = r.stopped;
  // Per plan sample: simulated and planned pose, and per finger (hand order) the contact force on
  // the object, simulated and planned.
  json trace = json::array();
  auto forces = [](const std::vector<Eigen::Vector2d>& f) {
    json a = json::array();
    for (const Eigen::Vector2d& x : f) a.push_back({x.x(), x.y()});
    return a;
  };
  for (const PhysicsTraceSample& s : r.trace)
    trace.push_back({{"t", s.t},
                     {"pose", vec(s.pose)},
                     {"plan_pose", vec(s.plan_pose)},
                     {"force", forces(s.force)},
                     {"plan_force", forces(s.plan_force)}});
  j["trace"] = trace;
  io::check_finite(j);
  return j;
}

std::string format_physics_report(const PhysicsReport& r) {
  using detail::deg, detail::fmt, detail::mm;
  std::ostringstream o;
  o << "physics: MuJoCo " << r.mujoco_version << ", timestep " << fmt("%.3g", r.timestep * 1e3) << " ms, "
    << r.steps << " steps over " << fmt("%.4g", r.duration) << " s, " << fmt("%.3g", r.wall_seconds) << " s wall\n";
  o << "  object pose error  final " << mm(r.final_position_error) << ", " << deg(r.final_angle_error)
    << "  (tolerance " << mm(r.position_tolerance) << ", " << deg(r.angle_tolerance) << ")\n";
  o << "                     max   " << mm(r.max_position_error) << " at t = " << fmt("%.3g", r.max_position_error_t)
    << " s, " << deg(r.max_angle_error) << " at t = " << fmt("%.3g", r.max_angle_error_t) << " s\n";
  o << "  contact  finger  t [s]          slip max (final)     threshold  losses  rolling  "
       "penetration  force err rms / plan rms  plan margin min / force max\n";
  for (const PhysicsContact& c : r.contacts) {
    char line[256];
    char forces[64], margins[64];
    std::snprintf(forces, sizeof forces, "%.3g / %.3g N", c.force_rms_error, c.plan_force_rms);
    std::snprintf(margins, sizeof margins, "%.3g / %.3g N", c.plan_min_margin, c.plan_max_force);
    std::snprintf(line, sizeof line, "           %-6s  %5.3g - %-5.3g  %9s (%9s)  %9s  %6d  %8s  %11s  %-24s %s%s\n",
                  c.finger.c_str(), c.t_start, c.t_end, mm(c.max_slip).c_str(), mm(c.final_slip).c_str(),
                  mm(r.slip_tolerance).c_str(), c.losses, mm(c.rolling_bound).c_str(), mm(c.max_penetration).c_str(),
                  forces, margins, c.slip_ok && c.contact_ok ? "" : "  FAIL");
    o << line;
  }
  o << "  joint tracking  max |q - q_plan| " << fmt("%.3g", r.max_tracking_error) << " rad";
  if (r.max_tracking_error_joint >= 0)
    o << " (" << r.joint_names[r.max_tracking_error_joint] << ", t = " << fmt("%.3g", r.max_tracking_error_t) << " s)";
  o << ", gains w = " << fmt("%.3g", r.tracking_frequency) << " rad/s\n";
  o << "  controller  " << r.controller;
  if (r.controller == controller_name(PhysicsController::Object)) {
    const ObjectControlReport& c = r.object_control;
    o << ": w_o = " << fmt("%.3g", c.gains.frequency) << " rad/s, zeta " << fmt("%.3g", c.gains.damping)
      << ", force gain " << fmt("%.3g", c.gains.force_gain) << "; Lambda diag " << fmt("%.3g", c.lambda_min[0]) << "-"
      << fmt("%.3g", c.lambda_max[0]) << " kg, " << fmt("%.3g", c.lambda_min[2]) << "-" << fmt("%.3g", c.lambda_max[2])
      << " kg m^2; " << c.steps << " steps with a grasp, " << c.no_grasp_steps << " without, " << c.squeezed_steps
      << " squeezed by > 1 % (up to x" << fmt("%.3g", c.max_squeeze) << ")"
      << (c.gains.free_computed_torque ? "; free fingers on joint PD, quintic reference and computed torque\n"
                                       : "; free fingers on joint PD, cubic reference and linear torques\n");
  } else {
    o << ": every joint on PD\n";
  }
  o << "  torque - feedforward  peak " << fmt("%.3g", r.torque_peak_all) << " N m";
  if (r.torque_peak_joint >= 0) o << " (" << r.joint_names[r.torque_peak_joint] << ", t = " << fmt("%.3g", r.torque_peak_t) << " s)";
  o << ", rms " << fmt("%.3g", r.torque_rms_all) << " N m";
  if (r.saturated_steps > 0) o << ", " << r.saturated_steps << " steps at a torque limit";
  o << "\n  warnings: ";
  if (r.warnings.empty()) o << "none";
  for (std::size_t i = 0; i < r.warnings.size(); ++i)
    o << (i ? ", " : "") << r.warnings[i].name << " x" << r.warnings[i].count;
  o << "\n";
  if (r.ok()) o << "physics: passed, the object ends within tolerance of the planned pose\n";
  else
    for (const std::string& f : r.failures) o << "physics: FAIL " << f << "\n";
  return o.str();
}

}  // namespace regrasp::planner
