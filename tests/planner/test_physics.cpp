// The MuJoCo physics replay (planner/physics.hpp).
//
// The model matches the task (inertia, bias forces and fingertips at a sample against the core's
// model and the plan's own torques); the example plan passes the physics check; the check can
// fail (feedforward torques zeroed, friction halved below what the plan's forces need); halving the
// timestep changes the figures by a small fraction of the tolerances; spatial plans are refused.
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "planner/physics.hpp"
#include "planner/physics_trials.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iostream>
#include <string>
#include <utility>

using namespace regrasp;
using namespace regrasp::planner;
using regrasp::io::Json;

namespace {

const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";

const Plan& fixture() {
  static const Plan p = io::read_plan_file(kFixture);
  return p;
}

const PhysicsReport& fixture_report() {
  static const PhysicsReport r = simulate_plan(fixture());
  return r;
}

// Largest |f_t| / f_n over the plan's contact forces: the friction coefficient the plan needs.
double needed_friction(const Plan& plan) {
  double worst = 0.0;
  for (const PlanSample& s : plan.samples)
    for (const PlanContactForce& c : s.contact_forces) {
      const Eigen::Vector2d n = c.normal->head<2>(), f = c.force.head<2>();
      const double fn = f.dot(n), ft = std::abs(f.x() * n.y() - f.y() * n.x());
      worst = std::max(worst, ft / fn);
    }
  return worst;
}

// The sanity contrasts: the plan with its feedforward torques zeroed, and with the friction
// coefficient halved (asserting first that half is below what the plan's forces need).
// Under joint PD: the object controller recovers the fingers' missing dynamics through its pose
// loop (on the example plan it ends 1.7 mm off without any feedforward), so it is no contrast.
PhysicsReport simulate_without_feedforward(Plan plan) {
  for (PlanSample& s : plan.samples) s.tau.setZero();
  PhysicsOptions o;
  o.controller = PhysicsController::JointPd;
  const PhysicsReport r = simulate_plan(plan, o);
  std::cout << format_physics_report(r);
  return r;
}

PhysicsReport simulate_with_friction_halved(Plan plan) {
  const double mu = plan.task["object"]["friction"].get<double>();
  const double needed = needed_friction(plan);
  std::cout << "friction " << mu << " -> " << 0.5 * mu << ", the plan needs " << needed << "\n";
  EXPECT_LT(0.5 * mu, needed);
  plan.task["object"]["friction"] = 0.5 * mu;
  const PhysicsReport r = simulate_plan(plan);
  std::cout << format_physics_report(r);
  return r;
}

bool some_contact_slipped(const PhysicsReport& r) {
  for (const PhysicsContact& c : r.contacts)
    if (!c.slip_ok || c.losses > 0) return true;
  return false;
}

}  // namespace

