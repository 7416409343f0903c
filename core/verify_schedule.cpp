// The plan-level checks of the verifier (core/verify.hpp): the hand's joints, `time`, `schedule`
// (phases and events against each other and against the task's phases), `event_mu_T` (eq. (19)
// of core/MODEL.md at each event pose), `summary` and `continuity` (core/plan_continuity.hpp).
#include "core/verify_internal.hpp"

#include "core/constants.hpp"
#include "core/plan_continuity.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace regrasp::verifier {
namespace {

// The phases: fingers known and listed once, grasp size, times tiling the samples' span, weights.
void schedule_phases(Context& ctx) {
  const Plan& plan = ctx.plan;
  Recorder& rec = ctx.rec;
  const double t_first = plan.samples.empty() ? 0.0 : plan.samples.front().t;
  const double t_last = plan.samples.empty() ? 0.0 : plan.samples.back().t;
  const std::size_t task_phases = plan.phases.empty() ? 0 : ctx.task_of.back() + 1;
  rec.condition(kSchedule, -1, 0.0, task_phases == ctx.task.phases.size(),
                std::to_string(plan.phases.size()) + " phases cover " + std::to_string(task_phases) +
                    " task phases (the regrasps not marked inserted), the task has " +
                    std::to_string(ctx.task.phases.size()));
  for (std::size_t i = 0; i < plan.phases.size(); ++i) {
    const PlanPhase& ph = plan.phases[i];
    const std::string L = phase_label(i);
    std::set<int> seen;
    for (std::size_t k = 0; k < ph.fingers.size(); ++k) {
      const int finger = ctx.phases[i].finger[k];
      rec.condition(kSchedule, -1, ph.t_start, finger >= 0, L + ".fingers[" + std::to_string(k) + "]: unknown finger \"" +
                                                                ph.fingers[k] + "\"");
      if (finger < 0) continue;
      rec.condition(kSchedule, -1, ph.t_start, seen.insert(finger).second,
                    L + ": finger \"" + ph.fingers[k] + "\" listed twice");
    }
    rec.condition(kSchedule, -1, ph.t_start, static_cast<int>(ph.fingers.size()) == ctx.task.grasp_size,
                  L + ": " + std::to_string(ph.fingers.size()) + " fingers, grasp_size is " +
                      std::to_string(ctx.task.grasp_size));
    rec.condition(kSchedule, -1, ph.t_start, ph.t_start < ph.t_end,
                  L + ": t_start " + num(ph.t_start) + " is not before t_end " + num(ph.t_end));
    if (i == 0)
      rec.value(kSchedule, -1, ph.t_start, std::abs(ph.t_start - t_first), ctx.tol.phase_time,
                L + ".t_start - first sample t");
    else
      rec.value(kSchedule, -1, ph.t_start, std::abs(ph.t_start - plan.phases[i - 1].t_end), ctx.tol.phase_time,
                L + ".t_start - " + phase_label(i - 1) + ".t_end");
    if (i + 1 == plan.phases.size())
      rec.value(kSchedule, -1, ph.t_end, std::abs(ph.t_end - t_last), ctx.tol.phase_time,
                L + ".t_end - last sample t");
    if (const Phase* tp = ctx.task_phase(i)) {
      const bool same = ph.weights.size() == tp->weights.size() &&
                        (ph.weights - tp->weights).cwiseAbs().maxCoeff() <= 0.0;
      rec.condition(kSchedule, -1, ph.t_start, same, L + ".weights differ from the task's phases[" +
                                                         std::to_string(ctx.task_of[i]) + "].weights");
    }
  }
  rec.condition(kSchedule, -1, 0.0, plan.events.size() + 1 == plan.phases.size(),
                std::to_string(plan.events.size()) + " events for " + std::to_string(plan.phases.size()) +
                    " phases (one regrasp per switch)");
}

// Event e between phases e and e + 1: its time and angle, window, fingers and kept contacts.
void schedule_event(Context& ctx, std::size_t e) {
  const Plan& plan = ctx.plan;
  const VerifyTolerances& tol = ctx.tol;
  Recorder& rec = ctx.rec;
  const PlanEvent& ev = plan.events[e];
  const std::string L = "events[" + std::to_string(e) + "]";
  const PlanPhase& before = plan.phases[e];
  const PlanPhase& after = plan.phases[e + 1];
  rec.value(kSchedule, -1, ev.t, std::abs(ev.t - after.t_start), tol.phase_time,
            L + ".t - " + phase_label(e + 1) + ".t_start");
  // The switch angle: within the task's from_deg (a range when movable) of the phase the event
  // starts; an inserted regrasp strictly inside the task phase it lies in (between the events
  // around it, or the motion's ends).
  const double tol_deg = tol.angle * 180.0 / kPi;
  if (ev.inserted.value_or(false)) {
    const double lo = e == 0 ? 0.0 : plan.events[e - 1].phi_deg;
    const double hi = e + 1 < plan.events.size() ? plan.events[e + 1].phi_deg
                                                 : std::abs(ctx.task.motion.rotate) * 180.0 / kPi;
    rec.condition(kSchedule, -1, ev.t, ev.phi_deg > lo + tol_deg && ev.phi_deg < hi - tol_deg,
                  L + ".phi_deg " + num(ev.phi_deg) + " of an inserted regrasp is not strictly inside its task phase (" +
                      num(lo) + ", " + num(hi) + " deg)");
  } else if (const Phase* tp = ctx.task_phase(e + 1)) {
    const double lo = tp->from_lo * 180.0 / kPi, hi = tp->from_hi * 180.0 / kPi;
    const double off = std::max({0.0, lo - ev.phi_deg, ev.phi_deg - hi});
    rec.value(kSchedule, -1, ev.t, off, tol_deg,
              L + ".phi_deg " + num(ev.phi_deg) + " outside the task's switch angle" +
                  (tp->movable() ? " range [" + num(lo) + ", " + num(hi) + "]" : " " + num(lo)) + " (deg) by");
  }
  // The handover window: the regrasping finger touches before the releasing one leaves, inside
  // the two phases it joins.
  if (ev.t_contact && ev.t_release)
    rec.condition(kSchedule, -1, ev.t, *ev.t_contact >= before.t_start - tol.phase_time &&
                                           *ev.t_release <= after.t_end + tol.phase_time,
                  L + ": window [" + num(*ev.t_contact) + ", " + num(*ev.t_release) + "] s reaches beyond " +
                      phase_label(e) + " and " + phase_label(e + 1));
  const auto has = [](const PlanPhase& p, const std::string& f) {
    return std::find(p.fingers.begin(), p.fingers.end(), f) != p.fingers.end();
  };
  rec.condition(kSchedule, -1, ev.t, has(before, ev.release) && !has(after, ev.release),
                L + ".release \"" + ev.release + "\" must hold in " + phase_label(e) + " and not in " +
                    phase_label(e + 1));
  rec.condition(kSchedule, -1, ev.t, !has(before, ev.regrasp) && has(after, ev.regrasp),
                L + ".regrasp \"" + ev.regrasp + "\" must be free in " + phase_label(e) + " and hold in " +
                    phase_label(e + 1));
  // The fingers that keep holding keep their body-fixed contacts (no slip, no rolling).
  for (std::size_t k = 0; k < after.fingers.size() && k < after.contacts.size(); ++k) {
    const std::string& f = after.fingers[k];
    if (f == ev.regrasp) {
      const bool same = ev.contact.size() == after.contacts[k].size() &&
                        (ev.contact - after.contacts[k]).norm() <= tol.position;
      rec.condition(kSchedule, -1, ev.t, same,
                    L + ".contact differs from " + phase_label(e + 1) + ".contacts[" + std::to_string(k) + "]");
      continue;
    }
    const auto it = std::find(before.fingers.begin(), before.fingers.end(), f);
    if (it == before.fingers.end()) {
      rec.condition(kSchedule, -1, ev.t, false, L + ": finger \"" + f + "\" joins " + phase_label(e + 1) +
                                                    " without being the event's regrasp");
      continue;
    }
    const auto kb = static_cast<std::size_t>(it - before.fingers.begin());
    const bool same = kb < before.contacts.size() && (before.contacts[kb] - after.contacts[k]).norm() <= tol.position;
    rec.condition(kSchedule, -1, ev.t, same, L + ": finger \"" + f + "\" changes its contact point across the switch");
  }
  // Bracket: the event angle lies between the sample angles either side of its time.
  const double phi = ctx.rot_sign * ev.phi_deg * kPi / 180.0;
  const std::vector<double>& angle = ctx.sample_angle;
  for (std::size_t s = 0; s + 1 < plan.samples.size(); ++s) {
    if (!(plan.samples[s].t <= ev.t && ev.t <= plan.samples[s + 1].t)) continue;
    const double lo = std::min(angle[s], angle[s + 1]) - tol.angle;
    const double hi = std::max(angle[s], angle[s + 1]) + tol.angle;
    rec.condition(kSchedule, static_cast<int>(s), ev.t, lo <= phi && phi <= hi,
                  L + ".phi_deg " + num(ev.phi_deg) + " is not between the sample angles around its time (" +
                      num(angle[s] * 180.0 / kPi) + ", " + num(angle[s + 1] * 180.0 / kPi) + " deg)");
    break;
  }
}

}  // namespace

