// Robust holding in plans (core/MODEL.md "Robust holding") and the planner's finer lattice: the
// contact forces of a plan planned with a friction margin lie inside the narrowed cones, while
// those of the same task planned without margins do not (so the check can fail); a task whose
// own lattice admits no sequence plans on the finer one.
#include "core/contact.hpp"
#include "core/io/scene_io.hpp"
#include "core/verify.hpp"
#include "planner/plan_task.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>

namespace regrasp::planner {
namespace {

using io::Json;

Json baton_json() { return io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json"); }

// The smallest cone margin, in the cones of `mu`, over the contact forces of the samples outside
// the handover windows (inside one the forces blend two grasps' and carry no margin of their own).
double smallest_margin(const Plan& plan, double mu) {
  ConeParams cone;
  cone.mu = mu;
  double worst = std::numeric_limits<double>::infinity();
  for (const PlanSample& s : plan.samples) {
    bool in_window = false;
    for (const PlanEvent& e : plan.events)
      in_window = in_window || (e.t_contact && e.t_release && s.t >= *e.t_contact - 1e-9 && s.t <= *e.t_release + 1e-9);
    if (in_window) continue;
    for (const PlanContactForce& f : s.contact_forces) {
      if (!f.normal) continue;
      worst = std::min(worst, cone_margin(f.force, *f.normal, cone));
    }
  }
  return worst;
}

PlanTaskResult plan_with(double friction_margin, double mass_margin) {
  Json j = baton_json();
  j["planner"]["squeeze_margin"] = 1;  // no absolute margin to hide the fractions behind
  j["planner"]["friction_margin"] = friction_margin;
  j["planner"]["mass_margin"] = mass_margin;
  return plan_task(io::parse_task(j), j);
}

TEST(RobustHolding, PlanForcesKeepTheNarrowedCones) {
  const double mu = io::parse_task(baton_json()).scene.object.friction;
  const PlanTaskResult robust = plan_with(0.2, 0.15);
  ASSERT_TRUE(robust.ok) << robust.error;
  EXPECT_TRUE(verify_plan(robust.plan).ok());
  const double robust_margin = smallest_margin(robust.plan, 0.8 * mu);
  EXPECT_GE(robust_margin, -1e-6) << "a force leaves the cone of 0.8 mu";
  const PlanTaskResult fragile = plan_with(0.0, 0.0);
  ASSERT_TRUE(fragile.ok) << fragile.error;
  // Without margins the smallest squeeze puts forces at the edge of the task's own cones, outside
  // the narrowed ones: the check above is not vacuous.
  EXPECT_LT(smallest_margin(fragile.plan, 0.8 * mu), -1.0);
  EXPECT_GE(smallest_margin(fragile.plan, mu), -1e-6);
}

TEST(RobustHolding, MarginsAreReadAndChecked) {
  Json j = baton_json();
  j["planner"]["friction_margin"] = 0.3;
  j["planner"]["mass_margin"] = 0.05;
  const Task t = io::parse_task(j);
  EXPECT_DOUBLE_EQ(t.planner.friction_margin, 0.3);
  EXPECT_DOUBLE_EQ(t.planner.mass_margin, 0.05);
  const SequenceOptions o = sequence_options(t);
  EXPECT_DOUBLE_EQ(o.feasibility.friction_margin, 0.3);
  EXPECT_DOUBLE_EQ(o.feasibility.mass_margin, 0.05);
  Json none = baton_json();
  none["planner"].erase("friction_margin");
  EXPECT_DOUBLE_EQ(io::parse_task(none).planner.friction_margin, kDefaultFrictionMargin);
}

// The squeeze margin scales with the load unless the task sets it: 10 % of the object's weight,
// never below 1 N; the planner plans with it, and a plan's holding forces keep it in the narrowed
// cones (outside the handover windows).
TEST(RobustHolding, DefaultSqueezeMarginScalesWithTheWeight) {
  Json j = baton_json();
  j["planner"].erase("squeeze_margin");
  Task t = io::parse_task(j);
  EXPECT_FALSE(t.planner.squeeze_margin.has_value());
  const double weight = t.scene.object.mass * t.scene.gravity.norm();
  EXPECT_DOUBLE_EQ(squeeze_margin(t), kDefaultSqueezeWeightFraction * weight);
  EXPECT_DOUBLE_EQ(sequence_options(t).feasibility.squeeze_margin, kDefaultSqueezeWeightFraction * weight);
  t.scene.object.mass = 0.2;  // 0.2 N: the floor
  EXPECT_DOUBLE_EQ(squeeze_margin(t), kDefaultSqueezeMargin);
  j["planner"]["squeeze_margin"] = 0.5;  // the task's own, even below the floor
  EXPECT_DOUBLE_EQ(squeeze_margin(io::parse_task(j)), 0.5);

  // Planned with the default: every holding contact keeps at least that margin in the cones of
  // mu (1 - friction_margin) (the nominal load; the mass margin's loads only add to it).
  Json d = baton_json();
  d["planner"].erase("squeeze_margin");
  const Task td = io::parse_task(d);
  const PlanTaskResult r = plan_task(td, d);
  ASSERT_TRUE(r.ok) << r.error;
  const double mu = td.scene.object.friction * (1.0 - td.planner.friction_margin);
  EXPECT_GE(smallest_margin(r.plan, mu), squeeze_margin(td) * (1.0 - 1e-6));
  // and the 1 N floor alone would leave a smaller one: the default is not vacuous here.
  d["planner"]["squeeze_margin"] = kDefaultSqueezeMargin;
  const PlanTaskResult floor = plan_task(io::parse_task(d), d);
  ASSERT_TRUE(floor.ok) << floor.error;
  EXPECT_LT(smallest_margin(floor.plan, mu), squeeze_margin(td) - 0.5);
}

// The thick box of the suite has no sequence on 12 cells per face (its grasps hold only near a
// corner of the box); on 24 it plans, and the plan says which lattice it used.
TEST(Lattice, FinerLatticeWhenTheTasksOwnHasNoSequence) {
  Json j = io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/suite/box_thick_ccw_90_one_switch.json");
  j["planner"]["max_extra_regrasps"] = 0;
  Json coarse = j;
  coarse["planner"]["cells_per_face"] = 12;
  Task t = io::parse_task(coarse);
  // The task's own lattice alone, searched exhaustively: no sequence.
  auto model = std::make_shared<SequenceModel>(t, sequence_options(t), place_at_cell_centres);
  EXPECT_EQ(enumerate_sequences(model).status, SequenceStatus::Infeasible);
  const PlanTaskResult r = plan_task(t, coarse);
  ASSERT_TRUE(r.ok) << r.error;
  ASSERT_TRUE(r.plan.summary.planner.has_value());
  EXPECT_EQ(r.plan.summary.planner->at("cells_per_face").get<int>(), 24);
  EXPECT_TRUE(verify_plan(r.plan).ok());
}

}  // namespace
}  // namespace regrasp::planner