// MuJoCo's joint-space inertia, bias forces and fingertips equal the core's (MODEL.md's link
// model) at every sample, and a free finger's plan torque is MuJoCo's inverse dynamics
// M qdd + bias: the MJCF carries the task's masses, inertias, com and gravity exactly.
TEST(Physics, ModelMatchesTheTask) {
  const Plan& plan = fixture();
  const Task task = io::parse_task(plan.task);
  const Scene& scene = task.scene;
  double worst_m = 0.0, worst_g = 0.0, worst_tip = 0.0, worst_tau = 0.0;
  for (int k = 0; k < static_cast<int>(plan.samples.size()); k += 5) {
    const PlanSample& s = plan.samples[k];
    const PhysicsModelTerms t = model_terms(plan, k);
    EXPECT_DOUBLE_EQ(t.object_mass, scene.object.mass);
    EXPECT_DOUBLE_EQ(t.object_inertia, scene.object.inertia_planar);
    for (int j = 0; j < static_cast<int>(scene.fingers.size()); ++j) {
      const Finger& f = scene.fingers[j];
      const FingerVec q(s.q[2 * j], s.q[2 * j + 1], 0.0), qd(s.qd[2 * j], s.qd[2 * j + 1], 0.0);
      FingerKinematics fk;
      forward_kinematics(f, q, fk);
      const FingerMat M = finger_inertia(f, fk);
      const FingerVec g = finger_gravity(f, fk, scene.gravity) + finger_coriolis(f, q, qd);
      worst_tip = std::max(worst_tip, (t.tips.row(j).transpose() - fk.tip.head<2>()).norm());
      worst_m = std::max(worst_m, (t.M.block<2, 2>(2 * j, 2 * j) - M.topLeftCorner<2, 2>()).cwiseAbs().maxCoeff());
      worst_g = std::max(worst_g, (t.bias.segment<2>(2 * j) - g.head<2>()).cwiseAbs().maxCoeff());
      bool holds = false;
      for (const PlanContactForce& c : s.contact_forces) holds = holds || c.finger == f.name;
      if (!holds) {
        const Eigen::Vector2d tau = t.M.block<2, 2>(2 * j, 2 * j) * s.qdd.segment<2>(2 * j) + t.bias.segment<2>(2 * j);
        worst_tau = std::max(worst_tau, (tau - s.tau.segment<2>(2 * j)).cwiseAbs().maxCoeff());
      }
    }
    // Fingers are independent chains: no inertia coupling between them.
    for (int a = 0; a < t.M.rows(); ++a)
      for (int b = 0; b < t.M.cols(); ++b)
        if (a / 2 != b / 2) EXPECT_EQ(t.M(a, b), 0.0);
  }
  std::cout << "MuJoCo vs core: inertia " << worst_m << ", bias " << worst_g << ", tips " << worst_tip
            << " m, free-finger torque " << worst_tau << " N m\n";
  EXPECT_LT(worst_m, 1e-10);
  EXPECT_LT(worst_g, 1e-10);
  EXPECT_LT(worst_tip, 1e-12);
  EXPECT_LT(worst_tau, 1e-8);
}

TEST(Physics, MjcfStatesItsChoices) {
  const std::string xml = build_mjcf(fixture());
  for (const char* s : {"<compiler angle=\"radian\"", "cone=\"elliptic\"", "friction=\"0.8 0 0\"",
                        "<inertial", "type=\"sphere\"", "type=\"capsule\"", "<motor", "gravity=\"0 -9.81 0\"", "<key name=\"plan_start\""})
    EXPECT_NE(xml.find(s), std::string::npos) << s;
  EXPECT_NE(xml.find("type=\"mesh\""), std::string::npos);  // the peg polygon
}

// Every planar shape becomes a MuJoCo model: box and polygon an inset mesh, circle an inset sphere.
TEST(Physics, EveryPlanarShapeLoads) {
  const std::pair<Json, const char*> shapes[] = {
      {{{"type", "box"}, {"size", {1.0, 1.2}}}, "type=\"mesh\""},
      {{{"type", "circle"}, {"radius", 0.6}}, "type=\"sphere\" size=\"0.5988\""},
      {{{"type", "polygon"}, {"vertices", {{0.0, -0.6}, {0.6, 0.3}, {-0.6, 0.3}}}}, "type=\"mesh\""}};
  for (const auto& [shape, expected] : shapes) {
    Plan plan = fixture();
    plan.task["object"]["shape"] = shape;
    EXPECT_NE(build_mjcf(plan).find(expected), std::string::npos) << shape.dump();
    const PhysicsModelTerms t = model_terms(plan, 0);
    EXPECT_EQ(t.object_mass, 1.0);
    EXPECT_EQ(t.object_inertia, 1.0);
  }
}

