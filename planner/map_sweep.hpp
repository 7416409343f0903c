// The symmetric pinch map of the peg-in-hole study (paper section IV-A, Fig. 5(a)): mu_T over the
// fingertip height y_t and the body-fixed contact height y_c, with the object on the y axis.
//
// Cell (i, j): y_t = spec.y_t.at(i), y_c = spec.y_c.at(j); contacts at body points (-w/2, y_c)
// (spec.left) and (w/2, y_c) (spec.right) of the w x h box; object pose (x, y_t - y_c, phi) with
// x and phi from `pose`. A cell is evaluable when mu_T can be computed (IK, J, W, M_sys fine)
// and feasible when, in addition, check_grasp passes with `options`.
//
// Speed: holding and force closure depend on the pose only through its rotation (see
// ContactConditions), so they are computed once per y_c column and reused for every y_t; the
// columns are shared out in contiguous blocks over std::threads, each with its own GraspChecker (and so
// its own MeasureWorkspace). The result does not depend on the thread count.
#pragma once

#include "planner/grasp_check.hpp"
#include "planner/optimizer_io.hpp"

#include <vector>

namespace regrasp::planner {

struct PinchMap {
  MapAxis y_t, y_c;
  // Row-major with y_t outer: cell (i, j) at i * y_c.count + j.
  std::vector<double> mu_T;              // 0 where not evaluable
  std::vector<unsigned char> evaluable;
  std::vector<unsigned char> feasible;
  std::vector<GraspFailure> failure;
  int best = -1;                         // feasible cell of largest mu_T (-1: none)
  double seconds = 0.0;                  // wall time of the sweep
  int threads = 0;
  std::size_t index(int i, int j) const { return static_cast<std::size_t>(i) * static_cast<std::size_t>(y_c.count) + static_cast<std::size_t>(j); }
};

// Contacts and pose of one cell of the pinch.
void pinch_grasp(const Scene& scene, const MapSpec& spec, const Pose& pose, double y_t, double y_c,
                 std::vector<Contact>& contacts, Pose& cell_pose);

// Throws std::invalid_argument when the scene is not planar, the object is not a box or the
// fingers are not set.
[[nodiscard]] PinchMap sweep_pinch_map(const Scene& scene, const MapSpec& spec, const Pose& pose,
                                       const Eigen::VectorXd& weights, const FeasibilityOptions& options);

}  // namespace regrasp::planner
