// regrasp optimize FILE.json: place the free contacts (and free pose components) to maximise
// mu_T subject to the grasp's feasibility (planner/contact_optimizer.hpp; file format in
// planner/optimizer_io.hpp). Prints the best grasp as one JSON object.
#include "planner/contact_optimizer.hpp"
#include "planner/optimizer_io.hpp"
#include "tools/cli.hpp"
#include "tools/eval_error.hpp"

#include <cmath>
#include <iostream>

namespace regrasp::cli {
namespace {

void setup_optimize(CLI::App& sub) {
  auto file = std::make_shared<std::string>();
  sub.add_option("FILE", *file, "grasp file with free contacts (planner/optimizer_io.hpp)")->required();
  sub.callback([file]() {
    const planner::OptimizeFile f = load_or_fail([&] { return planner::read_optimize_file(*file); });
    const planner::OptimizeResult r = planner::optimize_contacts(f.bound());
    if (!r.ok()) throw Failure(*file + ": " + planner::status_name(r.status) + ": " + r.message);
    std::cout << planner::optimize_result_to_json(f, r).dump(2) << "\n";
  });
}

const bool registered = add_command("optimize", "place free contacts to maximise mu_T (Ipopt)", setup_optimize);

}  // namespace
}  // namespace regrasp::cli
