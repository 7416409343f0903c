// Perturbed physics replays and their Monte Carlo trials (planner/physics.hpp PhysicsPerturbation,
// planner/physics_trials.hpp).
//
// Fast (no simulation): the --perturb grammar and its one-line errors, the pinned seed and draw
// streams, the percentiles, and that friction, mass and inertia scales reach MuJoCo's model.
// Long (ctest label `long`, PhysicsTrials.*): the same seed gives the same trials whatever the
// thread count; zero ranges reproduce the plain replay exactly; each perturbation changes the
// simulated world as stated (friction down -> the baton slips where the nominal passes, a start
// offset is the first trace sample's error, a contact offset moves MuJoCo's contact point along
// the surface, torque noise is reproducible from its seed and changes the run).
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "planner/physics.hpp"
#include "planner/physics_trials.hpp"
#include "planner/plan_task.hpp"
#include "planner/sequence_planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>

using namespace regrasp;
using namespace regrasp::planner;

namespace {

const Plan& fixture() {
  static const Plan p = io::read_plan_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json");
  return p;
}

const PhysicsReport& fixture_report() {
  static const PhysicsReport r = simulate_plan(fixture());
  return r;
}

std::string parse_error(const std::string& text) {
  try {
    (void)parse_perturbation_ranges(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

void expect_same_run(const PhysicsReport& a, const PhysicsReport& b) {
  EXPECT_EQ(a.failures, b.failures);
  EXPECT_EQ(a.final_position_error, b.final_position_error);
  EXPECT_EQ(a.final_angle_error, b.final_angle_error);
  EXPECT_EQ(a.max_position_error, b.max_position_error);
  EXPECT_EQ(a.max_angle_error, b.max_angle_error);
  ASSERT_EQ(a.trace.size(), b.trace.size());
  for (std::size_t k = 0; k < a.trace.size(); ++k) EXPECT_EQ(a.trace[k].pose, b.trace[k].pose) << k;
  ASSERT_EQ(a.contacts.size(), b.contacts.size());
  for (std::size_t i = 0; i < a.contacts.size(); ++i) EXPECT_EQ(a.contacts[i].max_slip, b.contacts[i].max_slip) << i;
}

// Plans a shipped task file (seed 1) through the library.
PlanTaskResult plan_file(const std::string& relative) {
  (void)seed_ompl(1);
  std::ifstream in(std::string(REGRASP_SOURCE_DIR) + "/" + relative);
  const io::Json doc = io::Json::parse(in);
  return plan_task(io::parse_task(doc), doc);
}

}  // namespace

TEST(PerturbationRanges, ParsesAndFormats) {
  const PerturbationRanges r = parse_perturbation_ranges("friction=0.2, mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  EXPECT_EQ(r.friction, 0.2);
  EXPECT_EQ(r.mass, 0.15);
  EXPECT_EQ(r.inertia, 0.2);
  EXPECT_EQ(r.contact, 0.005);
  EXPECT_EQ(r.start, 0.002);
  EXPECT_EQ(r.torque_noise, 0.02);
  EXPECT_EQ(format_perturbation_ranges(r), "friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  const PerturbationRanges some = parse_perturbation_ranges("contact=0.01");
  EXPECT_EQ(some.contact, 0.01);
  EXPECT_EQ(some.friction, 0.0);
  EXPECT_EQ(parse_perturbation_ranges("").friction, 0.0);  // no key: no perturbation
}

TEST(PerturbationRanges, BadStringsNameTheKey) {
  const std::pair<const char*, const char*> cases[] = {
      {"frction=0.2", "unknown key 'frction'"},     {"mass=-0.1", "mass: -0.1 must be >= 0"},
      {"friction=abc", "friction: 'abc' is not a number"}, {"friction=1", "friction: 1 must be < 1"},
      {"mass=1.5", "mass: 1.5 must be < 1"},        {"inertia=2", "inertia: 2 must be < 1"},
      {"start", "start: no value"},                 {"contact=nan", "contact: 'nan' is not a finite number"},
      {"start=0.1,start=0.2", "start: given twice"}, {"friction=0.1,,mass=0.1", "empty item"},
      {"torque_noise=0.1x", "torque_noise: '0.1x' is not a number"}};
  for (const auto& [text, expect] : cases) {
    const std::string e = parse_error(text);
    EXPECT_EQ(e.rfind("--perturb: ", 0), 0u) << text << ": " << e;
    EXPECT_NE(e.find(expect), std::string::npos) << text << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << text;
  }
  EXPECT_EQ(parse_error("contact=3,start=1"), "");  // lengths may exceed 1
}

// The seed and draw streams are pinned: they are a pure function of (seed, trial) with portable
// arithmetic, so a change shows here (and would change every report).
TEST(PerturbationRanges, DrawsArePinnedAndIndependent) {
  EXPECT_EQ(trial_seed(1, 0), 3069472533636442495ull);
  EXPECT_NE(trial_seed(1, 1), trial_seed(1, 0));
  EXPECT_NE(trial_seed(2, 0), trial_seed(1, 0));
  PerturbationRanges r = parse_perturbation_ranges("friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  const PhysicsPerturbation p = draw_perturbation(r, trial_seed(1, 0), 3);
  EXPECT_EQ(p.friction, 0.08104420954355103);
  EXPECT_EQ(p.contact_offset[2], 0.0010509338775123978);
  EXPECT_LE(std::abs(p.friction), 0.2);
  EXPECT_LE(std::abs(p.mass), 0.15);
  EXPECT_LE(std::abs(p.start.x()), 0.002);
  EXPECT_LE(std::abs(p.start.z()), 0.004);
  ASSERT_EQ(p.contact_offset.size(), 3u);
  for (double c : p.contact_offset) EXPECT_LE(std::abs(c), 0.005);
  EXPECT_EQ(p.torque_noise, 0.02);
  // A key's draws do not depend on the other keys' ranges; a zero range draws 0.
  PerturbationRanges only = {};
  only.friction = 0.2;
  const PhysicsPerturbation q = draw_perturbation(only, trial_seed(1, 0), 3);
  EXPECT_EQ(q.friction, p.friction);
  EXPECT_EQ(q.mass, 0.0);
  EXPECT_EQ(q.contact_offset, std::vector<double>(3, 0.0));
  EXPECT_EQ(q.torque_noise_seed, p.torque_noise_seed);
  EXPECT_TRUE(draw_perturbation({}, trial_seed(1, 0), 3).none());
  EXPECT_FALSE(p.none());
}

TEST(PerturbationRanges, Percentiles) {
  std::vector<double> v;
  for (int i = 100; i >= 0; --i) v.push_back(i);  // 0..100 in any order
  const Percentiles p = percentiles(v);
  EXPECT_DOUBLE_EQ(p.p50, 50.0);
  EXPECT_DOUBLE_EQ(p.p90, 90.0);
  EXPECT_DOUBLE_EQ(p.p99, 99.0);
  EXPECT_DOUBLE_EQ(p.max, 100.0);
  const Percentiles two = percentiles({1.0, 3.0});
  EXPECT_DOUBLE_EQ(two.p50, 2.0);
  EXPECT_DOUBLE_EQ(two.p90, 2.8);
  EXPECT_DOUBLE_EQ(percentiles({}).max, 0.0);
}

// The scales reach MuJoCo's model: mass and inertia independently (model_terms reads MuJoCo's
// body), the friction coefficient in the MJCF; an unperturbed model is the plain one.
TEST(PhysicsPerturbation, ScalesReachTheModel) {
  const PhysicsModelTerms nominal = model_terms(fixture(), 0);
  PhysicsOptions o;
  o.perturbation.mass = 0.1;
  const PhysicsModelTerms heavier = model_terms(fixture(), 0, o);
  EXPECT_DOUBLE_EQ(heavier.object_mass, 1.1 * nominal.object_mass);
  EXPECT_DOUBLE_EQ(heavier.object_inertia, nominal.object_inertia);
  o.perturbation.inertia = -0.2;
  const PhysicsModelTerms both = model_terms(fixture(), 0, o);
  EXPECT_DOUBLE_EQ(both.object_mass, 1.1 * nominal.object_mass);
  EXPECT_DOUBLE_EQ(both.object_inertia, 0.8 * nominal.object_inertia);
  EXPECT_EQ(both.M, nominal.M);  // the hand is not perturbed

  const double mu = fixture().task["object"]["friction"].get<double>();
  PhysicsOptions f;
  f.perturbation.friction = -0.25;
  const std::string xml = build_mjcf(fixture(), f);
  const auto at = xml.find("friction=\"");
  ASSERT_NE(at, std::string::npos);
  EXPECT_EQ(std::strtod(xml.c_str() + at + 10, nullptr), mu * (1.0 - 0.25));
  EXPECT_EQ(build_mjcf(fixture()).find(xml.substr(at, 30)), std::string::npos);  // not the nominal value
  PhysicsOptions zero;
  zero.perturbation.contact_offset = {0.0, 0.0, 0.0};
  EXPECT_TRUE(zero.perturbation.none());
  EXPECT_EQ(build_mjcf(fixture(), zero), build_mjcf(fixture()));
  PhysicsOptions bad;
  bad.perturbation.mass = -1.0;
  EXPECT_THROW(build_mjcf(fixture(), bad), PhysicsError);
}

// ---- long: simulations -------------------------------------------------------------------------

// Same seed, same per-trial results and rate, with one thread or two.
TEST(PhysicsTrials, SameSeedSameResultsAnyThreadCount) {
  TrialsOptions to;
  to.trials = 4;
  to.seed = 11;
  to.ranges = parse_perturbation_ranges("friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  to.threads = 1;
  const TrialsReport a = run_physics_trials(fixture(), {}, to);
  to.threads = 2;
  const TrialsReport b = run_physics_trials(fixture(), {}, to);
  std::cout << format_trials_report(a) << format_trials_report(b);
  EXPECT_EQ(a.options.threads, 1);
  EXPECT_EQ(b.options.threads, 2);
  ASSERT_EQ(a.trials.size(), 4u);
  ASSERT_EQ(b.trials.size(), 4u);
  EXPECT_EQ(a.success_rate, b.success_rate);
  EXPECT_EQ(a.passed, b.passed);
  EXPECT_EQ(a.worst, b.worst);
  for (std::size_t i = 0; i < a.trials.size(); ++i) {
    const TrialResult &x = a.trials[i], &y = b.trials[i];
    EXPECT_EQ(x.index, static_cast<int>(i));
    EXPECT_EQ(x.seed, trial_seed(11, static_cast<int>(i)));
    EXPECT_EQ(x.seed, y.seed);
    EXPECT_EQ(x.ok, y.ok);
    EXPECT_EQ(x.failures, y.failures);
    EXPECT_EQ(x.final_position_error, y.final_position_error) << i;
    EXPECT_EQ(x.final_angle_error, y.final_angle_error) << i;
    EXPECT_EQ(x.max_slip, y.max_slip) << i;
    EXPECT_EQ(x.drawn.contact_offset, y.drawn.contact_offset);
    EXPECT_EQ(x.drawn.friction, y.drawn.friction);
    // The trials are perturbed: none reproduces the nominal run.
    EXPECT_NE(x.final_position_error, a.nominal.final_position_error) << i;
  }
  // The JSON reports agree but for the wall times.
  auto results = [](const TrialsReport& r) {
    nlohmann::json j = trials_report_to_json(r)["trial_results"];
    for (nlohmann::json& t : j) t.erase("wall_seconds");
    return j;
  };
  EXPECT_EQ(results(a), results(b));
}

// Zero ranges: every trial is the plain replay, exactly.
TEST(PhysicsTrials, ZeroPerturbationIsThePlainReplay) {
  TrialsOptions to;
  to.trials = 2;
  to.threads = 2;
  const TrialsReport r = run_physics_trials(fixture(), {}, to);
  const PhysicsReport& plain = fixture_report();
  expect_same_run(r.nominal, plain);
  EXPECT_EQ(r.passed, 2);
  for (const TrialResult& t : r.trials) {
    EXPECT_TRUE(t.drawn.none());
    EXPECT_EQ(t.final_position_error, plain.final_position_error);
    EXPECT_EQ(t.final_angle_error, plain.final_angle_error);
    EXPECT_EQ(t.max_position_error, plain.max_position_error);
    ASSERT_EQ(t.trace.size(), plain.trace.size());  // both are among the worst two
    for (std::size_t k = 0; k < t.trace.size(); ++k)
      EXPECT_EQ(t.trace[k].position_error, (plain.trace[k].pose.head<2>() - plain.trace[k].plan_pose.head<2>()).norm());
  }
  // An explicit all-zero perturbation is the default one.
  PhysicsOptions o;
  o.perturbation.contact_offset = std::vector<double>(plain.contacts.size(), 0.0);
  o.perturbation.torque_noise_seed = 12345;
  expect_same_run(simulate_plan(fixture(), o), plain);
}

// The baton twirl's forces sit on their cones' edges (plan margins below a newton): with half the
// friction coefficient its contacts slip and the run fails, where the nominal world passes.
TEST(PhysicsTrials, LowFrictionFailsTheBaton) {
  const PlanTaskResult plan = plan_file("tasks/baton_twirl.json");
  ASSERT_TRUE(plan.ok) << plan.error;
  const PhysicsReport nominal = simulate_plan(plan.plan);
  EXPECT_TRUE(nominal.ok()) << format_physics_report(nominal);
  PhysicsOptions o;
  o.perturbation.friction = -0.5;
  const PhysicsReport low = simulate_plan(plan.plan, o);
  std::cout << format_physics_report(low);
  EXPECT_FALSE(low.ok());
  bool slipped = false;
  for (const PhysicsContact& c : low.contacts) slipped = slipped || !c.slip_ok || c.losses > 0;
  EXPECT_TRUE(slipped);
}

// The object starts where the perturbation puts it: the first trace sample (t0, before any step)
// is off the plan by exactly the offset (x, y in fractions of L, the angle in rad).
TEST(PhysicsTrials, StartOffsetIsTheFirstSamplesError) {
  PhysicsOptions o;
  o.perturbation.start = Eigen::Vector3d(0.001, -0.002, 0.003);
  const PhysicsReport r = simulate_plan(fixture(), o);
  ASSERT_FALSE(r.trace.empty());
  const Eigen::Vector3d e = r.trace.front().pose - r.trace.front().plan_pose;
  EXPECT_NEAR(e.x(), 0.001 * r.object_length, 1e-12);
  EXPECT_NEAR(e.y(), -0.002 * r.object_length, 1e-12);
  EXPECT_NEAR(e.z(), 0.003, 1e-12);
  EXPECT_EQ(fixture_report().trace.front().pose, fixture_report().trace.front().plan_pose);
  EXPECT_NE(r.final_position_error, fixture_report().final_position_error);
}

// The hand closes on the object where a start error puts it (PhysicsPerturbation::start). The
// suite's triangle starts in a wedge grasp: both contacts on its upper faces, normals pointing
// down. With the object 2 mm lower than planned and the fingers at the plan's angles, it starts
// out of both contacts and falls (so it did before the fingers closed on it); closed on it, the
// controller lifts it back onto its path.
TEST(PhysicsTrials, HoldingFingersCloseOnAStartError) {
  const PlanTaskResult plan = plan_file("tasks/suite/triangle_wedge_ccw_60.json");
  ASSERT_TRUE(plan.ok) << plan.error;
  ASSERT_FALSE(plan.plan.samples.empty());
  const Plan& p = plan.plan;
  const auto& f0 = p.samples[0].contact_forces;
  ASSERT_EQ(f0.size(), 2u);
  for (const auto& f : f0) {
    ASSERT_TRUE(f.normal.has_value());
    EXPECT_LT((*f.normal)[1], -0.4) << "the first grasp is no longer a wedge";
  }
  PhysicsOptions o;
  o.perturbation.start = Eigen::Vector3d(0.0, -0.002 / 0.9, 0.0);  // 2 mm lower (L = 0.9 m)
  const PhysicsReport r = simulate_plan(p, o);
  EXPECT_TRUE(r.ok()) << format_physics_report(r);
  for (const PhysicsContact& c : r.contacts) EXPECT_EQ(c.losses, 0) << c.finger;
}

// A contact offset moves where MuJoCo's contact touches the object, along the surface, by the
// offset (to a twentieth of it: the regrasping fingertip arrives at a pose error that differs
// from the nominal run's); the joints are the plan's either way.
TEST(PhysicsTrials, ContactOffsetMovesTheTouchPoint) {
  const PhysicsReport& nominal = fixture_report();
  ASSERT_EQ(nominal.contacts.size(), 3u);
  PhysicsOptions o;
  o.perturbation.contact_offset = {0.003, -0.002, 0.004};
  const PhysicsReport r = simulate_plan(fixture(), o);
  std::cout << format_physics_report(r);
  for (std::size_t i = 0; i < 3; ++i) {
    const double want = o.perturbation.contact_offset[i] * r.object_length;
    const double got = r.contacts[i].touch_offset - nominal.contacts[i].touch_offset;
    std::cout << r.contacts[i].finger << ": touch offset " << got * 1e3 << " mm, drawn " << want * 1e3 << " mm\n";
    EXPECT_NEAR(got, want, 0.05 * std::abs(want)) << r.contacts[i].finger;
  }
  EXPECT_NE(r.final_position_error, nominal.final_position_error);
}

// Torque noise: the same seed gives the same run, another seed another one, and both differ from
// the nominal run.
TEST(PhysicsTrials, TorqueNoiseIsSeeded) {
  PhysicsOptions o;
  o.perturbation.torque_noise = 0.05;
  o.perturbation.torque_noise_seed = 7;
  const PhysicsReport a = simulate_plan(fixture(), o), b = simulate_plan(fixture(), o);
  o.perturbation.torque_noise_seed = 8;
  const PhysicsReport c = simulate_plan(fixture(), o);
  expect_same_run(a, b);
  EXPECT_NE(a.final_position_error, c.final_position_error);
  EXPECT_NE(a.final_position_error, fixture_report().final_position_error);
  EXPECT_NE(c.final_position_error, fixture_report().final_position_error);
}
