// Handover windows (planner/handover.hpp).
#include "planner/handover.hpp"

#include <algorithm>

namespace regrasp::planner {

std::vector<double> handover_half_widths(const std::vector<double>& lo_times, const std::vector<double>& hi_times,
                                         double duration, double handover_time) {
  std::vector<double> out;
  const std::size_t n = lo_times.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double before = lo_times[i] - (i == 0 ? 0.0 : hi_times[i - 1]);
    const double after = (i + 1 < n ? lo_times[i + 1] : duration) - hi_times[i];
    out.push_back(std::max(0.0, std::min({0.5 * handover_time, before / 3.0, after / 3.0})));
  }
  return out;
}

std::vector<HandoverWindow> handover_windows(const std::vector<double>& switch_times, double duration,
                                             double handover_time) {
  const std::vector<double> h = handover_half_widths(switch_times, switch_times, duration, handover_time);
  std::vector<HandoverWindow> out;
  for (std::size_t i = 0; i < switch_times.size(); ++i)
    out.push_back(HandoverWindow{switch_times[i], switch_times[i] - h[i], switch_times[i] + h[i]});
  return out;
}

double handover_blend(const HandoverWindow& w, double t) {
  if (t <= w.t_contact) return 0.0;
  if (t >= w.t_release) return 1.0;
  const double u = (t - w.t_contact) / (w.t_release - w.t_contact);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

}  // namespace regrasp::planner
