// regrasp measure GRASP.json: mu_T, the singular values of N_T and the accuracy directions, raw
// (the paper's) and time-normalised (core/measure.hpp).
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"
#include "tools/cli.hpp"
#include "tools/eval_error.hpp"

#include <iostream>

namespace regrasp::cli {
namespace {

void setup_measure(CLI::App& sub) {
  auto file = std::make_shared<std::string>();
  sub.add_option("GRASP", *file, "grasp file (core/io/FORMATS.md)")->required();
  sub.callback([file]() {
    const io::GraspFile g = load_or_fail([&] { return io::read_grasp_file(*file); });
    MeasureReport report;
    const EvalStatus st = measure_report(g.scene, g.grasp, g.scene.weights, report);
    if (!st.ok()) throw Failure(eval_error_message(st, "contacts"));
    std::cout << io::measure_to_json(g.scene, g.grasp, report).dump(2) << "\n";
  });
}

const bool registered = add_command("measure", "evaluate mu_T of one grasp", setup_measure);

}  // namespace
}  // namespace regrasp::cli
