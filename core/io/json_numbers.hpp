// A vector as a JSON array of numbers, for the writers (plan, measure, optimize and physics
// reports); J is nlohmann::json or nlohmann::ordered_json.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace regrasp::io {

template <typename J = nlohmann::json>
J numbers_json(const Eigen::Ref<const Eigen::VectorXd>& v) {
  J a = J::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v[i]);
  return a;
}

}  // namespace regrasp::io
