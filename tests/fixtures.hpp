// Shared test fixtures: the MODEL.md reference scene built in code, the shipped example files,
// and seeded random configurations.
#pragma once

#include "core/io/scene_io.hpp"
#include "core/model.hpp"

#include <random>
#include <string>

namespace regrasp::test {

inline std::string source_path(const std::string& relative) {
  return std::string(REGRASP_SOURCE_DIR) + "/" + relative;
}

// MODEL.md's peg-in-hole reference: fingertips at (+-0.5, y_t), contacts at (+-0.5, y_c) on the
// object, object centre at (0, y_t - y_c), phi = 0.
inline Scene peg_in_hole_scene() {
  Scene s;
  s.dimension = 2;
  s.gravity = Vec3(0.0, -9.81, 0.0);
  for (int i = 0; i < 2; ++i) {
    Finger f;
    f.name = i == 0 ? "left" : "right";
    f.base = Vec2(i == 0 ? -0.5 : 0.5, 0.0);
    f.elbow = i == 0 ? -1 : 1;
    f.planar_links = {PlanarLink{1, 1, 1, 0.5}, PlanarLink{1, 1, 1, 0.5}};
    make_planar_chain(f);
    s.fingers.push_back(f);
  }
  s.object.mass = 1.0;
  s.object.inertia_planar = 1.0;
  s.object.shape.type = ShapeType::Box;
  s.object.shape.size = Vec3(1.0, 2.0, 0.0);
  s.weights = Eigen::Vector3d(20.0, 1.0, 20.0);
  return s;
}

inline Grasp peg_in_hole_grasp(double y_t, double y_c) {
  Grasp g;
  g.pose = Pose::planar(0.0, y_t - y_c, 0.0);
  g.contacts = {Contact{0, Vec3(-0.5, y_c, 0.0)}, Contact{1, Vec3(0.5, y_c, 0.0)}};
  return g;
}

inline io::GraspFile spatial_example() { return io::read_grasp_file(source_path("tasks/nda_box_grasp.json")); }

// Fixed seed; override with REGRASP_TEST_SEED for exploration.
inline std::mt19937 rng() {
  const char* env = std::getenv("REGRASP_TEST_SEED");
  return std::mt19937(env ? static_cast<unsigned>(std::stoul(env)) : 20261213u);
}

}  // namespace regrasp::test
