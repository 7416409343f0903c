// The time parameterisation of a transit (planner/transit.hpp): the quintic rest-to-rest blend
// s(u) = 10 u^3 - 15 u^4 + 6 u^5 of the retreat, the approach and each middle segment, the
// quintic Hermite terms that match the middle piece to the retreat's and the approach's velocity
// and acceleration (so q, qd, qdd are continuous), the retreat and approach candidates
// (offset_candidates) and the arrival-in-time test transit_in_time (kTransitJointSpeed over the
// middle piece). Times are those of the rotation profile (planner/schedule.hpp); contact points
// are body-fixed in O (core/MODEL.md, "Units, frames and the object's pose").
#include "planner/transit_internal.hpp"

#include "core/constants.hpp"
#include "core/shape.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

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
  if (!wv.empty()) {
    segment_state(wq[i], wt[i], wq[i + 1], wt[i + 1], &wv[i], &wa[i], &wv[i + 1], &wa[i + 1], t, js);
    return true;
  }
  segment_state(wq[i], wt[i], wq[i + 1], wt[i + 1], i == 0 ? &v0 : nullptr, i == 0 ? &a0 : nullptr,
                i + 2 == wt.size() ? &v1 : nullptr, i + 2 == wt.size() ? &a1 : nullptr, t, js);
  return true;
}

std::vector<double> recheck_times(double t_start, double span) {
  const int n = std::max(2, static_cast<int>(std::ceil(span / kTransitCheckStep)));
  std::vector<double> out;
  out.reserve(static_cast<std::size_t>(n) + 1);
  for (int i = 0; i <= n; ++i) out.push_back(t_start + span * static_cast<double>(i) / n);
  return out;
}

void joint_box(const Finger& f, FingerVec& lo, FingerVec& hi) {
  lo.setZero();
  hi.setZero();
  for (int j = 0; j < f.dofs(); ++j) {
    const bool lim = !f.joint_limits.empty();
    lo[j] = lim ? f.joint_limits[static_cast<std::size_t>(j)].lo : -1.5 * kPi;
    hi[j] = lim ? f.joint_limits[static_cast<std::size_t>(j)].hi : 1.5 * kPi;
  }
}

// The slopes solve h_i m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_{i-1} m_{i+1} = 3 (h_i d_{i-1} +
// h_{i-1} d_i), h_i the segments' durations and d_i their mean slopes (Thomas' algorithm); the
// acceleration at node i is (6 d_i - 4 m_i - 2 m_{i+1}) / h_i.
bool spline_nodes(Trajectory& traj, double scale) {
  if (traj.wq.size() < 3 || traj.wt.size() != traj.wq.size()) return false;
  const std::size_t n = traj.wq.size() - 1;
  std::vector<double> h(n);
  std::vector<FingerVec> d(n);
  for (std::size_t i = 0; i < n; ++i) {
    h[i] = traj.wt[i + 1] - traj.wt[i];
    if (!(h[i] > 0.0)) return false;
    d[i] = (traj.wq[i + 1] - traj.wq[i]) / h[i];
  }
  std::vector<FingerVec> m(n + 1, FingerVec::Zero()), rhs(n + 1, FingerVec::Zero());
  std::vector<double> diag(n + 1, 1.0), upper(n + 1, 0.0);
  m[0] = traj.v0;
  m[n] = traj.v1;
  for (std::size_t i = 1; i < n; ++i) {
    diag[i] = 2.0 * (h[i - 1] + h[i]);
    upper[i] = h[i - 1];
    rhs[i] = 3.0 * (h[i] * d[i - 1] + h[i - 1] * d[i]);
    if (i == 1) {
      rhs[i] -= h[i] * m[0];
    } else {
      const double w = h[i] / diag[i - 1];
      diag[i] -= w * upper[i - 1];
      rhs[i] -= w * rhs[i - 1];
    }
    if (i + 1 == n) rhs[i] -= upper[i] * m[n];
  }
  for (std::size_t i = n - 1; i >= 1; --i) {
    FingerVec r = rhs[i];
    if (i + 1 < n) r -= upper[i] * m[i + 1];
    m[i] = r / diag[i];
  }
  traj.wv.assign(n + 1, FingerVec::Zero());
  traj.wa.assign(n + 1, FingerVec::Zero());
  traj.wv[0] = traj.v0;
  traj.wa[0] = traj.a0;
  traj.wv[n] = traj.v1;
  traj.wa[n] = traj.a1;
  for (std::size_t i = 1; i < n; ++i) {
    traj.wv[i] = scale * m[i];
    traj.wa[i] = scale * (6.0 * d[i] - 4.0 * m[i] - 2.0 * m[i + 1]) / h[i];
  }
  return true;
}