// The collision shape is the task's, inset: the example plan's peg with a roof added above its
// contacts (the left and right faces keep every contact) replays like the peg, since the contacts
// see the same faces and the mass properties are explicit.
TEST(Physics, OnlyTheTouchedFacesMatter) {
  Plan plan = fixture();
  plan.task["object"]["shape"]["vertices"] = {{-0.5, -0.2}, {0.5, -0.2}, {0.5, 1.0}, {0.0, 1.3}, {-0.5, 1.0}};
  EXPECT_NE(build_mjcf(plan).find("<mesh name=\"object\""), std::string::npos);
  // The roof makes the object longer (1.5 m instead of 1.2 m): the same fingertip radius in metres.
  const PhysicsReport& peg = fixture_report();
  PhysicsOptions o;
  o.tip_radius = peg.tip_radius / 1.5;
  const PhysicsReport r = simulate_plan(plan, o);
  EXPECT_NEAR(r.tip_radius, peg.tip_radius, 1e-15);
  std::cout << format_physics_report(r) << "roofed peg vs peg: final " << r.final_position_error * 1e3 << " vs " << peg.final_position_error * 1e3
            << " mm, " << r.final_angle_error * 180 / M_PI << " vs " << peg.final_angle_error * 180 / M_PI << " deg\n";
  EXPECT_TRUE(r.ok());
  EXPECT_LT(std::abs(r.final_position_error - peg.final_position_error), 0.01 * peg.position_tolerance);
  EXPECT_LT(std::abs(r.final_angle_error - peg.final_angle_error), 0.01 * peg.angle_tolerance);
}

TEST(Physics, ExamplePlanPasses) {
  const PhysicsReport& r = fixture_report();
  std::cout << format_physics_report(r);
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.stopped.empty());
  EXPECT_TRUE(r.warnings.empty());
  EXPECT_LE(r.final_position_error, r.position_tolerance);
  EXPECT_LE(r.final_angle_error, r.angle_tolerance);
  ASSERT_EQ(r.contacts.size(), 3u);  // f1 until the switch, f2 throughout, f3 after it
  for (const PhysicsContact& c : r.contacts) {
    EXPECT_LE(c.max_slip, r.slip_tolerance) << c.finger;
    EXPECT_EQ(c.losses, 0) << c.finger;
    EXPECT_GT(c.force_samples, 0) << c.finger;
    // MuJoCo's contact forces carry the plan's: a few percent of their size.
    EXPECT_LT(c.force_rms_error, 0.1 * c.plan_force_rms) << c.finger;
  }
  EXPECT_EQ(r.steps, 4000);
}

// The check can fail: without the feedforward torques the fingers track their path but do not
// squeeze, and the object falls out of the grasp.
TEST(Physics, ZeroFeedforwardFails) {
  const PhysicsReport r = simulate_without_feedforward(fixture());
  EXPECT_FALSE(r.ok());
  EXPECT_GT(r.final_position_error, r.position_tolerance);
}

// Friction halved below what the plan's forces need (their largest |f_t| / f_n): the contacts slip.
TEST(Physics, HalvedFrictionFails) {
  const PhysicsReport r = simulate_with_friction_halved(fixture());
  EXPECT_FALSE(r.ok());
  bool slipped = false;
  for (const PhysicsContact& c : r.contacts) slipped = slipped || !c.slip_ok;
  EXPECT_TRUE(slipped);
}

