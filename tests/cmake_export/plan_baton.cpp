// Plans a task through the installed library (planner/plan_task.hpp), verifies the plan
// (core/verify.hpp) and writes it: plan_baton TASK.json OUT.plan.json. Exit 0 when the plan
// verifies.
#include <regrasp/core/io/json_reader.hpp>
#include <regrasp/core/io/plan_io.hpp>
#include <regrasp/core/verify.hpp>
#include <regrasp/planner/plan_task.hpp>
#include <regrasp/planner/sequence_planner.hpp>
#include <regrasp/planner/task_io.hpp>

#include <cstdio>
#include <exception>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: plan_baton TASK.json OUT.plan.json\n");
    return 2;
  }
  try {
    const nlohmann::json doc = regrasp::io::read_file_strict(argv[1]);
    const regrasp::Task task = regrasp::io::parse_task(doc);
    (void)regrasp::planner::seed_ompl(1);
    const regrasp::planner::PlanTaskResult r = regrasp::planner::plan_task(task, doc);
    if (!r.ok) {
      std::fprintf(stderr, "plan_baton: %s\n", r.error.c_str());
      return 1;
    }
    const regrasp::VerifyReport v = regrasp::verify_plan(r.plan);
    std::printf("phases %zu, events %zu, samples %zu, min mu_T %.6g, violations %ld\n", r.plan.phases.size(),
                r.plan.events.size(), r.plan.samples.size(), r.plan.summary.min_mu_T, v.violations());
    if (!v.ok() || r.plan.events.empty() || !(r.plan.summary.min_mu_T > 0.0)) return 1;
    regrasp::io::write_plan_file(r.plan, argv[2]);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plan_baton: %s\n", e.what());
    return 1;
  }
}