namespace {

constexpr double kPeakSpeed = 1.875 * kTransitJointSpeed;  // the rest-to-rest quintic's peak

// The times of `grid` (sorted) within [a, b], appended to out.
void grid_times_within(const std::vector<double>& grid, double a, double b, std::vector<double>& out) {
  for (auto it = std::lower_bound(grid.begin(), grid.end(), a); it != grid.end() && *it <= b; ++it) out.push_back(*it);
}

// The largest joint acceleration of the middle piece on its check times, or infinity when a
// sample collides, leaves the joint box or exceeds the speed bound.
double checked_peak(const Environment& env, const FingerVec& lo, const FingerVec& hi, int dofs,
                    const std::vector<double>& times, const Trajectory& traj) {
  double peak = 0.0;
  JointState js;
  for (const double t : times) {
    if (!traj.eval(t, js)) return std::numeric_limits<double>::infinity();
    for (int j = 0; j < dofs; ++j) {
      if (js.q[j] < lo[j] || js.q[j] > hi[j] || std::abs(js.qd[j]) > kPeakSpeed)
        return std::numeric_limits<double>::infinity();
      peak = std::max(peak, std::abs(js.qdd[j]));
    }
    if (env.clearance_at(js.q, t) <= env.min_clearance) return std::numeric_limits<double>::infinity();
  }
  return peak;
}

// The spline's largest joint acceleration at its waypoint times (16 samples per segment, no
// collision checks), infinity when a joint speed exceeds kPeakSpeed.
double spline_peak(Trajectory& traj, int dofs) {
  if (!spline_nodes(traj, 1.0)) return std::numeric_limits<double>::infinity();
  double peak = 0.0;
  JointState js;
  for (std::size_t i = 0; i + 1 < traj.wt.size(); ++i)
    for (int k = 0; k <= 16; ++k) {
      const double t = traj.wt[i] + (traj.wt[i + 1] - traj.wt[i]) * k / 16.0;
      (void)traj.eval(t, js);
      for (int j = 0; j < dofs; ++j) {
        if (std::abs(js.qd[j]) > kPeakSpeed) return std::numeric_limits<double>::infinity();
        peak = std::max(peak, std::abs(js.qdd[j]));
      }
    }
  return peak;
}

// Interior waypoint times that lower spline_peak: coordinate descent, a golden-section search
// of each time between its neighbours (kept 5 % of their gap away from each), three sweeps.
std::vector<double> spline_times(Trajectory traj, int dofs) {
  constexpr double kGolden = 0.6180339887498949;
  for (int sweep = 0; sweep < 3; ++sweep)
    for (std::size_t i = 1; i + 1 < traj.wt.size(); ++i) {
      const double gap = traj.wt[i + 1] - traj.wt[i - 1];
      double a = traj.wt[i - 1] + 0.05 * gap, b = traj.wt[i + 1] - 0.05 * gap;
      const auto f = [&](double t) {
        traj.wt[i] = t;
        return spline_peak(traj, dofs);
      };
      const double t_now = traj.wt[i];
      const double f_now = f(t_now);
      double x1 = b - kGolden * (b - a), x2 = a + kGolden * (b - a);
      double f1 = f(x1), f2 = f(x2);
      for (int it = 0; it < 24; ++it) {
        if (f1 <= f2) {
          b = x2;
          x2 = x1;
          f2 = f1;
          x1 = b - kGolden * (b - a);
          f1 = f(x1);
        } else {
          a = x1;
          x1 = x2;
          f1 = f2;
          x2 = a + kGolden * (b - a);
          f2 = f(x2);
        }
      }
      const double t_best = f1 <= f2 ? x1 : x2;
      traj.wt[i] = std::min(f1, f2) < f_now ? t_best : t_now;
    }
  return traj.wt;
}

}  // namespace

