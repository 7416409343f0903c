// Placeholder translation unit until the planner modules land.
namespace regrasp::planner_detail {
int planner_version() { return 1; }
}  // namespace regrasp::planner_detail