// Halving the timestep moves every figure by a small fraction of its tolerance.
TEST(Physics, HalvingTheTimestepChangesLittle) {
  const PhysicsReport& a = fixture_report();
  PhysicsOptions o;
  o.timestep = 0.5 * a.timestep;
  const PhysicsReport b = simulate_plan(fixture(), o);
  std::cout << "timestep " << a.timestep * 1e3 << " ms -> " << b.timestep * 1e3 << " ms\n"
            << "  final position error " << a.final_position_error * 1e3 << " -> " << b.final_position_error * 1e3 << " mm\n"
            << "  final angle error    " << a.final_angle_error * 180 / M_PI << " -> " << b.final_angle_error * 180 / M_PI << " deg\n"
            << "  max position error   " << a.max_position_error * 1e3 << " -> " << b.max_position_error * 1e3 << " mm\n"
            << "  max angle error      " << a.max_angle_error * 180 / M_PI << " -> " << b.max_angle_error * 180 / M_PI << " deg\n"
            << "  torque diff rms      " << a.torque_rms_all << " -> " << b.torque_rms_all << " N m\n"
            << "  torque diff peak     " << a.torque_peak_all << " -> " << b.torque_peak_all << " N m\n";
  EXPECT_TRUE(b.ok());
  EXPECT_EQ(b.steps, 2 * a.steps);
  EXPECT_LT(std::abs(a.final_position_error - b.final_position_error), 0.05 * a.position_tolerance);
  EXPECT_LT(std::abs(a.final_angle_error - b.final_angle_error), 0.05 * a.angle_tolerance);
  EXPECT_LT(std::abs(a.max_position_error - b.max_position_error), 0.05 * a.position_tolerance);
  EXPECT_LT(std::abs(a.max_angle_error - b.max_angle_error), 0.05 * a.angle_tolerance);
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t i = 0; i < a.contacts.size(); ++i) {
    std::cout << "  " << a.contacts[i].finger << " max slip " << a.contacts[i].max_slip * 1e3 << " -> "
              << b.contacts[i].max_slip * 1e3 << " mm, force rms error " << a.contacts[i].force_rms_error << " -> "
              << b.contacts[i].force_rms_error << " N\n";
    EXPECT_LT(std::abs(a.contacts[i].max_slip - b.contacts[i].max_slip), 0.1 * a.slip_tolerance);
  }
  EXPECT_LT(std::abs(a.torque_rms_all - b.torque_rms_all), 0.25 * std::max(a.torque_rms_all, 0.1));
}

TEST(Physics, SpatialPlansAreRefused) {
  Plan plan = fixture();
  plan.dimension = 3;
  try {
    (void)simulate_plan(plan);
    FAIL() << "a spatial plan was simulated";
  } catch (const PhysicsError& e) {
    EXPECT_STREQ(e.what(), "physics replay supports planar plans only");
  }
}

// ---- The baton twirl (tasks/baton_twirl.json), planned in-process as `regrasp plan` does. ------

namespace {

Plan plan_file(const std::string& relative) {
  (void)seed_ompl(1);
  std::ifstream in(std::string(REGRASP_SOURCE_DIR) + "/" + relative);
  const Json doc = Json::parse(in);
  const PlanTaskResult r = plan_task(io::parse_task(doc), doc);
  if (!r.ok) throw std::runtime_error(relative + " does not plan: " + r.error);
  return r.plan;
}

// The shipped baton, planned for 40 rad/s joint servos.
const Plan& baton_plan() {
  static const Plan plan = plan_file("tasks/baton_twirl.json");
  return plan;
}

// The baton's earlier geometry (tests/data/tasks/baton_stiff_servos.json): planned for 100 rad/s
// servos, its last grasp squeezes one end of the baton, which softer joint servos cannot hold.
const Plan& stiff_baton_plan() {
  static const Plan plan = plan_file("tests/data/tasks/baton_stiff_servos.json");
  return plan;
}

// The baseline: every joint on PD (the tests of the servos the plan was checked against).
PhysicsOptions joint_pd() {
  PhysicsOptions o;
  o.controller = PhysicsController::JointPd;
  return o;
}

const PhysicsReport& baton_report() {
  static const PhysicsReport r = simulate_plan(baton_plan(), joint_pd());
  return r;
}

}  // namespace

