#include "core/plan.hpp"

#include <algorithm>

namespace regrasp {

std::string Plan::finger_of_joint(const std::string& joint) {
  const auto slash = joint.rfind('/');
  return slash == std::string::npos ? joint : joint.substr(0, slash);
}

std::vector<std::string> Plan::finger_names() const {
  std::vector<std::string> names;
  for (const auto& j : joint_names) {
    const std::string finger = finger_of_joint(j);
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

int phase_at(const std::vector<PlanPhase>& phases, double t, double tol, bool clamp) {
  const int n = static_cast<int>(phases.size());
  if (n == 0) return clamp ? 0 : -1;
  if (t < phases.front().t_start - tol) return clamp ? 0 : -1;
  if (t > phases.back().t_end + tol) return clamp ? n - 1 : -1;
  int p = n - 1;
  while (p > 0 && t < phases[static_cast<std::size_t>(p)].t_start - tol) --p;
  // A time in a gap between two phases (a malformed plan's) is covered by neither.
  if (!clamp && p + 1 < n && t >= phases[static_cast<std::size_t>(p)].t_end - tol) return -1;
  return p;
}

}  // namespace regrasp