bool smooth_middle(const Environment& env, const FingerVec& lo, const FingerVec& hi, int dofs,
                   const std::vector<double>& checks, Trajectory& traj) {
  if (traj.wq.size() < 3 || traj.wt.size() != traj.wq.size()) return false;
  // The times to check: every kTransitCheckStep of each segment and the given ones inside.
  const auto check_times = [&](const std::vector<double>& wt) {
    std::vector<double> times;
    for (std::size_t i = 0; i + 1 < wt.size(); ++i) {
      const double ta = wt[i], tb = wt[i + 1];
      const int m = std::max(1, static_cast<int>(std::ceil((tb - ta) / kTransitCheckStep)));
      for (int k = i == 0 ? 0 : 1; k <= m; ++k) times.push_back(ta + (tb - ta) * k / m);
    }
    grid_times_within(checks, wt.front(), wt.back(), times);
    std::sort(times.begin(), times.end());
    return times;
  };
  traj.wv.clear();
  traj.wa.clear();
  const double rest_peak = checked_peak(env, lo, hi, dofs, check_times(traj.wt), traj);
  // Candidates in the order tried: the spline at re-optimised waypoint times, then at times
  // three quarters, half and a quarter of the way there from the search's, then at the
  // search's times, then at half its velocities and accelerations.
  const std::vector<double> searched = traj.wt;
  const std::vector<double> optimised = spline_times(traj, dofs);
  for (const double step : {1.0, 0.75, 0.5, 0.25, 0.0, -1.0}) {
    Trajectory trial = traj;
    for (std::size_t i = 0; i < trial.wt.size(); ++i)
      trial.wt[i] = searched[i] + std::max(step, 0.0) * (optimised[i] - searched[i]);
    if (step > 0.0 && trial.wt == searched) continue;  // the same as step 0
    if (!spline_nodes(trial, step < 0.0 ? 0.5 : 1.0)) continue;
    if (checked_peak(env, lo, hi, dofs, check_times(trial.wt), trial) < rest_peak) {
      traj.wt = std::move(trial.wt);
      traj.wv = std::move(trial.wv);
      traj.wa = std::move(trial.wa);
      return true;
    }
  }
  return false;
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

double transit_piece_time(double t_start, double t_end, double min_piece) {
  return std::max(min_piece, std::min(0.1, (t_end - t_start) / 6.0));
}

bool transit_fits(double t_start, double t_end, double min_piece) {
  const double span = t_end - t_start;
  return span > 0.0 && span - 2.0 * transit_piece_time(t_start, t_end, min_piece) >= min_piece;
}

bool transit_in_time(const Scene& scene, const RotationProfile& profile, int finger, const Vec3& release_point,
                     double t_start, const Vec3& regrasp_point, double t_end, double min_piece) {
  const double span = t_end - t_start;
  if (!transit_fits(t_start, t_end, min_piece)) return false;
  const double delta = transit_piece_time(t_start, t_end, min_piece);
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
      // Up to whole turns (core/kinematics.hpp): the transit's search takes its ends at the turns
      // that keep it short (planner/transit.cpp).
      for (int j = 0; j < dofs; ++j) travel = std::max(travel, std::abs(nearest_turn(b[j], a[j]) - a[j]));
      if (travel <= budget) return true;
    }
  return false;
}

}  // namespace regrasp::planner
