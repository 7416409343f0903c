// Steps of torques and contact forces at the regrasps (core/plan_continuity.hpp).
#include "core/plan_continuity.hpp"

#include <algorithm>
#include <cmath>

namespace regrasp {
namespace {

// The contact force of `finger` at sample s, zero when it has none.
Eigen::VectorXd force_of(const PlanSample& s, const std::string& finger, int dimension) {
  for (const PlanContactForce& c : s.contact_forces)
    if (c.finger == finger) return c.force;
  return Eigen::VectorXd::Zero(dimension);
}

}  // namespace

std::vector<SwitchStep> switch_steps(const Plan& plan, double relative_floor) {
  std::vector<SwitchStep> out;
  const int ns = static_cast<int>(plan.samples.size());
  const std::vector<std::string> fingers = plan.finger_names();
  for (std::size_t e = 0; e < plan.events.size(); ++e) {
    const PlanEvent& ev = plan.events[e];
    if (!ev.t_contact || !ev.t_release) continue;
    int i = 0;
    while (i < ns && plan.samples[static_cast<std::size_t>(i)].t < ev.t - 1e-9) ++i;
    if (i < 2 || i + 1 >= ns) continue;
    const PlanSample& s0 = plan.samples[static_cast<std::size_t>(i) - 2];
    const PlanSample& s1 = plan.samples[static_cast<std::size_t>(i) - 1];
    const PlanSample& s2 = plan.samples[static_cast<std::size_t>(i)];
    const PlanSample& s3 = plan.samples[static_cast<std::size_t>(i) + 1];
    const auto add = [&](const std::string& what, double before, double step, double after, double scale) {
      SwitchStep st;
      st.event = static_cast<int>(e);
      st.sample = i;
      st.t = s2.t;
      st.what = what;
      st.step = step;
      st.bound = kSwitchStepFactor * std::max(before, after) + relative_floor * (1.0 + scale);
      out.push_back(st);
    };
    // The joints of the fingers that touch the object at one of the four samples: a free
    // finger's torque follows its transit (C2 by construction), whose jerk may make any four
    // samples fail the rule, wherever the switch is.
    const auto in_contact = [&](const std::string& finger) {
      for (const PlanSample* s : {&s0, &s1, &s2, &s3})
        for (const PlanContactForce& c : s->contact_forces)
          if (c.finger == finger) return true;
      return false;
    };
    const Eigen::Index nj = std::min({s0.tau.size(), s1.tau.size(), s2.tau.size(), s3.tau.size()});
    for (Eigen::Index j = 0; j < nj; ++j) {
      if (static_cast<std::size_t>(j) < plan.joint_names.size() &&
          !in_contact(Plan::finger_of_joint(plan.joint_names[static_cast<std::size_t>(j)])))
        continue;
      const double scale = std::max({std::abs(s1.tau[j]), std::abs(s2.tau[j]), std::abs(s0.tau[j]), std::abs(s3.tau[j])});
      const std::string name = static_cast<std::size_t>(j) < plan.joint_names.size()
                                   ? plan.joint_names[static_cast<std::size_t>(j)]
                                   : std::to_string(j);
      add("joint \"" + name + "\" torque", std::abs(s1.tau[j] - s0.tau[j]), std::abs(s2.tau[j] - s1.tau[j]),
          std::abs(s3.tau[j] - s2.tau[j]), scale);
    }
    for (const std::string& f : fingers) {
      const Eigen::VectorXd f0 = force_of(s0, f, plan.dimension), f1 = force_of(s1, f, plan.dimension),
                            f2 = force_of(s2, f, plan.dimension), f3 = force_of(s3, f, plan.dimension);
      const double scale = std::max({f0.norm(), f1.norm(), f2.norm(), f3.norm()});
      if (scale == 0.0) continue;  // a finger that holds at none of the four samples
      add("finger \"" + f + "\" contact force", (f1 - f0).norm(), (f2 - f1).norm(), (f3 - f2).norm(), scale);
    }
  }
  return out;
}

}  // namespace regrasp
