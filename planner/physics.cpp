// Physics replay of a plan in MuJoCo; see physics.hpp for the model, the run and the criteria.
// This file: the plan's embedded task (io::parse_task, core/io/FORMATS.md "Plan file": the task
// embedded verbatim) and PhysicsPerturbation::none(). The model is built in physics_mjcf.cpp, run
// in physics_run.cpp, measured in physics_measure.cpp and reported in physics_report.cpp
// (declarations they share: physics_internal.hpp).
#include "planner/physics_internal.hpp"

#include "core/io/json_reader.hpp"
#include "core/io/scene_io.hpp"

#include <algorithm>
#include <string>

namespace regrasp::planner {
namespace detail {

// ---- the task ----------------------------------------------------------------------------------

Task parse_plan_task(const Plan& plan) {
  if (plan.dimension != 2) throw PhysicsError("physics replay supports planar plans only");
  try {
    return io::parse_task(plan.task);
  } catch (const io::InputError& e) {
    const std::string path = e.path.empty() ? std::string("(root)") : e.path;
    throw io::InputError(e.path.empty() ? "task" : "task." + e.path,
                         std::string(e.what()).substr(path.size() + 2));
  }
}

}  // namespace detail

bool PhysicsPerturbation::none() const {
  return friction == 0.0 && mass == 0.0 && inertia == 0.0 && start.isZero(0.0) && torque_noise == 0.0 &&
         std::none_of(contact_offset.begin(), contact_offset.end(), [](double v) { return v != 0.0; });
}

}  // namespace regrasp::planner
