// regrasp measure GRASP.json: mu_T, the singular values of N_T and the accuracy directions.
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
    MeasureWorkspace ws;
    const EvalStatus st = evaluate_measure(g.scene, g.grasp, g.scene.weights, ws);
    if (!st.ok()) throw Failure(eval_error_message(st, "contacts"));
    const MeasureResult r = result_of(ws);
    nlohmann::ordered_json out;
    out["mu_T"] = r.mu_T;
    out["singular_values"] = vector_json(r.singular_values);
    out["directions"] = {{"most_accurate", vector_json(r.most_accurate)},
                         {"least_accurate", vector_json(r.least_accurate)}};
    nlohmann::ordered_json q = nlohmann::ordered_json::object();
    for (std::size_t i = 0; i < g.grasp.contacts.size(); ++i)
      q[g.scene.fingers[static_cast<std::size_t>(g.grasp.contacts[i].finger)].name] =
          vector_json(r.joint_angles.row(static_cast<Eigen::Index>(i)).transpose());
    out["joint_angles"] = q;
    out["weights"] = vector_json(g.scene.weights);
    std::cout << out.dump(2) << "\n";
  });
}

const bool registered = add_command("measure", "evaluate mu_T of one grasp", setup_measure);

}  // namespace
}  // namespace regrasp::cli
