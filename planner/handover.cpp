// Handover windows (planner/handover.hpp).
#include "planner/handover.hpp"

#include <algorithm>

namespace regrasp::planner {

std::vector<HandoverWindow> handover_windows(const std::vector<double>& switch_times, double duration,
                                             double handover_time) {
  std::vector<HandoverWindow> out;
  const std::size_t n = switch_times.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double t = switch_times[i];
    const double before = t - (i == 0 ? 0.0 : switch_times[i - 1]);
    const double after = (i + 1 < n ? switch_times[i + 1] : duration) - t;
    const double h = std::max(0.0, std::min({0.5 * handover_time, before / 3.0, after / 3.0}));
    out.push_back(HandoverWindow{t, t - h, t + h});
  }
  return out;
}

double handover_blend(const HandoverWindow& w, double t) {
  if (t <= w.t_contact) return 0.0;
  if (t >= w.t_release) return 1.0;
  const double u = (t - w.t_contact) / (w.t_release - w.t_contact);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

}  // namespace regrasp::planner
