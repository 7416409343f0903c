// The band of mu_T under contact-placement errors (beyond the paper): how far the measure of a
// grasp moves when its contacts land a little off the planned points, and whether the grasp
// still holds when the friction is also lower than planned.
//
// One grasp (object pose, holding contacts r_k in O, the phase's weights T): every contact is
// moved along the object's boundary by an arc length d_k (counter-clockwise > 0, core/shape.hpp)
// for every combination of d_k in a grid of `grid` evenly spaced offsets over [-delta, delta]
// (grid 3: -delta, 0, +delta; grid^k grasps for k contacts, the nominal one included), and each
// moved grasp is evaluated as the planner evaluates one (planner/grasp_check.hpp): the joint
// angles re-solved by inverse kinematics on each finger's branch, mu_T = sigma_min / sigma_max of
// N_T = T N (core/measure.hpp), and holding of the object's load at the pose (gravity and the
// motion's acceleration) in the cones of the lowest friction mu (1 - friction_fraction). The band
// is [min, max] of mu_T over the moved grasps that have one. Nothing is dropped silently: a
// moved contact that leaves the face it is on (past a corner of a box or polygon) or that its
// finger cannot reach (IK), and a moved grasp whose J, W or M_sys is singular, have no mu_T and
// are counted as off_face, unreachable or singular; a moved grasp outside a joint limit or that
// no internal force holds at the lowest friction is in the band and counted as joint_limit or
// not_holding.
//
// Friction does not enter N (core/MODEL.md: N is built from M_sys, Lambda_O and G, which hold no
// friction coefficient), so the friction range changes no band; it only decides which moved
// grasps still hold.
//
// mu_T need not be monotone in the offsets, so the grid's corners need not bound it: on the
// baton's plan a 41-point grid over the same box reaches up to 4 % of the band's width beyond the
// 3-point grid's range. With grid 3 (the default; up to 3 contacts, every grid grasp evaluated)
// the band therefore also evaluates mu_T at the minimum and the maximum of the tensor-product
// quadratic through the grid's 3^k values (found on a 21-point grid per axis, 11 for 3
// contacts, without evaluating mu_T): at most two more grasps, and the band is still the range
// of evaluated grasps. tests/planner/test_mu_band.cpp compares it with a 41-point grid over the
// same box on a planar pinch and on every sample of the baton's plan.
//
// A plan (add_plan_band): the band of every `every`-th sample of each phase (the phase's first
// and last samples always) for the phase's k-contact grasp at the sample's pose; inside a
// handover window that is the grasp whose mu_T the sample carries (core/plan.hpp). Each phase
// gets the summary PlanPhaseBand, the plan's summary the settings.
#pragma once

#include "planner/task.hpp"
#include "core/model.hpp"
#include "core/plan.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace regrasp::planner {

// The contact error of the Monte Carlo physics trials' default (planner/physics_trials.hpp:
// contact=0.005, in fractions of the object length L): the default delta is that fraction of L.
inline constexpr double kDefaultBandDeltaFraction = 0.005;
// The trials' default friction range (friction=0.2).
inline constexpr double kDefaultBandFriction = 0.2;
inline constexpr int kMaxBandGrid = 41;
// band_report marks a phase FRAGILE when its band's lo falls below this fraction of the nominal.
inline constexpr double kFragileBandRatio = 0.5;
inline constexpr int kMaxBandCombinations = 100000;  // grid^k per grasp

struct BandOptions {
  double delta = -1.0;  // m; < 0: kDefaultBandDeltaFraction * object_length(shape)
  double friction_fraction = kDefaultBandFriction;  // [0, 1)
  int grid = 3;         // odd, 3 .. kMaxBandGrid
  int every = 1;        // >= 1
  // grid 3: also evaluate mu_T where the quadratic through the grid's values has its extremes
  // (the header comment)
  bool refine = true;
};

// The object length L, PlanarShape::extent (the larger side of the bounding box: a box's longer
// side, a circle's diameter): the physics replay's slip threshold and tip radius, the trials'
// errors and the band's default delta all scale by it. std::invalid_argument for a spatial shape.
double object_length(const ShapeSpec& shape);

// Throws std::invalid_argument with a one-line message naming the option ("delta: ...").
void validate_band_options(const BandOptions& options);
// delta in metres for the scene (the default resolved).
double band_delta(const Scene& scene, const BandOptions& options);

struct GraspBand {
  double nominal = 0.0;   // mu_T of the unmoved grasp
  double lo = 0.0, hi = 0.0;
  std::vector<double> lo_offsets, hi_offsets;  // d_k (m) where lo / hi are reached
  double min_holding_margin = 0.0;  // N: over the moved grasps with a mu_T (< 0: one slips)
  PlanBandIssues issues;  // over the grid's grasps and the refinement's
  int combinations = 0;   // grid^k
  int refined = 0;        // grasps evaluated by the refinement (0-2)
};

// The band of one planar grasp. `acceleration` is the object's [xdd, ydd, phidd] (empty: at
// rest). Throws std::invalid_argument for a spatial scene, bad options or an unmoved grasp that
// cannot be evaluated (its message names the cause).
GraspBand grasp_band(const Scene& scene, const Pose& pose, const std::vector<Contact>& contacts,
                     const Eigen::VectorXd& weights, const Eigen::VectorXd& acceleration,
                     double delta, const BandOptions& options);

// Fills samples[].mu_T_band / band_issues, phases[].mu_T_band and summary.mu_T_band of a planar
// plan of `task` (any band it had is replaced). Throws std::invalid_argument (bad options, a
// spatial plan, a phase grasp that cannot be evaluated at a sample: "phases[2] at t = 1.2 s:
// ...").
void add_plan_band(const Task& task, Plan& plan, const BandOptions& options);

// One line per phase: "phase 1 (f2 + f3, 0.62-1.31 s): mu_T 0.0205-0.0213, band [0.0198,
// 0.0227] at +-6 mm, worst 93.0 % of nominal at t = 0.70 s; every moved grasp holds at mu 1.2
// (min margin 31.2 N)", the issues' counts over the phase's (sample, grasp) pairs, and FRAGILE
// when worst_ratio < kFragileBandRatio. Empty for a plan without a band.
std::vector<std::string> band_report(const Plan& plan);

}  // namespace regrasp::planner
