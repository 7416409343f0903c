// Reader of the optimisation file: input of `regrasp optimize` and `regrasp map`.
//
// A grasp file (FORMATS.md) whose contacts may be free, plus optional blocks:
//   "contacts": [{"finger": "left", "point": "free", "faces": ["left"]},   // placed by the optimiser
//                {"finger": "right", "point": [0.5, 0.2]}]                 // fixed, as in a grasp file
//       "faces" (only with "point": "free"): names of the shape's faces the contact may use
//       (core/shape.hpp: box "right", "top", "left", "bottom"; polygon "edge<i>"; circle "arc";
//       spatial box "+x" ... "-z", cylinder "side", "top", "bottom", sphere "surface");
//       omitted: every face.
//   "free_pose": [{"component": "y", "lo": 0.2, "hi": 1.8}, ...]
//       free components of x_O with bounds; the value in "pose" is then ignored. Planar
//       components "x", "y" (m), "phi" (rad); spatial "x", "y", "z" (m) and "rx", "ry", "rz"
//       (rad: a rotation vector in U applied to the orientation in "pose", bounds on that offset).
//   "feasibility": {"f_min", "holding_margin", "min_epsilon", "min_clearance" (numbers >= 0),
//                   "check_collisions", "check_force_closure" (booleans),
//                   "object_acceleration" (dim x_O numbers)}    (planner/grasp_check.hpp)
//   "measure": "raw" (the paper's mu_T, default) or "time_normalised" (core/measure.hpp): the
//       mu_T that is maximised and reported (the result's "measure" names it)
//   "optimizer": {"starts", "max_iterations", "samples_per_variable"}      (counts >= 1)
//   "map": the pinch sweep of `regrasp map` (paper Fig. 5):
//       {"y_t": {"lo", "hi", "count"}, "y_c": {"lo", "hi", "count"}, "threads"}
//       It uses the first two contacts (both fingers, points ignored) as the symmetric pinch:
//       the first finger on the box's face at x = -w/2, the second at x = +w/2, both at body
//       height y_c; the object at (x, y_t - y_c, phi) with x and phi from "pose", so that at
//       phi = 0 both fingertips are at height y_t. Defaults: y_t from 0.2 to the shorter
//       finger's reach l1 + l2 (where J is singular), y_c over the usable part of the left
//       face (corner margin excluded), 200 x 200, threads = hardware concurrency.
// Unknown fields anywhere are errors, reported with their JSON path (io::InputError).
#pragma once

#include "core/io/scene_io.hpp"
#include "planner/contact_optimizer.hpp"

#include <optional>
#include <string>

namespace regrasp::planner {

struct MapAxis {
  double lo = 0.0;
  double hi = 0.0;
  int count = 200;
  double at(int i) const { return count <= 1 ? lo : lo + (hi - lo) * double(i) / double(count - 1); }
};

struct MapSpec {
  int left = -1;   // finger on the face at x = -w/2 (first contact)
  int right = -1;  // finger on the face at x = +w/2 (second contact)
  MapAxis y_t, y_c;
  int threads = 0;  // 0: hardware concurrency
};

struct OptimizeFile {
  Scene scene;
  OptimizeRequest request;  // request.scene is null: use bound()
  MapSpec map;              // defaults filled in when "map" is absent
  bool has_map = false;
  // The request with its scene pointer set to this file's scene.
  OptimizeRequest bound() const {
    OptimizeRequest r = request;
    r.scene = &scene;
    return r;
  }
};

OptimizeFile parse_optimize_file(const io::Json& doc);
OptimizeFile read_optimize_file(const std::string& filename);

// `regrasp optimize`'s result (also the Python bindings'): {contacts [{finger, point, free, face
// (free ones), force, joint_angles}], pose, mu_T, internal_force, holding_margin, epsilon,
// clearance (when finite), torques, status, ipopt_status, evaluations, sample_evaluations,
// starts}, and measure ("time_normalised") when the file asks for that one. force, internal_force and torques are the ones a plan would use (core/holding.hpp:
// the smallest squeeze of the best internal force reaching FeasibilityOptions::squeeze_margin);
// holding_margin is the best internal force's.
io::Json optimize_result_to_json(const OptimizeFile& file, const OptimizeResult& result);

}  // namespace regrasp::planner
