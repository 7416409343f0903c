// Benchmarks of the contact optimiser and the peg-in-hole map (issue targets: one regrasp
// optimisation with one free planar finger <= 20 ms; the 200 x 200 map <= 0.1 s on 2 cores).
//   build/bin/regrasp_bench --benchmark_filter='Optimize|PinchMap'
#include "planner/contact_optimizer.hpp"
#include "planner/map_sweep.hpp"

#include <benchmark/benchmark.h>

namespace {

using namespace regrasp;
using namespace regrasp::planner;

const OptimizeFile& peg() {
  static const OptimizeFile f = read_optimize_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/peg_in_hole.json");
  return f;
}

// One regrasp: the left finger is placed anywhere on the box, the right finger stays at
// (0.5, 0.5), the object at MODEL.md's reference pose.
void BM_OptimizeOneFreeFinger(benchmark::State& state) {
  OptimizeFile f = peg();
  f.request.free_pose.clear();
  f.request.pose = Pose::planar(0.0, 1.0, 0.0);
  f.request.fixed = {Contact{1, Vec3(0.5, 0.5, 0.0)}};
  f.request.free = {FreeContact{0, {}}};
  const OptimizeRequest req = f.bound();
  int evaluations = 0;
  for (auto _ : state) {
    const OptimizeResult r = optimize_contacts(req);
    if (!r.ok()) state.SkipWithError(r.message.c_str());
    evaluations = r.evaluations;
    benchmark::DoNotOptimize(r.mu_T);
  }
  state.counters["evaluations"] = evaluations;
}
BENCHMARK(BM_OptimizeOneFreeFinger)->Unit(benchmark::kMillisecond);

// The peg-in-hole study's optimisation: both contact heights and the object height free.
void BM_OptimizePegInHole(benchmark::State& state) {
  const OptimizeRequest req = peg().bound();
  int evaluations = 0;
  for (auto _ : state) {
    const OptimizeResult r = optimize_contacts(req);
    evaluations = r.evaluations;
    benchmark::DoNotOptimize(r.mu_T);
  }
  state.counters["evaluations"] = evaluations;
}
BENCHMARK(BM_OptimizePegInHole)->Unit(benchmark::kMillisecond);

// The 200 x 200 map with full feasibility, on state.range(0) threads.
void BM_PinchMap(benchmark::State& state) {
  MapSpec spec = peg().map;
  spec.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    const PinchMap m = sweep_pinch_map(peg().scene, spec, peg().request.pose, peg().request.weights,
                                       peg().request.feasibility);
    benchmark::DoNotOptimize(m.best);
  }
  state.counters["cells"] = spec.y_t.count * spec.y_c.count;
}
BENCHMARK(BM_PinchMap)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