bool check_hand(Context& ctx) {
  const Plan& plan = ctx.plan;
  const Scene& scene = ctx.scene;
  const int nf = ctx.nf;
  const std::vector<int>& offset = ctx.offset;
  const bool joints_match = static_cast<int>(plan.joint_names.size()) == offset[nf];
  ctx.rec.condition(kSchedule, -1, 0.0, joints_match,
                    "joint_names has " + std::to_string(plan.joint_names.size()) + " entries, the task's hand " +
                        std::to_string(offset[nf]) + " joints");
  if (!joints_match) return false;
  for (int i = 0; i < nf; ++i)
    for (int j = 0; j < scene.fingers[i].dofs(); ++j) {
      const std::string expect = scene.fingers[i].name + "/q" + std::to_string(j + 1);
      const std::string& got = plan.joint_names[offset[i] + j];
      ctx.rec.condition(kSchedule, -1, 0.0, got == expect, "joint_names[" + std::to_string(offset[i] + j) + "] is \"" +
                                                              got + "\", expected \"" + expect + "\"");
    }
  return true;
}

void check_time(Context& ctx) {
  const Plan& plan = ctx.plan;
  for (std::size_t si = 0; si < plan.samples.size(); ++si) {
    const int S = static_cast<int>(si);
    const double t = plan.samples[si].t;
    if (si == 0) {
      ctx.rec.condition(kTime, S, t, t >= 0.0, "first sample at t = " + num(t) + " < 0");
    } else {
      const double dt = t - plan.samples[si - 1].t;
      ctx.rec.condition(kTime, S, t, dt > ctx.tol.time,
                        "t = " + num(t) + " does not increase after samples[" + std::to_string(si - 1) + "].t = " +
                            num(plan.samples[si - 1].t));
    }
  }
}

