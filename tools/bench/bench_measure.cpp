// mu_T evaluation speed (issue 2): the peg-in-hole reference grasp (planar, 2 fingers) and the
// spatial 3-finger example. Each iteration is one full evaluate_measure: IK, J, W#, E, M_sys,
// Lambda_O, G, N_T and its SVD (the TimeNormalised variants also rho(P), core/measure.hpp).
// Also the force-closure test of a planar 3-contact grasp (Qhull's hull of its 6 cone-edge
// wrenches), which the sequence search runs once per candidate grasp.
// Run: build/bin/regrasp_bench --benchmark_filter='Measure|ForceClosure'
#include "core/contact.hpp"
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"

#include <benchmark/benchmark.h>

namespace {

void run_measure(benchmark::State& state, const char* file,
                 regrasp::MeasureScale scale = regrasp::MeasureScale::Raw) {
  const regrasp::io::GraspFile g = regrasp::io::read_grasp_file(std::string(REGRASP_SOURCE_DIR) + "/" + file);
  regrasp::MeasureWorkspace ws;
  regrasp::Grasp grasp = g.grasp;
  int i = 0;
  for (auto _ : state) {
    // Vary the pose slightly so nothing can be hoisted out of the loop.
    grasp.pose.position.x() = g.grasp.pose.position.x() + 1e-6 * (i++ & 7);
    const regrasp::EvalStatus st = regrasp::evaluate_measure(g.scene, grasp, g.scene.weights, ws, /*warm=*/true, scale);
    benchmark::DoNotOptimize(st);
    benchmark::DoNotOptimize(ws.mu_T);
  }
}

void BM_MeasurePlanarPegInHole(benchmark::State& state) { run_measure(state, "tasks/peg_in_hole_grasp.json"); }
void BM_MeasureSpatialNdaBox(benchmark::State& state) { run_measure(state, "tasks/nda_box_grasp.json"); }

void BM_MeasureTimeNormalisedPlanarPegInHole(benchmark::State& state) {
  run_measure(state, "tasks/peg_in_hole_grasp.json", regrasp::MeasureScale::TimeNormalised);
}
void BM_MeasureTimeNormalisedSpatialNdaBox(benchmark::State& state) {
  run_measure(state, "tasks/nda_box_grasp.json", regrasp::MeasureScale::TimeNormalised);
}

// Three contacts on a 1.2 x 0.4 box (two on the bottom face, one on the top), mu 0.8.
void BM_ForceClosurePlanarThreeContacts(benchmark::State& state) {
  Eigen::MatrixXd points(2, 3), normals(2, 3);
  points << -0.3, 0.2, 0.0, -0.2, -0.2, 0.2;
  normals << 0.0, 0.0, 0.0, 1.0, 1.0, -1.0;
  regrasp::ForceClosureOptions o;
  o.mu = 0.8;
  o.characteristic_length = 0.63;
  int i = 0;
  for (auto _ : state) {
    points(0, 2) = 1e-6 * (i++ & 7);
    const regrasp::ForceClosureResult r = regrasp::force_closure(points, normals, o);
    benchmark::DoNotOptimize(r.epsilon);
  }
}

BENCHMARK(BM_ForceClosurePlanarThreeContacts)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MeasurePlanarPegInHole)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MeasureSpatialNdaBox)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MeasureTimeNormalisedPlanarPegInHole)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_MeasureTimeNormalisedSpatialNdaBox)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace
