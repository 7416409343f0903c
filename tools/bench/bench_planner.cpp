// Benchmarks of the regrasp planner (issue target: the baton twirl plans in <= 1 s end to end).
//   build/bin/regrasp_bench --benchmark_filter='PlanBaton|SequenceScaling'
// SequenceScaling runs generated tasks: F fingers (3 to 6) on an arc under a 1.2 x 0.3 baton like
// the baton twirl's, turning 180 deg in 3 s with S switches (3 to 12) at equal angles, T =
// diag(20, 20, 1) and, in the last phase, diag(20, 20, 20). It reports the search's time and
// cost, whether a sequence exists, and the gap to exhaustive enumeration (same model, so the
// same lattice and checks) where the enumeration stays under 2e5 sequences.
#include "core/io/scene_io.hpp"
#include "planner/plan_task.hpp"
#include "planner/task_io.hpp"

#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>

namespace {

using namespace regrasp;
using namespace regrasp::planner;

const nlohmann::json& baton_json() {
  static const nlohmann::json j = io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tasks/baton_twirl.json");
  return j;
}

void BM_PlanBaton(benchmark::State& state) {
  (void)seed_ompl(1);
  const Task task = io::parse_task(baton_json());
  for (auto _ : state) {
    const PlanTaskResult r = plan_task(task, baton_json());
    if (!r.ok) state.SkipWithError(r.error.c_str());
    benchmark::DoNotOptimize(r.plan.summary.min_mu_T);
    state.counters["cost"] = r.sequence.cost;
    state.counters["placements"] = r.sequence.placements;
    state.counters["repairs"] = r.transit_repairs;
  }
}
// Wall time, with the CPU of every thread (the lattice's placements run on the machine's cores).
BENCHMARK(BM_PlanBaton)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime()->UseRealTime();

nlohmann::json generated_task(int fingers, int switches) {
  nlohmann::json t = baton_json();
  t.erase("description");
  t["object"]["shape"]["size"] = {1.2, 0.3};  // the baton's earlier size, so that figures stay comparable
  nlohmann::json list = nlohmann::json::array();
  for (int i = 0; i < fingers; ++i) {
    // Bases on an arc of radius 1.1 about (0, 0.5), from 200 to 340 deg; elbows alternate so
    // that neighbouring fingers bend away from each other.
    const double a = (200.0 + 140.0 * i / (fingers - 1)) * M_PI / 180.0;
    nlohmann::json f = t["hand"]["fingers"][0];
    f["name"] = "f" + std::to_string(i + 1);
    f["base"] = {1.1 * std::cos(a), 0.5 + 1.1 * std::sin(a)};
    f["elbow"] = i < fingers / 2 ? -1 : 1;
    list.push_back(f);
  }
  t["hand"]["fingers"] = list;
  nlohmann::json phases = nlohmann::json::array();
  for (int k = 0; k <= switches; ++k) {
    const double from = 180.0 * k / (switches + 1);
    phases.push_back({{"from_deg", from}, {"weights", k == switches ? nlohmann::json{20, 20, 20} : nlohmann::json{20, 20, 1}}});
  }
  t["phases"] = phases;
  t["planner"] = {{"seed", 1}};
  return t;
}

void BM_SequenceScaling(benchmark::State& state) {
  (void)seed_ompl(1);
  const int fingers = static_cast<int>(state.range(0)), switches = static_cast<int>(state.range(1));
  const Task task = io::parse_task(generated_task(fingers, switches));
  for (auto _ : state) {
    auto model = std::make_shared<SequenceModel>(task, sequence_options(task), place_at_cell_centres);
    SearchSettings s;
    s.informed = true;
    s.time_limit = 60.0;
    const auto t0 = std::chrono::steady_clock::now();
    const SequenceResult found = plan_sequence(model, s);
    state.counters["search_s"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    state.counters["analysis_s"] = found.analysis_seconds;
    state.counters["feasible"] = found.ok() ? 1 : 0;
    state.counters["cost"] = found.ok() ? found.cost : -1.0;
    state.counters["grasps"] = [&] {
      double n = 0;
      for (int p = 0; p < model->phase_count(); ++p) n += static_cast<double>(model->continuable_nodes(p).size());
      return n;
    }();
    state.PauseTiming();
    const SequenceResult all = enumerate_sequences(model, 200000);
    state.ResumeTiming();
    state.counters["exhaustive_cost"] = all.ok() ? all.cost : -1.0;
    state.counters["gap"] = found.ok() && all.ok() ? found.cost - all.cost : -1.0;
  }
}
BENCHMARK(BM_SequenceScaling)
    ->ArgsProduct({{3, 4, 5, 6}, {3, 6, 9, 12}})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(1)
    ->MeasureProcessCPUTime()
    ->UseRealTime();

}  // namespace