// The plan passes under the servos it was planned for (planner.servo_frequency, the default
// tracking frequency when the task names one: 40 rad/s), with every contact held.
TEST(PhysicsBaton, PlanPasses) {
  const PhysicsReport& r = baton_report();
  std::cout << format_physics_report(r);
  EXPECT_EQ(r.controller, "joint-pd");
  EXPECT_DOUBLE_EQ(r.tracking_frequency, io::parse_task(baton_plan().task).planner.servo_frequency);
  EXPECT_DOUBLE_EQ(r.tracking_frequency, 40.0);
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.warnings.empty());
  for (const PhysicsContact& c : r.contacts) {
    EXPECT_EQ(c.losses, 0) << c.finger;
    EXPECT_GT(c.plan_min_margin, 0.0) << c.finger;
    EXPECT_GE(c.plan_max_force, c.plan_min_margin) << c.finger;
  }
}

// The baton's earlier geometry with instantaneous regrasps (planner.handover_time 0) under its
// 100 rad/s joint servos: the replay's path for plans without windows (contacts switched at the
// events, each side of an event keeping its own sample's torque) passes too. Both plans' figures
// are printed side by side. (The shipped baton under its 40 rad/s servos needs its windows:
// regrasped instantly it drops the baton.)
TEST(PhysicsBaton, InstantaneousRegraspsPass) {
  (void)seed_ompl(1);
  std::ifstream in(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json");
  Json doc = Json::parse(in);
  doc["planner"]["handover_time"] = 0.0;
  const PlanTaskResult plan = plan_task(io::parse_task(doc), doc);
  ASSERT_TRUE(plan.ok) << plan.error;
  for (const PlanEvent& e : plan.plan.events) EXPECT_FALSE(e.t_contact || e.t_release);
  const PhysicsReport r = simulate_plan(plan.plan, joint_pd());
  const PhysicsReport w = simulate_plan(stiff_baton_plan(), joint_pd());
  for (const PlanEvent& e : stiff_baton_plan().events) EXPECT_TRUE(e.t_contact && e.t_release);
  const auto max_slip = [](const PhysicsReport& x) {
    double m = 0.0;
    for (const PhysicsContact& c : x.contacts) m = std::max(m, c.max_slip);
    return m;
  };
  std::cout << format_physics_report(r) << "instantaneous regrasps: final " << r.final_position_error * 1e3 << " mm, "
            << r.final_angle_error * 180 / M_PI << " deg, max slip " << max_slip(r) * 1e3 << " mm\n"
            << "handover windows:       final " << w.final_position_error * 1e3 << " mm, "
            << w.final_angle_error * 180 / M_PI << " deg, max slip " << max_slip(w) * 1e3 << " mm\n";
  EXPECT_TRUE(r.ok());
  EXPECT_TRUE(r.warnings.empty());
}

// The same plan under the default 20 rad/s servos, half those it was checked against
// (planner.servo_frequency, core/stiffness.hpp): it fails, dropping the baton.
TEST(PhysicsBaton, SofterServosFail) {
  PhysicsOptions o = joint_pd();
  o.tracking_frequency = 20.0;
  const PhysicsReport r = simulate_plan(baton_plan(), o);
  std::cout << format_physics_report(r);
  EXPECT_FALSE(r.ok());
  EXPECT_GT(r.final_angle_error, r.angle_tolerance);
}

TEST(PhysicsBaton, ZeroFeedforwardFails) {
  const PhysicsReport r = simulate_without_feedforward(baton_plan());
  EXPECT_FALSE(r.ok());
  EXPECT_GT(r.final_position_error, r.position_tolerance);
}

TEST(PhysicsBaton, HalvedFrictionFails) {
  const PhysicsReport r = simulate_with_friction_halved(baton_plan());
  EXPECT_FALSE(r.ok());
  EXPECT_TRUE(some_contact_slipped(r));
}

// 0.5 ms is small enough for the baton too: halving it moves the final errors by a few percent of
// their tolerances.
TEST(PhysicsBaton, HalvingTheTimestepChangesLittle) {
  const PhysicsReport& a = baton_report();
  PhysicsOptions o = joint_pd();
  o.timestep = 0.5 * a.timestep;
  const PhysicsReport b = simulate_plan(baton_plan(), o);
  std::cout << "final position error " << a.final_position_error * 1e3 << " -> " << b.final_position_error * 1e3
            << " mm, final angle error " << a.final_angle_error * 180 / M_PI << " -> "
            << b.final_angle_error * 180 / M_PI << " deg\n";
  EXPECT_TRUE(b.ok());
  EXPECT_LT(std::abs(a.final_position_error - b.final_position_error), 0.05 * a.position_tolerance);
  EXPECT_LT(std::abs(a.final_angle_error - b.final_angle_error), 0.05 * a.angle_tolerance);
}

// ---- The object-level controller (planner/physics_controller.hpp) on the baton. ---------------

// The default controller carries the baton to within half the tolerances, every contact held,
// and the report says which controller ran with which gains.
TEST(PhysicsBaton, ObjectControllerWithinHalfTolerance) {
  const PhysicsReport r = simulate_plan(baton_plan());
  std::cout << format_physics_report(r);
  EXPECT_EQ(r.controller, "object");
  EXPECT_TRUE(r.ok());
  EXPECT_LE(r.final_position_error, 0.5 * r.position_tolerance);
  EXPECT_LE(r.final_angle_error, 0.5 * r.angle_tolerance);
  EXPECT_GT(r.object_control.steps, r.steps / 2);
  EXPECT_DOUBLE_EQ(r.object_control.gains.frequency, kDefaultObjectFrequency);
  EXPECT_NE(format_physics_report(r).find("controller  object: w_o = 50 rad/s"), std::string::npos);
  const Json j = physics_report_to_json(r);
  EXPECT_EQ(j.at("controller"), "object");
  EXPECT_EQ(j.at("gains").at("controller"), "object");
  EXPECT_DOUBLE_EQ(j.at("gains").at("object").at("frequency").get<double>(), kDefaultObjectFrequency);
  const Json jp = physics_report_to_json(baton_report());
  EXPECT_EQ(jp.at("controller"), "joint-pd");
  EXPECT_FALSE(jp.at("gains").contains("object"));
}

// The same perturbed world for both controllers: the earlier geometry's baton 30 % lighter than
// the one the plan's torques were computed for, joint PD at the plan's 100 rad/s. The object
// controller ends closer to the plan than joint PD does. (On the shipped baton both end within a
// few hundredths of a degree there; ObjectControllerBeatsJointPdOverPerturbedWorlds compares them
// over the default Monte Carlo draws.)
TEST(PhysicsBaton, ObjectControllerBeatsJointPdOnALighterBaton) {
  Plan plan = stiff_baton_plan();
  plan.task["object"]["mass"] = 0.7 * plan.task["object"]["mass"].get<double>();
  const PhysicsReport obj = simulate_plan(plan), pd = simulate_plan(plan, joint_pd());
  std::cout << "baton mass x0.7: object " << obj.final_position_error * 1e3 << " mm, "
            << obj.final_angle_error * 180 / M_PI << " deg; joint-pd " << pd.final_position_error * 1e3 << " mm, "
            << pd.final_angle_error * 180 / M_PI << " deg\n";
  EXPECT_TRUE(obj.ok()) << format_physics_report(obj);
  EXPECT_LT(obj.final_position_error, 0.5 * pd.final_position_error);
  EXPECT_LT(obj.final_angle_error, 0.5 * pd.final_angle_error);
}

// Softer servos (20 rad/s, half those the plan was checked against): joint PD fails, the object
// controller, whose loop does not rely on the servos' stiffness to hold the squeeze, passes (its
// free fingers at the same 20 rad/s).
TEST(PhysicsBaton, ObjectControllerPassesWhereSofterServosFail) {
  PhysicsOptions o = joint_pd();
  o.tracking_frequency = 20.0;
  const PhysicsReport pd = simulate_plan(baton_plan(), o);
  o.controller = PhysicsController::Object;
  const PhysicsReport obj = simulate_plan(baton_plan(), o);
  std::cout << "20 rad/s: joint-pd " << pd.final_angle_error * 180 / M_PI << " deg, object "
            << obj.final_angle_error * 180 / M_PI << " deg\n";
  EXPECT_FALSE(pd.ok());
  EXPECT_GT(pd.final_angle_error, pd.angle_tolerance);
  EXPECT_TRUE(obj.ok()) << format_physics_report(obj);
  EXPECT_DOUBLE_EQ(obj.tracking_frequency, 20.0);
}

// The earlier geometry under 40 rad/s joint servos: its last grasp's squeeze diverges (the reason
// the shipped baton's geometry was chosen for 40 rad/s, planner/physics.hpp).
TEST(PhysicsBaton, EarlierGeometryFailsUnderFortyRadPerSecondServos) {
  PhysicsOptions o = joint_pd();
  o.tracking_frequency = 40.0;
  const PhysicsReport r = simulate_plan(stiff_baton_plan(), o);
  std::cout << "earlier geometry, 40 rad/s joint-pd: " << r.final_position_error * 1e3 << " mm, "
            << r.final_angle_error * 180 / M_PI << " deg\n";
  EXPECT_FALSE(r.ok());
  EXPECT_GT(r.final_angle_error, r.angle_tolerance);
}

// The same perturbed worlds for both controllers (the default Monte Carlo ranges, 20 draws of
// seed 1), joint PD at the plan's 40 rad/s: the object controller passes in more of them.
TEST(PhysicsBaton, ObjectControllerBeatsJointPdOverPerturbedWorlds) {
  TrialsOptions to;
  to.trials = 20;
  to.seed = 1;
  to.ranges = parse_perturbation_ranges("friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  const TrialsReport obj = run_physics_trials(baton_plan(), {}, to);
  const TrialsReport pd = run_physics_trials(baton_plan(), joint_pd(), to);
  std::cout << "20 perturbed worlds: object " << obj.passed << " pass, joint-pd (40 rad/s) " << pd.passed << "\n";
  EXPECT_EQ(obj.passed, 20);
  EXPECT_LT(pd.passed, obj.passed);
}

// A fingertip calibration error (PhysicsPerturbation::contact_offset) of 0.5 % of the length on
// one holding period at a time, both ways: the period's slip is measured at the sphere that
// touches, so a fingertip that sticks slips about as much as in the nominal run (to a tenth of
// the offset). Measured at the modelled fingertip point instead, the link's rotation relative to
// the baton (about 2.8 rad over f1's last period) turned the 6 mm offset into up to 12 mm of
// "slip".
TEST(PhysicsBaton, SlipIsMeasuredWhereTheFingertipTouches) {
  const PhysicsReport nominal = simulate_plan(baton_plan());
  ASSERT_TRUE(nominal.ok()) << format_physics_report(nominal);
  for (std::size_t p = 0; p < nominal.contacts.size(); ++p)
    for (const double v : {-0.005, 0.005}) {
      PhysicsOptions o;
      o.perturbation.contact_offset.assign(nominal.contacts.size(), 0.0);
      o.perturbation.contact_offset[p] = v;
      const PhysicsReport r = simulate_plan(baton_plan(), o);
      const double change = std::abs(r.contacts[p].max_slip - nominal.contacts[p].max_slip);
      std::cout << r.contacts[p].finger << " period " << p << ", offset " << v * r.object_length * 1e3 << " mm: slip "
                << r.contacts[p].max_slip * 1e3 << " mm (nominal " << nominal.contacts[p].max_slip * 1e3 << ")\n";
      EXPECT_LT(change, 0.1 * std::abs(v) * r.object_length) << r.contacts[p].finger << " period " << p;
    }
}

// The guarded approach: a regrasping fingertip with a calibration error of 0.5 % of the length
// (each regrasp's period in turn, both ways). The plan brings the nominal fingertip to the surface
// with zero penetration; the offset sphere, turned by the finger's rotation relative to the baton,
// stays short of it. Without seeking, at least one such fingertip touches too late and counts as a
// contact loss; with the default guarded approach every one of them holds.
TEST(PhysicsBaton, GuardedApproachReachesTheSurfaceUnderACalibrationError) {
  const PhysicsReport nominal = simulate_plan(stiff_baton_plan());
  int late_without = 0, regrasps = 0;
  for (std::size_t p = 0; p < nominal.contacts.size(); ++p) {
    if (nominal.contacts[p].t_start <= stiff_baton_plan().samples.front().t) continue;  // holds from the start
    ++regrasps;
    for (const double v : {-0.005, 0.005}) {
      PhysicsOptions o;
      o.perturbation.contact_offset.assign(nominal.contacts.size(), 0.0);
      o.perturbation.contact_offset[p] = v;
      const PhysicsReport with = simulate_plan(stiff_baton_plan(), o);
      o.object_control.seek_speed = 0.0;
      const PhysicsReport without = simulate_plan(stiff_baton_plan(), o);
      std::cout << with.contacts[p].finger << " period " << p << ", offset " << v << " L: losses " << with.contacts[p].losses
                << " with seeking, " << without.contacts[p].losses << " without\n";
      EXPECT_EQ(with.contacts[p].losses, 0) << with.contacts[p].finger << " period " << p << " offset " << v;
      EXPECT_TRUE(with.ok()) << format_physics_report(with);
      late_without += without.contacts[p].losses > 0 ? 1 : 0;
    }
  }
  EXPECT_GE(regrasps, 3);
  EXPECT_GE(late_without, 1);
}

// The perturbations change the world, and the margins are what holds in it: the baton planned
// with a 1 N squeeze and no friction or mass margin, and the same planned with the margins
// (friction 0.2, mass 0.15), replayed by the default object controller in worlds with 20 % less
// friction and the object's mass and inertia off by 15 %: the plan without margins fails in at
// least one of them, the robust plan in none.
namespace {

Plan baton_planned_with(double friction_margin, double mass_margin) {
  (void)seed_ompl(1);
  std::ifstream in(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json");
  Json doc = Json::parse(in);
  doc["planner"]["squeeze_margin"] = 1;
  doc["planner"]["friction_margin"] = friction_margin;
  doc["planner"]["mass_margin"] = mass_margin;
  const PlanTaskResult r = plan_task(io::parse_task(doc), doc);
  if (!r.ok) throw std::runtime_error("the baton does not plan: " + r.error);
  return r.plan;
}

}  // namespace

TEST(PhysicsBaton, MarginsHoldWhereAPlanWithoutThemSlips) {
  const Plan fragile = baton_planned_with(0.0, 0.0), robust = baton_planned_with(0.2, 0.15);
  EXPECT_TRUE(simulate_plan(fragile).ok());  // nominally both pass
  EXPECT_TRUE(simulate_plan(robust).ok());
  int fragile_fails = 0;
  for (const double mass : {-0.15, 0.15})
    for (const double inertia : {-0.15, 0.15}) {
      PhysicsOptions o;
      o.perturbation.friction = -0.2;
      o.perturbation.mass = mass;
      o.perturbation.inertia = inertia;
      const PhysicsReport f = simulate_plan(fragile, o), r = simulate_plan(robust, o);
      std::cout << "friction -20 %, mass " << mass << ", inertia " << inertia << ": without margins "
                << (f.ok() ? "passes" : "fails: " + f.failures.front()) << "; with margins "
                << (r.ok() ? "passes" : "fails: " + r.failures.front()) << "\n";
      fragile_fails += f.ok() ? 0 : 1;
      EXPECT_TRUE(r.ok()) << format_physics_report(r);
    }
  EXPECT_GE(fragile_fails, 1);
}
