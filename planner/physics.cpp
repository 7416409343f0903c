// Physics replay of a plan in MuJoCo; see physics.hpp for the model, the run and the criteria.
// This file: the plan's embedded task (io::parse_task, core/io/FORMATS.md "Plan file": the task
// embedded verbatim), what the replay checks of a plan against the task it is given (physics.hpp,
// "A plan and its task"; the joint names "<finger>/q1", "<finger>/q2" of core/plan.hpp), the
// Plan-only entry points, which parse the embedded task and call the Task ones, and
// PhysicsPerturbation::none(). The model is built in physics_mjcf.cpp, run in physics_run.cpp,
// measured in physics_measure.cpp and reported in physics_report.cpp (declarations they share:
// physics_internal.hpp).
#include "planner/physics_internal.hpp"

#include "core/io/json_reader.hpp"
#include "planner/task_io.hpp"

#include <algorithm>
#include <string>
#include <vector>

namespace regrasp::planner {
namespace detail {

// ---- the task ----------------------------------------------------------------------------------

Task parse_plan_task(const Plan& plan) {
  if (plan.dimension != 2) throw PhysicsError("physics replay supports planar plans only");
  return io::parse_embedded_task(plan.task);
}

void check_plan_fits_task(const Task& task, const Plan& plan) {
  if (plan.dimension != 2 || task.scene.dimension != 2) throw PhysicsError("physics replay supports planar plans only");
  const Scene& scene = task.scene;
  const std::vector<std::string>& names = plan.joint_names;
  // The hand's joints, each finger's q1 and q2, are the plan's, each once.
  std::vector<std::string> fingers;
  for (const Finger& f : scene.fingers) fingers.push_back(f.name);
  const std::vector<std::string> hand = plan_joint_names(fingers, std::vector<int>(fingers.size(), 2));
  for (const std::string& joint : hand)
    if (std::find(names.begin(), names.end(), joint) == names.end())
      throw PhysicsError("physics: the plan has no joint " + joint);
  for (auto a = names.begin(); a != names.end(); ++a) {
    if (std::find(hand.begin(), hand.end(), *a) == hand.end())
      throw PhysicsError("physics: plan joint " + *a + " is not in the task's hand");
    if (std::find(names.begin(), a, *a) != a) throw PhysicsError("physics: the plan names joint " + *a + " twice");
  }
  const auto nj = static_cast<Eigen::Index>(names.size());
  for (std::size_t k = 0; k < plan.samples.size(); ++k) {
    const PlanSample& s = plan.samples[k];
    if (s.q.size() != nj || s.qd.size() != nj || s.tau.size() != nj)
      throw PhysicsError("physics: sample " + std::to_string(k) + " lacks q, qd or tau of the plan's " +
                         std::to_string(nj) + " joints");
    for (const PlanContactForce& c : s.contact_forces)
      if (scene.finger_index(c.finger) < 0) throw PhysicsError("physics: unknown finger " + c.finger + " in samples");
  }
  for (const PlanPhase& p : plan.phases)
    for (const std::string& f : p.fingers)
      if (scene.finger_index(f) < 0) throw PhysicsError("physics: unknown finger " + f + " in phases");
  for (const PlanEvent& e : plan.events)
    for (const std::string* f : {&e.release, &e.regrasp})
      if (scene.finger_index(*f) < 0) throw PhysicsError("physics: unknown finger " + *f + " in events");
}

}  // namespace detail

// ---- the Plan-only entry points: the embedded task ---------------------------------------------

std::string build_mjcf(const Plan& plan, const PhysicsOptions& options) {
  return build_mjcf(detail::parse_plan_task(plan), plan, options);
}

PhysicsReport simulate_plan(const Plan& plan, const PhysicsOptions& options) {
  return simulate_plan(detail::parse_plan_task(plan), plan, options);
}

PhysicsModelTerms model_terms(const Plan& plan, int sample, const PhysicsOptions& options) {
  return model_terms(detail::parse_plan_task(plan), plan, sample, options);
}

bool PhysicsPerturbation::none() const {
  return friction == 0.0 && mass == 0.0 && inertia == 0.0 && start.isZero(0.0) && torque_noise == 0.0 &&
         std::none_of(contact_offset.begin(), contact_offset.end(), [](double v) { return v != 0.0; });
}

}  // namespace regrasp::planner
