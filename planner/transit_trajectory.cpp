// The time parameterisation of a transit (planner/transit.hpp): the quintic rest-to-rest blend
// s(u) = 10 u^3 - 15 u^4 + 6 u^5 of the retreat, the approach and each middle segment, the
// quintic Hermite terms that match the middle piece to the retreat's and the approach's velocity
// and acceleration (so q, qd, qdd are continuous), the retreat and approach candidates
// (offset_candidates) and the arrival-in-time test transit_in_time (kTransitJointSpeed over the
// middle piece). Times are those of the rotation profile (planner/schedule.hpp); contact points
// are body-fixed in O (core/MODEL.md, "Units, frames and the object's pose").
#include "planner/transit_internal.hpp"

#include "core/shape.hpp"

#include <algorithm>
#include <cmath>

namespace regrasp::planner {

namespace {

double quintic(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double quintic_d(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double quintic_dd(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }

// Quintic Hermite basis on u in [0, 1] (value, d/du, d2/du2): velocity and acceleration at 0
// (H2, H3) and at 1 (H5, H6); all others vanish with their first two derivatives at both ends.
void hermite(int which, double u, double& h, double& hd, double& hdd) {
  const double u2 = u * u, u3 = u2 * u, u4 = u3 * u, u5 = u4 * u;
  switch (which) {
    case 2: h = u - 6 * u3 + 8 * u4 - 3 * u5; hd = 1 - 18 * u2 + 32 * u3 - 15 * u4; hdd = -36 * u + 96 * u2 - 60 * u3; break;
    case 3: h = 0.5 * u2 - 1.5 * u3 + 1.5 * u4 - 0.5 * u5; hd = u - 4.5 * u2 + 6 * u3 - 2.5 * u4; hdd = 1 - 9 * u + 18 * u2 - 10 * u3; break;
    case 5: h = -4 * u3 + 7 * u4 - 3 * u5; hd = -12 * u2 + 28 * u3 - 15 * u4; hdd = -24 * u + 84 * u2 - 60 * u3; break;
    default: h = 0.5 * u3 - u4 + 0.5 * u5; hd = 1.5 * u2 - 4 * u3 + 2.5 * u4; hdd = 3 * u - 12 * u2 + 10 * u3; break;
  }
}

}  // namespace

namespace transit_internal {

void segment_state(const FingerVec& qa, double ta, const FingerVec& qb, double tb, const FingerVec* v0,
                   const FingerVec* a0, const FingerVec* v1, const FingerVec* a1, double t, JointState& js) {
  const double L = tb - ta;
  const double u = std::clamp((t - ta) / L, 0.0, 1.0);
  const FingerVec dq = qb - qa;
  js.q = qa + dq * quintic(u);
  js.qd = dq * quintic_d(u) / L;
  js.qdd = dq * quintic_dd(u) / (L * L);
  double h, hd, hdd;
  if (v0) {
    hermite(2, u, h, hd, hdd);
    js.q += *v0 * L * h; js.qd += *v0 * hd; js.qdd += *v0 * hdd / L;
    hermite(3, u, h, hd, hdd);
    js.q += *a0 * L * L * h; js.qd += *a0 * L * hd; js.qdd += *a0 * hdd;
  }
  if (v1) {
    hermite(5, u, h, hd, hdd);
    js.q += *v1 * L * h; js.qd += *v1 * hd; js.qdd += *v1 * hdd / L;
    hermite(6, u, h, hd, hdd);
    js.q += *a1 * L * L * h; js.qd += *a1 * L * hd; js.qdd += *a1 * hdd;
  }
}

bool Trajectory::eval(double t, JointState& js) const {
  t = std::clamp(t, t_a, t_b);
  if (from_contact && t <= retreat_end) {
    const double L = retreat_end - t_a;
    const double u = (t - t_a) / L;
    return offset_state(p_release, n_release, d_release * quintic(u), d_release * quintic_d(u) / L,
                        d_release * quintic_dd(u) / (L * L), t, js);
  }
  if (to_contact && t >= approach_start) {
    const double L = t_b - approach_start;
    const double u = (t - approach_start) / L;
    return offset_state(p_regrasp, n_regrasp, d_regrasp * (1.0 - quintic(u)),
                        -d_regrasp * quintic_d(u) / L, -d_regrasp * quintic_dd(u) / (L * L), t, js);
  }
  if (!has_middle) {
    // Following the object at the offset: of the new contact (free at t = 0) or of the
    // released one (free to the end).
    if (to_contact) return offset_state(p_regrasp, n_regrasp, d_regrasp, 0.0, 0.0, t, js);
    return offset_state(p_release, n_release, d_release, 0.0, 0.0, t, js);
  }
  std::size_t i = 0;
  while (i + 2 < wt.size() && t >= wt[i + 1]) ++i;
  segment_state(wq[i], wt[i], wq[i + 1], wt[i + 1], i == 0 ? &v0 : nullptr, i == 0 ? &a0 : nullptr,
                i + 2 == wt.size() ? &v1 : nullptr, i + 2 == wt.size() ? &a1 : nullptr, t, js);
  return true;
}

Vec3 outward_normal(const Scene& scene, const Vec3& p) {
  return -inward_normal_at(scene.object.shape, 2, p);
}

}  // namespace transit_internal

using transit_internal::outward_normal;

std::vector<OffsetCandidate> offset_candidates(const Scene& scene, const RotationProfile& profile, int finger,
                                               const Vec3& p, double t_at) {
  const Vec3 n_out = outward_normal(scene, p);
  // Towards the finger's base, in the object frame at t_at, kept outward of the surface.
  const Pose pose = profile.pose(t_at);
  const Vec3 tip_U = pose.position + pose.R * p;
  Vec3 b = pose.R.transpose() * (scene.fingers[static_cast<std::size_t>(finger)].base_position - tip_U);
  b.z() = 0.0;
  if (b.norm() > 0.0) b.normalize();
  std::vector<Vec3> dirs{n_out};
  for (const double w : {1.0, 3.0}) {
    const Vec3 v = n_out + w * b;
    if (v.norm() > 1e-9 && v.normalized().dot(n_out) > 0.2) dirs.push_back(v.normalized());
  }
  std::vector<OffsetCandidate> out;
  for (const double len : {kTransitOffset, 0.5 * kTransitOffset})
    for (const Vec3& v : dirs) out.push_back({v, len});
  return out;
}

double transit_piece_time(double t_start, double t_end) { return std::min(0.1, (t_end - t_start) / 6.0); }

bool transit_in_time(const Scene& scene, const RotationProfile& profile, int finger, const Vec3& release_point,
                     double t_start, const Vec3& regrasp_point, double t_end) {
  const double span = t_end - t_start;
  if (!(span > 0.0)) return false;
  const double delta = transit_piece_time(t_start, t_end);
  const double budget = kTransitJointSpeed * (span - 2.0 * delta);
  // The configurations at the retreat's end and at the approach's start, for every candidate.
  const auto ends = [&](const Vec3& p, double t_at, double t) {
    std::vector<FingerVec> qs;
    for (const OffsetCandidate& c : offset_candidates(scene, profile, finger, p, t_at)) {
      JointState js;
      if (offset_joint_state(scene, profile, finger, p, c.direction, c.length, 0.0, 0.0, t, js)) qs.push_back(js.q);
    }
    return qs;
  };
  const std::vector<FingerVec> from = ends(release_point, t_start, t_start + delta);
  const std::vector<FingerVec> to = ends(regrasp_point, t_end, t_end - delta);
  const int dofs = scene.fingers[static_cast<std::size_t>(finger)].dofs();
  for (const FingerVec& a : from)
    for (const FingerVec& b : to) {
      double travel = 0.0;
      for (int j = 0; j < dofs; ++j) travel = std::max(travel, std::abs(b[j] - a[j]));
      if (travel <= budget) return true;
    }
  return false;
}

}  // namespace regrasp::planner
