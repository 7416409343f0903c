// The holding forces of one grasp, as a plan uses them (core/MODEL.md "Robust holding"). One
// computation for every user: the grasp check (holding, the servo stability and the torque limits
// are checked on these forces), the schedule (the plan's contact forces and torques) and the
// contact optimiser's reported forces.
//
// For the evaluated grasp in a Workspace (W#, E, M_O, g_O at the pose), the object acceleration
// x_O'' and the inward unit normals (in U, one column per contact):
//   loads    F = [W# S_v (M_O x_O'' + g_O)]_v, the nominal load first, then the corners of the
//            mass margin (load_vertices);
//   best     the LP: lambda* maximising the worst cone margin over the loads in the cones of
//            mu (1 - margins.friction), normal forces at least f_min (solve_holding_robust);
//   squeeze  s in [0, 1], the smallest multiple of lambda* whose worst margin over the loads in
//            those cones reaches margins.squeeze (or best's margin when lower)
//            (smallest_squeeze_robust);
//   lambda = s lambda*,  f_C = F_0 + E lambda  (eq. 3-4: the nominal load's force).
// The torques that hold the grasp then follow from eq. 6, tau = M_sys [x_O''; lambda] + g_sys.
#pragma once

#include "core/contact.hpp"
#include "core/dynamics.hpp"
#include "core/model.hpp"

#include <Eigen/Core>

namespace regrasp {

// Defaults of the margins a plan's holding forces keep (ForceMargins; a task's planner block can
// set each, planner/task.hpp):
//   squeeze   cone margin (N) every holding contact keeps, inside the friction cone narrowed by
//             the friction margin, at the worst load of the mass margin: a floor that keeps each
//             contact loaded. The planner scales it with the load unless the task sets it
//             (planner/task.hpp default_squeeze_margin); kDefaultSqueezeMargin is its floor.
//   friction  planned contact forces stay inside the cone of mu (1 - friction);
//   mass      holding stays feasible, with the plan's internal force, for the object's mass and
//             inertia each scaled by any factor in [1 - mass, 1 + mass].
inline constexpr double kDefaultSqueezeMargin = 1.0;
inline constexpr double kDefaultFrictionMargin = 0.25;
inline constexpr double kDefaultMassMargin = 0.15;

// The margins the holding forces of a plan keep (core/MODEL.md "Robust holding"): contact forces
// f_C = W# (S (M_O x_O'' + g_O)) + E lambda with one internal force lambda for every load scale
// S = diag(s_m (translation), s_I (rotation)), s_m, s_I in {1 - mass, 1 + mass} and 1, inside the
// cones of mu (1 - friction) with at least `squeeze` newtons of cone margin.
struct ForceMargins {
  double squeeze = kDefaultSqueezeMargin;  // N
  double friction = kDefaultFrictionMargin;  // fraction of mu, in [0, 1)
  double mass = kDefaultMassMargin;          // fraction of the mass and of the inertia, in [0, 1)
};

struct HoldingForces {
  Eigen::MatrixXd loads;   // cK x V: the loads, nominal first
  HoldingResult best;      // the LP's largest worst margin (narrowed cones) and its lambda*
  double squeeze = 0.0;    // s
  Eigen::VectorXd lambda;  // s lambda* (size cols(E); empty for a grasp without internal forces)
  Eigen::VectorXd f_C;     // F_0 + E lambda, stacked per contact
  // False when the LP gave no finite force (non-finite input): lambda and f_C are then empty.
  bool finite() const { return best.f_C.allFinite() && f_C.size() > 0; }
};

// `sys`: a Workspace filled by evaluate_dynamics (or evaluate_measure) for the grasp;
// `object_acceleration`: size sys.n (empty: at rest); `normals_U`: c x k; `mu`: the task's
// friction coefficient (narrowed here by margins.friction).
HoldingForces holding_forces(const Workspace& sys, const Eigen::VectorXd& object_acceleration,
                             const Eigen::MatrixXd& normals_U, double mu, const ForceMargins& margins,
                             double f_min = 0.0);

}  // namespace regrasp
