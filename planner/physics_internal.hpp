// The physics replay's internal declarations (planner/physics*.cpp only; not installed): what its
// sources share. planner/physics.hpp describes the model, the run and the criteria they implement:
//   physics.cpp          the embedded task and the perturbation's none()
//   physics_mjcf.cpp     the MJCF model (build_mjcf), MuJoCo's compiler and model_terms
//   physics_report.cpp   the report as JSON and as text
#pragma once

#include "planner/physics.hpp"

#include "core/model.hpp"
#include "core/plan.hpp"

#include <mujoco/mujoco.h>

#include <memory>
#include <string>

namespace regrasp::planner::detail {

constexpr double kTimeEps = 1e-9;  // s: io::kSampleRateTolerance, times k * dt round off far below
// A contact starts with zero penetration and builds its force within a few time constants; the
// force comparison skips the samples before that.
constexpr double kForceSettleTimeconsts = 2.5;

// ---- MuJoCo plumbing (physics_mjcf.cpp) -----------------------------------------------------------

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// Where MuJoCo's warning handler keeps the first warning text of this thread's replay (null: it
// keeps none).
extern thread_local std::string* warning_sink;

// MuJoCo's model of the MJCF text; PhysicsError when MuJoCo refuses it.
ModelPtr load_mjcf(const std::string& xml);

// ---- the task (physics.cpp) ---------------------------------------------------------------------

// The plan's embedded task (io::parse_task), planar plans only: PhysicsError for a spatial plan,
// io::InputError with the path prefixed "task" for an invalid task.
Task parse_plan_task(const Plan& plan);

// ---- the model (physics_mjcf.cpp) ---------------------------------------------------------------

// The derived sizes of a model: L, rho and the task.
struct ModelSpec {
  Task task;
  double length = 1.0;  // L
  double rho = 0.0;     // fingertip radius
};

ModelSpec model_spec(const Plan& plan, const PhysicsOptions& o);

// The MJCF document (build_mjcf) of the spec's hand and object, with the plan's first sample as
// its keyframe.
std::string mjcf_text(const Plan& plan, const ModelSpec& s, const PhysicsOptions& o);

// ---- report text (physics_report.cpp) -----------------------------------------------------------

// printf's format f of v.
std::string fmt(const char* f, double v);
// A length in mm below 1 m, else in m; an angle (rad) in degrees; 3 significant digits.
std::string mm(double v);
std::string deg(double v);

}  // namespace regrasp::planner::detail
