// Monte Carlo physics trials speed (target: 200 trials of the baton twirl within 30 s wall on a
// 2-core machine). Each iteration is one run_physics_trials: the nominal replay and every
// perturbed one, each with its own MJCF build and compile, on all cores.
//   build/bin/regrasp_bench --benchmark_filter=PhysicsTrials
// BM_PhysicsTrialsExample runs 20 trials of the 2 s example plan; BM_PhysicsTrialsPlan runs 200
// trials of the plan file named by REGRASP_PHYSICS_PLAN (e.g. the baton twirl's
// `regrasp plan tasks/baton_twirl.json -o baton.plan.json`) and is skipped without it. Both draw
// the `regrasp replay --trials` default ranges; counters: trials, threads, success rate and the
// wall time per trial.
#include "core/io/plan_io.hpp"
#include "tools/bench/bench_plans.hpp"
#include "planner/physics_trials.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cstdlib>
#include <string>

namespace {

void trials(benchmark::State& state, const regrasp::Plan& plan, int n) {
  regrasp::planner::TrialsOptions to;
  to.trials = n;
  to.seed = 1;
  to.ranges = regrasp::planner::parse_perturbation_ranges(
      "friction=0.2,mass=0.15,inertia=0.2,contact=0.005,start=0.002,torque_noise=0.02");
  double rate = 0.0;
  int threads = 0;
  double wall = 0.0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    const regrasp::planner::TrialsReport r = regrasp::planner::run_physics_trials(plan, {}, to);
    rate = r.success_rate;
    threads = r.options.threads;
    benchmark::DoNotOptimize(r.passed);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  state.counters["trials"] = n;
  state.counters["threads"] = threads;
  state.counters["success_rate"] = rate;
  // Wall seconds per trial (the benchmark's rate counters divide by the main thread's CPU time).
  state.counters["s_per_trial"] = wall / (static_cast<double>(state.iterations()) * n);
}

void BM_PhysicsTrialsExample(benchmark::State& state) {
  trials(state, regrasp::bench::example_plan(), 20);
}
BENCHMARK(BM_PhysicsTrialsExample)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_PhysicsTrialsPlan(benchmark::State& state) {
  if (const auto plan = regrasp::bench::env_plan(state)) trials(state, *plan, 200);
}
BENCHMARK(BM_PhysicsTrialsPlan)->Unit(benchmark::kSecond)->UseRealTime()->Iterations(1);

}  // namespace
