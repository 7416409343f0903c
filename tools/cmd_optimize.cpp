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


nlohmann::json pose_json(const Pose& p, int dimension) {
  if (dimension == 2) return {p.position.x(), p.position.y(), p.phi};
  const Quat q(p.R);
  return {{"position", {p.position.x(), p.position.y(), p.position.z()}}, {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

void setup_optimize(CLI::App& sub) {
  auto file = std::make_shared<std::string>();
  sub.add_option("FILE", *file, "grasp file with free contacts (planner/optimizer_io.hpp)")->required();
  sub.callback([file]() {
    const planner::OptimizeFile f = load_or_fail([&] { return planner::read_optimize_file(*file); });
    const planner::OptimizeResult r = planner::optimize_contacts(f.bound());
    if (!r.ok()) throw Failure(*file + ": " + planner::status_name(r.status) + ": " + r.message);
    const Scene& s = f.scene;
    nlohmann::json out;
    nlohmann::json contacts = nlohmann::json::array();
    const std::size_t nfixed = f.request.fixed.size();
    for (std::size_t i = 0; i < r.contacts.size(); ++i) {
      const Contact& c = r.contacts[i];
      nlohmann::json cj;
      cj["finger"] = s.fingers[static_cast<std::size_t>(c.finger)].name;
      cj["point"] = vector_json(c.p_OC.head(s.dimension));
      cj["free"] = i >= nfixed;
      if (i >= nfixed) cj["face"] = r.faces[i - nfixed];
      const Eigen::Index c2 = s.contact_dim();
      cj["force"] = vector_json(r.check.contact_forces.segment(c2 * static_cast<Eigen::Index>(i), c2));
      cj["joint_angles"] = vector_json(r.check.q.row(static_cast<Eigen::Index>(i)).transpose());
      contacts.push_back(cj);
    }
    out["contacts"] = contacts;
    out["pose"] = pose_json(r.pose, s.dimension);
    out["mu_T"] = r.mu_T;
    out["internal_force"] = vector_json(r.check.lambda);
    out["holding_margin"] = r.check.holding_margin;
    out["epsilon"] = r.check.epsilon;
    if (std::isfinite(r.check.clearance)) out["clearance"] = r.check.clearance;
    out["torques"] = vector_json(r.check.tau);
    out["status"] = planner::status_name(r.status);
    out["ipopt_status"] = r.ipopt_status;
    out["evaluations"] = r.evaluations;
    out["sample_evaluations"] = r.samples;
    out["starts"] = r.starts_used;
    std::cout << out.dump(2) << "\n";
  });
}

const bool registered = add_command("optimize", "place free contacts to maximise mu_T (Ipopt)", setup_optimize);

}  // namespace
}  // namespace regrasp::cli
