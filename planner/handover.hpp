// Handover windows: a regrasp is an interval of time, not an instant.
//
// At the switch p (p = 1 .. P-1, at time t_p, the time the object reaches the switch angle) the
// regrasping finger touches the object at t_contact = t_p - h_p and the releasing finger leaves
// it at t_release = t_p + h_p. In [t_contact, t_release] the k kept fingers, the releasing and the
// regrasping finger hold the object together (k + 1 contacts). The contact forces blend the two
// k-contact grasps' holding forces,
//   f(t) = (1 - a(t)) f_out(t) + a(t) f_in(t),   a(t) = s((t - t_contact) / (t_release - t_contact)),
// with s the quintic rest-to-rest blend (s(0) = 0, s(1) = 1, s' = s'' = 0 at both ends), f_out the
// outgoing grasp's forces (zero on the regrasping finger) and f_in the incoming grasp's (zero on
// the releasing finger). Both balance the same object wrench, W f_out = W f_in = M_O x'' + g_O,
// so the blend does too; both lie in the friction cones, which are convex, so the blend does too.
// Forces, and so torques, are continuous: the regrasping finger loads from zero, the releasing
// finger unloads to zero. The price is that each k-contact grasp must hold on its own through the
// windows on either side of its phase: the grasp of phase p is checked over
// [t_contact(p), t_release(p+1)] (t_contact(0) = 0, t_release(P) = D).
//
// Half-widths: h_p = min(h / 2, (t_p - t_{p-1}) / 3, (t_{p+1} - t_p) / 3) with h the task's
// planner.handover_time, t_0 = 0 and t_P = D, so windows never overlap and a third of every phase
// is left for the free finger's transit between its release and its next contact.
#pragma once

#include <vector>

namespace regrasp::planner {

struct HandoverWindow {
  double t_switch = 0.0;   // the switch instant (mu_T changes grasp here)
  double t_contact = 0.0;  // the regrasping finger touches the object
  double t_release = 0.0;  // the releasing finger leaves it
};

// The windows of the switches at `switch_times` (ascending, inside (0, duration)), for a window
// length `handover_time` (0: every window is the switch instant).
std::vector<HandoverWindow> handover_windows(const std::vector<double>& switch_times, double duration,
                                             double handover_time);

// Half-widths h_s of switches that may move: switch s (index 0 .. n-1) is taken somewhere in the
// times [lo_times[s], hi_times[s]]; the rule above is applied to the narrowest gaps, so the
// windows are the same for every choice of the switch times and still never overlap.
std::vector<double> handover_half_widths(const std::vector<double>& lo_times, const std::vector<double>& hi_times,
                                         double duration, double handover_time);

// The blend a(t) of a window: 0 up to t_contact, 1 from t_release, the quintic in between.
double handover_blend(const HandoverWindow& w, double t);

}  // namespace regrasp::planner
