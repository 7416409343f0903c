#include "planner/task.hpp"

namespace regrasp {

const char* objective_name(Objective objective) {
  return objective == Objective::MinMu ? "min_mu" : "paper";
}

std::optional<Objective> objective_from_name(const std::string& name) {
  if (name == "paper") return Objective::Paper;
  if (name == "min_mu") return Objective::MinMu;
  return std::nullopt;
}

}  // namespace regrasp
