// Physics replay speed (issue 7 target: replaying a 3 s plan takes <= 2 s). Each iteration is one
// full simulate_plan: task parse, MJCF build and compile, every 0.5 ms step of the plan.
//   build/bin/regrasp_bench --benchmark_filter=Physics
// BM_PhysicsReplayExample replays the 2 s example plan (3 fingers, 2 in contact, like the baton
// twirl); its counter s_per_3s_plan is the wall time scaled to a 3 s plan. BM_PhysicsReplayPlan
// replays the plan file named by REGRASP_PHYSICS_PLAN (e.g. the baton twirl's
// `regrasp plan tasks/baton_twirl.json -o baton.plan.json`) and is skipped without it.
#include "core/io/plan_io.hpp"
#include "tools/bench/bench_plans.hpp"
#include "planner/physics.hpp"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

namespace {

void replay(benchmark::State& state, const regrasp::Plan& plan) {
  double duration = 0.0;
  bool ok = false;
  for (auto _ : state) {
    const regrasp::planner::PhysicsReport r = regrasp::planner::simulate_plan(plan);
    duration = r.duration;
    ok = r.ok();
    benchmark::DoNotOptimize(r.final_position_error);
  }
  state.counters["plan_seconds"] = duration;
  state.counters["passed"] = ok ? 1 : 0;
  // Seconds per iteration scaled to a 3 s plan: an inverted rate is time / (value * iterations).
  state.counters["s_per_3s_plan"] =
      benchmark::Counter(duration / 3.0, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_PhysicsReplayExample(benchmark::State& state) {
  replay(state, regrasp::bench::example_plan());
}
BENCHMARK(BM_PhysicsReplayExample)->Unit(benchmark::kMillisecond);

void BM_PhysicsReplayPlan(benchmark::State& state) {
  if (const auto plan = regrasp::bench::env_plan(state)) replay(state, *plan);
}
BENCHMARK(BM_PhysicsReplayPlan)->Unit(benchmark::kMillisecond);

}  // namespace
