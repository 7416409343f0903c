// The verifier's per-contact checks (core/verify.hpp): `contact_set` (the forces name the holding
// fingers), `fingertip` (FK(q_k) = p_O + R p_OC_k), `ik_branch` (q_k = IK(p_O + R p_OC_k),
// core/kinematics.hpp), `boundary`, `normal` (the inward surface normal, core/shape.hpp) and
// `friction_cone` (the cone margin of core/contact.hpp about that normal, f_min = 0).
#include "core/verify_internal.hpp"

#include "core/contact.hpp"

#include <algorithm>

namespace regrasp::verifier {

void check_contact_set(Context& ctx) {
  const Plan& plan = ctx.plan;
  Recorder& rec = ctx.rec;
  for (std::size_t si = 0; si < plan.samples.size(); ++si) {
    const PlanSample& s = plan.samples[si];
    const SampleState& st = ctx.samples[si];
    const int S = static_cast<int>(si);
    const double t = s.t;
    const int p = st.phase;
    rec.condition(kContactSet, S, t, p >= 0, "t = " + num(t) + " lies in no phase");
    if (!st.usable) continue;
    // Which finger holds, with which force.
    std::vector<bool> named(static_cast<std::size_t>(ctx.nf), false);
    for (const auto& cf : s.contact_forces) {
      const auto it = ctx.finger_of.find(cf.finger);
      if (it == ctx.finger_of.end()) {
        rec.condition(kContactSet, S, t, false, "contact force of unknown finger \"" + cf.finger + "\"");
        continue;
      }
      rec.condition(kContactSet, S, t, !named[it->second], "finger \"" + cf.finger + "\" has two contact forces");
      named[it->second] = true;
      const bool holds = std::find(st.holding.begin(), st.holding.end(), cf.finger) != st.holding.end();
      rec.condition(kContactSet, S, t, holds, "finger \"" + cf.finger + "\" has a contact force but does not hold in " +
                                                  phase_label(static_cast<std::size_t>(p)) + " at t = " + num(t));
    }
    for (std::size_t k = 0; k < st.contacts.size(); ++k) {
      const Contact& c = st.contacts[k];
      const bool listed = st.force_of[c.finger] != nullptr;
      rec.condition(kContactSet, S, t, listed, "finger \"" + ctx.scene.fingers[c.finger].name + "\" holds in " +
                                                   st.held_in[k] + " but has no contact force");
    }
    if (s.transit)
      for (const auto& name : *s.transit) {
        const bool free = std::find(st.holding.begin(), st.holding.end(), name) == st.holding.end();
        rec.condition(kContactSet, S, t, free, "finger \"" + name + "\" is in transit and in contact");
      }
  }
}

void check_fingertip(Context& ctx) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (std::size_t k = 0; k < st.contacts.size(); ++k) {
      const Contact& c = st.contacts[k];
      const Vec3 target = st.pose.position + st.a[k];
      ctx.rec.value(kFingertip, S, t, (st.fk[c.finger].tip - target).norm(), ctx.tol.position,
                    "finger \"" + ctx.scene.fingers[c.finger].name + "\": |FK(q) - contact point|");
    }
  });
}

void check_ik_branch(Context& ctx) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (std::size_t k = 0; k < st.contacts.size(); ++k) {
      const Contact& c = st.contacts[k];
      const Finger& f = ctx.scene.fingers[c.finger];
      const Vec3 target = st.pose.position + st.a[k];
      FingerVec q_ik = st.q[c.finger];
      if (inverse_kinematics(f, ctx.dim, target, q_ik, /*warm=*/false) == IkStatus::Ok) {
        // Up to whole turns: a plan keeps its joints continuous in time (core/kinematics.hpp).
        for (int j = 0; j < f.dofs(); ++j) q_ik[j] = nearest_turn(q_ik[j], st.q[c.finger][j]);
        ctx.rec.value(kIkBranch, S, t, max_abs(q_ik - st.q[c.finger], f.dofs()), ctx.tol.joint,
                      "finger \"" + f.name + "\": |q - IK(contact point)| (up to whole turns)");
      } else {
        ctx.rec.condition(kIkBranch, S, t, false, "finger \"" + f.name + "\": contact point unreachable by IK");
      }
    }
  });
}

// The phases' contact points, the events' contact points, and the fingertips in O (their
// distances computed by resolve()).
void check_boundary(Context& ctx) {
  const Plan& plan = ctx.plan;
  const double tol = ctx.tol.boundary;
  for (std::size_t i = 0; i < plan.phases.size(); ++i) {
    const PlanPhase& ph = plan.phases[i];
    for (std::size_t k = 0; k < ph.fingers.size(); ++k)
      if (ctx.phases[i].finger[k] >= 0)
        ctx.rec.value(kBoundary, -1, ph.t_start, ctx.shape.distance(point3(ph.contacts[k])), tol,
                      phase_label(i) + ".contacts[" + std::to_string(k) + "] distance to the boundary");
  }
  for (std::size_t e = 0; e < plan.events.size() && e + 1 < plan.phases.size(); ++e) {
    const PlanEvent& ev = plan.events[e];
    if (ev.contact.size() == ctx.dim)
      ctx.rec.value(kBoundary, -1, ev.t, ctx.shape.distance(point3(ev.contact)), tol,
                    "events[" + std::to_string(e) + "].contact distance to the boundary");
  }
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (std::size_t k = 0; k < st.contacts.size(); ++k)
      ctx.rec.value(kBoundary, S, t, st.tip_distance[k], tol,
                    "finger \"" + ctx.scene.fingers[st.contacts[k].finger].name + "\": fingertip distance to the boundary");
  });
}

void check_normal(Context& ctx) {
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (std::size_t k = 0; k < st.contacts.size(); ++k) {
      const PlanContactForce* cf = st.force_of[st.contacts[k].finger];
      if (cf && cf->normal)
        ctx.rec.value(kNormal, S, t, (point3(*cf->normal) - st.normal[k]).norm(), ctx.tol.normal,
                      "finger \"" + ctx.scene.fingers[st.contacts[k].finger].name +
                          "\": |listed normal - surface normal|");
    }
  });
}

void check_friction_cone(Context& ctx) {
  const int dim = ctx.dim;
  const ConeParams cone{ctx.scene.object.friction, 0.0, ConeModel::SecondOrder, kDefaultPyramidSides};
  for_each_resolved(ctx, [&](int S, double t, const SampleState& st) {
    for (std::size_t k = 0; k < st.contacts.size(); ++k) {
      const PlanContactForce* cf = st.force_of[st.contacts[k].finger];
      if (!cf) continue;
      ctx.rec.value(kCone, S, t, cone_margin(cf->force, st.normal[k].head(dim), cone), ctx.tol.cone,
                    "finger \"" + ctx.scene.fingers[st.contacts[k].finger].name + "\": friction cone margin of force [" +
                        num(cf->force[0]) + ", " + num(cf->force[1]) +
                        (dim == 3 ? ", " + num(cf->force[2]) : std::string()) + "]");
    }
  });
}

}  // namespace regrasp::verifier