void check_schedule(Context& ctx) {
  schedule_phases(ctx);
  for (std::size_t e = 0; e < ctx.plan.events.size() && e + 1 < ctx.plan.phases.size(); ++e) schedule_event(ctx, e);
}

// mu_T_before / after recomputed at the event pose (the task's start rotated by phi_deg) under the
// mapped task phases' weights.
void check_event_mu_T(Context& ctx) {
  const Plan& plan = ctx.plan;
  for (std::size_t e = 0; e < plan.events.size() && e + 1 < plan.phases.size(); ++e) {
    const PlanEvent& ev = plan.events[e];
    const std::string L = "events[" + std::to_string(e) + "]";
    if (!(ctx.phases[e].ok && ctx.phases[e + 1].ok && ctx.task_phase(e) && ctx.task_phase(e + 1))) continue;
    const double phi = ctx.rot_sign * ev.phi_deg * kPi / 180.0;
    const Pose pose = motion_pose(ctx.task, phi);
    // The grasp of phase i (before: e, after: e + 1) against the listed value.
    const auto compare = [&](std::size_t i, double listed, const char* field, const char* side) {
      double mu = 0.0;
      std::string why;
      if (ctx.recompute_mu(pose, ctx.phases[i].contacts, ctx.task_phase(i)->weights, mu, why))
        ctx.rec.value(kEventMuT, -1, ev.t, mu_residual(listed, mu), ctx.tol.mu_T,
                      L + "." + field + " " + num(listed) + " vs recomputed " + num(mu) + ": relative error");
      else
        ctx.rec.condition(kEventMuT, -1, ev.t, false,
                          L + ": grasp " + side + " the switch cannot be evaluated: " + why);
    };
    compare(e, ev.mu_T_before, "mu_T_before", "before");
    compare(e + 1, ev.mu_T_after, "mu_T_after", "after");
  }
}

void check_summary(Context& ctx) {
  const Plan& plan = ctx.plan;
  if (plan.samples.empty()) return;
  double mu_min = 0.0, mu_sum = 0.0;
  for (std::size_t si = 0; si < plan.samples.size(); ++si) {
    const double mu = plan.samples[si].mu_T;
    mu_min = si == 0 ? mu : std::min(mu_min, mu);
    mu_sum += mu;
  }
  const double mean = mu_sum / static_cast<double>(plan.samples.size());
  ctx.rec.value(kSummary, -1, 0.0, mu_residual(plan.summary.min_mu_T, mu_min), ctx.tol.mu_T,
                "summary.min_mu_T " + num(plan.summary.min_mu_T) + " vs the samples' " + num(mu_min) + ": relative error");
  ctx.rec.value(kSummary, -1, 0.0, mu_residual(plan.summary.mean_mu_T, mean), ctx.tol.mu_T,
                "summary.mean_mu_T " + num(plan.summary.mean_mu_T) + " vs the samples' " + num(mean) + ": relative error");
}

// Continuity at the windowed regrasps: value = step / bound.
void check_continuity(Context& ctx) {
  for (const SwitchStep& st : switch_steps(ctx.plan, ctx.tol.dynamics))
    ctx.rec.value(kContinuity, st.sample, st.t, st.bound > 0.0 ? st.step / st.bound : 0.0, 1.0,
                  "events[" + std::to_string(st.event) + "]: " + st.what + " step " + num(st.step) +
                      " at the switch vs bound " + num(st.bound) + " from the neighbouring steps; ratio");
}

}  // namespace regrasp::verifier
