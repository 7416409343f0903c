// Replays a plan in MuJoCo through the installed library (planner/physics.hpp):
// replay_baton PLAN.json. Exit 0 when the physics check passes.
#include <regrasp/core/io/plan_io.hpp>
#include <regrasp/planner/physics.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: replay_baton PLAN.json\n");
    return 2;
  }
  try {
    const regrasp::Plan plan = regrasp::io::read_plan_file(argv[1]);
    const regrasp::planner::PhysicsReport r = regrasp::planner::simulate_plan(plan);
    std::printf("physics: %s, final error %.3g mm, %.3g deg\n", r.ok() ? "passed" : "failed",
                r.final_position_error * 1e3, r.final_angle_error * 180.0 / 3.14159265358979323846);
    return r.ok() ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "replay_baton: %s\n", e.what());
    return 1;
  }
}
