#include "core/io/measure_io.hpp"

#include "core/io/json_numbers.hpp"

namespace regrasp::io {
namespace {

nlohmann::ordered_json numbers(const Eigen::Ref<const Eigen::VectorXd>& v) { return numbers_json<nlohmann::ordered_json>(v); }

nlohmann::ordered_json directions(const MeasureResult& r) {
  return {{"most_accurate", numbers(r.most_accurate)}, {"least_accurate", numbers(r.least_accurate)}};
}

}  // namespace

nlohmann::ordered_json measure_to_json(const Scene& scene, const Grasp& grasp, const MeasureReport& report) {
  const MeasureResult& r = report.raw;
  nlohmann::ordered_json out;
  out["mu_T"] = r.mu_T;
  out["singular_values"] = numbers(r.singular_values);
  out["directions"] = directions(r);
  nlohmann::ordered_json q = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < grasp.contacts.size(); ++i)
    q[scene.fingers[static_cast<std::size_t>(grasp.contacts[i].finger)].name] =
        numbers(r.joint_angles.row(static_cast<Eigen::Index>(i)).transpose());
  out["joint_angles"] = q;
  out["weights"] = numbers(scene.weights);
  if (const auto& t = report.time_normalised) {
    out["time_normalised"] = {{"mu_T", t->mu_T}, {"tau", t->tau}, {"singular_values", numbers(t->singular_values)},
                              {"directions", directions(*t)}};
  } else {
    out["time_normalised"] = nullptr;
  }
  return out;
}

std::string eval_error_message(const EvalStatus& st, const std::string& contacts_path) {
  if (st.contact >= 0) return contacts_path + "[" + std::to_string(st.contact) + "]: " + st.message();
  return contacts_path + ": " + st.message();
}

}  // namespace regrasp::io
