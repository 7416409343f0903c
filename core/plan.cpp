#include "core/plan.hpp"

#include <algorithm>

namespace regrasp {

std::vector<std::string> Plan::finger_names() const {
  std::vector<std::string> names;
  for (const auto& j : joint_names) {
    const auto slash = j.rfind('/');
    const std::string finger = slash == std::string::npos ? j : j.substr(0, slash);
    if (std::find(names.begin(), names.end(), finger) == names.end()) names.push_back(finger);
  }
  return names;
}

std::vector<std::string> plan_joint_names(const std::vector<std::string>& fingers,
                                          const std::vector<int>& dofs) {
  std::vector<std::string> names;
  for (std::size_t i = 0; i < fingers.size() && i < dofs.size(); ++i)
    for (int k = 1; k <= dofs[i]; ++k) names.push_back(fingers[i] + "/q" + std::to_string(k));
  return names;
}

}  // namespace regrasp
