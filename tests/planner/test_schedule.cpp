// The time-indexed motion: the rest-to-rest profile, the kinematic closure of contacting fingers
// and the free fingers' transits, each against central differences of its own positions; the
// transit against its requirements (collision-free, joint limits, zero relative velocity at the
// contact).
#include "core/collision.hpp"
#include "core/dynamics.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "planner/plan_task.hpp"
#include "planner/schedule.hpp"
#include "planner/transit.hpp"
#include "planner/transit_internal.hpp"
#include "planner/task_io.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <cmath>
#include <iostream>

namespace regrasp::planner {
namespace {

constexpr double kH = 1e-5;  // s, central-difference step

Task baton() { return io::read_task_file(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json"); }

TEST(Schedule, ProfileDerivativesMatchCentralDifferences) {
  const Task task = baton();
  const RotationProfile p(task.motion);
  EXPECT_NEAR(p.angle(0.0), 0.0, 1e-15);
  EXPECT_NEAR(p.angle(p.duration()), p.rotation(), 1e-12);
  EXPECT_NEAR(p.rate(0.0), 0.0, 1e-12);
  EXPECT_NEAR(p.rate(p.duration()), 0.0, 1e-12);
  EXPECT_NEAR(p.acceleration(0.0), 0.0, 1e-12);
  EXPECT_NEAR(p.acceleration(p.duration()), 0.0, 1e-12);
  for (double t = 0.1; t < p.duration(); t += 0.37) {
    EXPECT_NEAR(p.rate(t), (p.angle(t + kH) - p.angle(t - kH)) / (2 * kH), 1e-8) << t;
    EXPECT_NEAR(p.acceleration(t), (p.rate(t + kH) - p.rate(t - kH)) / (2 * kH), 1e-7) << t;
    const Eigen::Vector3d v = p.velocity(t), a = p.acceleration_vector(t);
    const Pose P = p.pose(t + kH), M = p.pose(t - kH);
    EXPECT_NEAR(v[2], (P.phi - M.phi) / (2 * kH), 1e-8);
    EXPECT_NEAR(a[2], p.acceleration(t), 1e-12);
    EXPECT_NEAR(p.time_at(std::abs(p.angle(t))), t, 1e-12);
  }
}

// q, qd, qdd of a JointState function against central differences of q and qd.
template <class F>
void expect_consistent(F state, double t, double tol_qd, double tol_qdd, const std::string& what) {
  JointState s0, sp, sm;
  ASSERT_TRUE(state(t, s0)) << what;
  ASSERT_TRUE(state(t + kH, sp)) << what;
  ASSERT_TRUE(state(t - kH, sm)) << what;
  const FingerVec qd_fd = (sp.q - sm.q) / (2 * kH);
  const FingerVec qdd_fd = (sp.qd - sm.qd) / (2 * kH);
  EXPECT_LT((s0.qd - qd_fd).cwiseAbs().maxCoeff(), tol_qd) << what << " qd at t = " << t;
  EXPECT_LT((s0.qdd - qdd_fd).cwiseAbs().maxCoeff(), tol_qdd) << what << " qdd at t = " << t;
}

TEST(Schedule, ContactClosureDerivativesMatchCentralDifferences) {
  const Task task = baton();
  const RotationProfile p(task.motion);
  // Contacts on the lower face that the fingers can reach early in the motion.
  int checked = 0;
  for (int f = 0; f < 3; ++f) {
    Contact c;
    c.finger = f;
    c.p_OC = Vec3(-0.4 + 0.4 * f, -0.15, 0.0);
    for (double t = 0.05; t < 0.6; t += 0.11) {
      JointState probe;
      if (!contact_joint_state(task.scene, p, c, t, probe)) continue;
      ++checked;
      expect_consistent([&](double tt, JointState& s) { return contact_joint_state(task.scene, p, c, tt, s); }, t, 1e-6,
                        1e-5, "finger " + std::to_string(f));
      // The fingertip is on the contact point.
      const Pose P = p.pose(t);
      const Vec3 tip = fingertip(task.scene.fingers[static_cast<std::size_t>(f)], probe.q);
      EXPECT_LT((tip - (P.position + contact_offset(task.scene, P, c.p_OC))).norm(), 1e-9);
    }
  }
  EXPECT_GE(checked, 6);
}

TEST(Schedule, OffsetClosureDerivativesMatchCentralDifferences) {
  const Task task = baton();
  const RotationProfile p(task.motion);
  const Vec3 point(0.0, -0.15, 0.0), n_out(0.0, -1.0, 0.0);
  // d(t) = 0.05 sin(t): its derivatives are exact, so the closure's own must match differences.
  auto state = [&](double t, JointState& s) {
    return offset_joint_state(task.scene, p, 1, point, n_out, 0.05 * std::sin(t), 0.05 * std::cos(t), -0.05 * std::sin(t),
                              t, s);
  };
  for (double t = 0.1; t < 1.0; t += 0.2) expect_consistent(state, t, 1e-6, 1e-5, "offset");
}

// The smoothed middle piece's waypoint velocities (spline_nodes, Thomas' algorithm) against a
// dense solve of the clamped cubic spline's equations, per joint, on uneven waypoint times; the
// interior accelerations agree from both sides of each waypoint (the spline's defining
// condition), and the trajectory evaluated just either side of a waypoint has its velocity and
// acceleration.
TEST(TransitSpline, NodesSolveTheClampedSplineAndAreC2) {
  using transit_internal::Trajectory;
  Trajectory traj;
  traj.has_middle = true;
  traj.t_a = 0.2;
  traj.t_b = 1.1;
  traj.retreat_end = traj.t_a;
  traj.approach_start = traj.t_b;
  traj.wt = {0.2, 0.27, 0.5, 0.56, 0.8, 1.1};
  for (std::size_t i = 0; i < traj.wt.size(); ++i)
    traj.wq.push_back(FingerVec(std::sin(3.0 * i), std::cos(2.0 * i) - 0.5 * i, 0.0));
  traj.v0 = FingerVec(2.0, -1.0, 0.0);
  traj.a0 = FingerVec(30.0, 5.0, 0.0);
  traj.v1 = FingerVec(-0.5, 0.7, 0.0);
  traj.a1 = FingerVec(-4.0, 12.0, 0.0);
  ASSERT_TRUE(transit_internal::spline_nodes(traj, 1.0));
  const std::size_t n = traj.wt.size() - 1;
  ASSERT_EQ(traj.wv.size(), n + 1);
  std::vector<double> h(n);
  for (std::size_t i = 0; i < n; ++i) h[i] = traj.wt[i + 1] - traj.wt[i];
  for (int j = 0; j < 2; ++j) {
    const auto d = [&](std::size_t i) { return (traj.wq[i + 1][j] - traj.wq[i][j]) / h[i]; };
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n - 1), static_cast<Eigen::Index>(n - 1));
    Eigen::VectorXd b(static_cast<Eigen::Index>(n - 1));
    for (std::size_t i = 1; i < n; ++i) {
      const auto r = static_cast<Eigen::Index>(i - 1);
      A(r, r) = 2.0 * (h[i - 1] + h[i]);
      b(r) = 3.0 * (h[i] * d(i - 1) + h[i - 1] * d(i));
      if (i > 1) A(r, r - 1) = h[i];
      else b(r) -= h[i] * traj.v0[j];
      if (i + 1 < n) A(r, r + 1) = h[i - 1];
      else b(r) -= h[i - 1] * traj.v1[j];
    }
    const Eigen::VectorXd m = A.fullPivLu().solve(b);
    for (std::size_t i = 1; i < n; ++i) {
      EXPECT_NEAR(traj.wv[i][j], m(static_cast<Eigen::Index>(i - 1)), 1e-10) << "joint " << j << " node " << i;
      const double from_left = (-6.0 * d(i - 1) + 2.0 * traj.wv[i - 1][j] + 4.0 * traj.wv[i][j]) / h[i - 1];
      EXPECT_NEAR(traj.wa[i][j], from_left, 1e-8 * std::max(1.0, std::abs(from_left))) << "joint " << j;
    }
  }
  // 1e-9 s from a waypoint, q, qd and qdd move by about qd, qdd and the jerk times 1e-9 (at most
  // 41 rad/s, 1.3e3 rad/s^2 and 1.5e5 rad/s^3 on this path), inside 1e-7, 1e-5 and 1e-3.
  for (std::size_t i = 0; i <= n; ++i) {
    for (const double side : {-1e-9, 1e-9}) {
      const double t = std::clamp(traj.wt[i] + side, traj.t_a, traj.t_b);
      JointState js;
      ASSERT_TRUE(traj.eval(t, js));
      EXPECT_LT((js.q - traj.wq[i]).cwiseAbs().maxCoeff(), 1e-7) << "node " << i;
      EXPECT_LT((js.qd - traj.wv[i]).cwiseAbs().maxCoeff(), 1e-5) << "node " << i;
      EXPECT_LT((js.qdd - traj.wa[i]).cwiseAbs().maxCoeff(), 1e-3) << "node " << i;
    }
  }
}

// The baton plan's grasps and transits, from the same pipeline as `regrasp plan`.
class BatonPlanFixture : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    (void)seed_ompl(1);
    task_ = new Task(baton());
    const PlanTaskResult r =
        plan_task(*task_, io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json"));
    ASSERT_TRUE(r.ok) << r.error;
    model_ = r.model;  // keeps the scene the transits refer to
    phases_ = r.phases;
    transits_ = r.transits;
    ASSERT_TRUE(transits_.ok) << transits_.error;
    ASSERT_EQ(phases_.size(), task_->phases.size());
  }
  static void TearDownTestSuite() {
    transits_ = TransitPlan();
    model_.reset();
    delete task_;
  }
  static Task* task_;
  static std::vector<GraspPhase> phases_;
  static TransitPlan transits_;
  static std::shared_ptr<SequenceModel> model_;
};
std::shared_ptr<SequenceModel> BatonPlanFixture::model_;
Task* BatonPlanFixture::task_ = nullptr;
std::vector<GraspPhase> BatonPlanFixture::phases_;
TransitPlan BatonPlanFixture::transits_;

// The holding fingers' joint angles alone (contact_joint_angles, the transit planner's
// clearance) are contact_joint_state's to the last bit, with the same verdict, at every 5 ms of
// the motion for every contact of the plan and for points no finger reaches.
TEST_F(BatonPlanFixture, ContactJointAnglesAreTheJointStatesAngles) {
  const Scene& scene = model_->task().scene;
  const RotationProfile profile(task_->motion);
  std::vector<Contact> contacts;
  for (const GraspPhase& g : phases_) contacts.insert(contacts.end(), g.contacts.begin(), g.contacts.end());
  for (int f = 0; f < static_cast<int>(scene.fingers.size()); ++f) {
    Contact far;
    far.finger = f;
    far.p_OC = Vec3(4.0, 0.0, 0.0);  // beyond every finger's reach
    contacts.push_back(far);
  }
  int reached = 0, refused = 0;
  for (const Contact& c : contacts)
    for (double t = 0.0; t <= task_->motion.duration; t += 0.005) {
      JointState js;
      FingerVec q = FingerVec::Constant(7.0);
      const bool full = contact_joint_state(scene, profile, c, t, js);
      const bool alone = contact_joint_angles(scene, profile, c, t, q);
      ASSERT_EQ(full, alone) << "finger " << c.finger << " at t = " << t;
      if (!full) {
        ++refused;
        continue;
      }
      ++reached;
      for (int j = 0; j < 3; ++j) EXPECT_EQ(q[j], js.q[j]) << "finger " << c.finger << " at t = " << t;
    }
  EXPECT_GT(reached, 1000);
  EXPECT_GT(refused, 500);
}

TEST_F(BatonPlanFixture, TransitDerivativesMatchCentralDifferences) {
  ASSERT_FALSE(transits_.motions.empty());
  for (const FreeMotion& m : transits_.motions) {
    const double span = m.t_end - m.t_start;
    for (int i = 1; i < 20; ++i) {
      const double t = m.t_start + span * i / 20.0;
      // Piecewise quintic: a difference straddling a waypoint sees a jump in qddd only, so qd and
      // qdd stay consistent everywhere.
      expect_consistent(
          [&](double tt, JointState& s) {
            s = m.state(tt);
            return s.q.allFinite() && s.qd.allFinite() && s.qdd.allFinite();
          },
          t, 1e-5, 1e-3, task_->scene.fingers[static_cast<std::size_t>(m.finger)].name);
    }
  }
}

TEST_F(BatonPlanFixture, TransitsAreCollisionFreeWithinLimitsAndArriveAtRest) {
  const RotationProfile profile(task_->motion);
  const std::vector<HandoverWindow> windows = phase_windows(*task_, phases_);
  ASSERT_GT(task_->planner.handover_time, 0.0);
  int arrivals = 0, departures = 0, samples = 0;
  for (const FreeMotion& m : transits_.motions) {
    const Finger& f = task_->scene.fingers[static_cast<std::size_t>(m.finger)];
    // Arrival at a regrasp, at the t_contact of the switch into the phase that holds this
    // finger (its handover window): the tip moves with its contact point, i.e. zero relative
    // velocity. Departure from a release at the window's t_release.
    for (std::size_t gi = 1; gi < phases_.size(); ++gi) {
      const GraspPhase& g = phases_[gi];
      for (const Contact& c : phases_[gi - 1].contacts) {
        if (c.finger != m.finger || std::abs(windows[gi - 1].t_release - m.t_start) > 1e-9) continue;
        JointState held;
        ASSERT_TRUE(contact_joint_state(task_->scene, profile, c, m.t_start, held));
        const JointState leave = m.state(m.t_start);
        ++departures;
        EXPECT_LT((leave.q - held.q).cwiseAbs().maxCoeff(), 1e-9) << f.name;
        EXPECT_LT((leave.qd - held.qd).cwiseAbs().maxCoeff(), 1e-7) << f.name;
      }
      if (std::abs(windows[gi - 1].t_contact - m.t_end) > 1e-9) continue;
      EXPECT_LT(windows[gi - 1].t_contact, windows[gi - 1].t_switch) << "a window of zero length";
      for (const Contact& c : g.contacts) {
        if (c.finger != m.finger) continue;
        JointState held;
        ASSERT_TRUE(contact_joint_state(task_->scene, profile, c, m.t_end, held));
        const JointState arrive = m.state(m.t_end);
        ++arrivals;
        EXPECT_LT((arrive.q - held.q).cwiseAbs().maxCoeff(), 1e-9) << f.name;
        EXPECT_LT((arrive.qd - held.qd).cwiseAbs().maxCoeff(), 1e-7) << f.name;
      }
    }
    for (double t = m.t_start; t <= m.t_end; t += 0.005) {
      const JointState s = m.state(t);
      ++samples;
      ASSERT_TRUE(s.q.allFinite()) << f.name << " t = " << t;
      for (std::size_t j = 0; j < f.joint_limits.size(); ++j) {
        EXPECT_GE(s.q[static_cast<Eigen::Index>(j)], f.joint_limits[j].lo - 1e-12);
        EXPECT_LE(s.q[static_cast<Eigen::Index>(j)], f.joint_limits[j].hi + 1e-12);
      }
      // Against the object and the fingers holding it at t (the tip near its contact is excluded
      // by design, within the retreat and approach).
      const Pose pose = profile.pose(t);
      std::size_t ph = 0;
      for (std::size_t k = 1; k < phases_.size(); ++k)
        if (t >= profile.time_at(phases_[k].from)) ph = k;
      std::vector<FingerState> others;
      for (const Contact& c : phases_[ph].contacts) {
        if (c.finger == m.finger) continue;
        JointState js;
        ASSERT_TRUE(contact_joint_state(task_->scene, profile, c, t, js));
        FingerState st;
        st.finger = c.finger;
        st.q = js.q;
        others.push_back(st);
      }
      FingerState me;
      me.finger = m.finger;
      me.q = s.q;
      me.in_contact = t - m.t_start < 0.2 || m.t_end - t < 0.2;
      for (const FingerState& o : others) {
        CollisionOptions pair;
        pair.with_object = false;
        EXPECT_GT(clearance(task_->scene, pose, {o, me}, pair).clearance, 0.0) << f.name << " vs other at t = " << t;
      }
      if (!me.in_contact) EXPECT_GT(clearance(task_->scene, pose, {me}).clearance, 0.0) << f.name << " at t = " << t;
    }
  }
  EXPECT_EQ(arrivals, 3);  // one per regrasp
  EXPECT_EQ(departures, 3);  // one per release
  EXPECT_GT(samples, 300);
}

// Whether `finger` holds in grasp g, and where (into *p, when given).
bool point_of(const GraspPhase& g, int finger, Vec3* p) {
  for (const Contact& c : g.contacts)
    if (c.finger == finger) {
      if (p) *p = c.p_OC;
      return true;
    }
  return false;
}

// The plan's transits from one contact to the next (a finger released at switch p and regrasped
// at switch p + 1), as plan_transit requests at their planned times.
std::vector<TransitRequest> contact_transits(const Task& task, const RotationProfile& profile,
                                             const std::vector<GraspPhase>& phases) {
  const std::vector<HandoverWindow> windows = phase_windows(task, phases);
  std::vector<TransitRequest> out;
  for (std::size_t p = 1; p + 1 < phases.size(); ++p)
    for (const Contact& left : phases[p - 1].contacts) {
      TransitRequest req;
      if (point_of(phases[p], left.finger, nullptr) || !point_of(phases[p + 1], left.finger, &req.regrasp_point))
        continue;
      req.scene = &task.scene;
      req.profile = &profile;
      req.phases = &phases;
      req.finger = left.finger;
      req.from_contact = true;
      req.release_point = left.p_OC;
      req.t_start = windows[p - 1].t_release;
      req.to_contact = true;
      req.t_end = windows[p].t_contact;
      req.handover_time = task.planner.handover_time;
      out.push_back(req);
    }
  return out;
}

// The search's time check (transit_in_time) is a necessary condition of plan_transit: on the
// baton's transits between two contacts, it holds at the planned times, and wherever it says no
// on a shortened interval, plan_transit, given the same ends, finds no transit either. The
// shortened intervals include some where it says no, so the comparison is not empty. The same
// with pieces of at least three samples at 100 Hz (transit_min_piece, as the planner asks).
TEST_F(BatonPlanFixture, TransitTimeCheckIsNecessaryForThePlanner) {
  const Task& task = model_->task();  // the scene the transits were planned in
  const RotationProfile profile(task.motion);
  int compared = 0, refused = 0;
  for (const TransitRequest& planned : contact_transits(task, profile, phases_)) {
    const double t0 = planned.t_start, t1 = planned.t_end;
    EXPECT_TRUE(transit_in_time(task.scene, profile, planned.finger, planned.release_point, t0,
                                planned.regrasp_point, t1))
        << "the planned transit of finger " << planned.finger << " fails the check";
    for (const double piece : {0.0, transit_min_piece(100.0)})
      for (const double frac : {0.6, 0.4, 0.25, 0.15, 0.1, 0.05}) {
        TransitRequest req = planned;
        req.t_end = t0 + frac * (t1 - t0);
        req.min_piece_time = piece;
        const bool in_time = transit_in_time(task.scene, profile, req.finger, req.release_point, t0,
                                             req.regrasp_point, req.t_end, piece);
        const TransitResult r = plan_transit(req);
        ++compared;
        if (!in_time) {
          ++refused;
          EXPECT_FALSE(r.ok) << "finger " << req.finger << " planned a transit in " << frac
                             << " of its interval (pieces of at least " << piece << " s) that the time check refuses";
        }
      }
  }
  EXPECT_GT(compared, 0);
  EXPECT_GT(refused, 0) << "no shortened interval was refused: the comparison says nothing";
  EXPECT_GT(compared - refused, 0);
}

// The grid fallback of a two-joint finger's transit (transit.hpp): with RRTConnect given no
// iterations, every baton transit between two contacts is still found, by the grid, and arrives
// at its new contact at rest relative to it; its joint speeds stay within what the grid's time
// layers allow (at most kTransitJointSpeed on average per segment, a rest-to-rest quintic per
// segment: 1.875 times that at its peak).
TEST_F(BatonPlanFixture, GridFallbackFindsTheTransitsWithoutRrtConnect) {
  const Task& task = model_->task();
  const RotationProfile profile(task.motion);
  int found = 0;
  for (TransitRequest req : contact_transits(task, profile, phases_)) {
    req.max_iterations = 0;
    const TransitResult r = plan_transit(req);
    ASSERT_TRUE(r.ok) << r.error;
    EXPECT_TRUE(r.grid);
    ++found;
    Contact next;
    next.finger = req.finger;
    next.p_OC = req.regrasp_point;
    JointState held;
    ASSERT_TRUE(contact_joint_state(task.scene, profile, next, req.t_end, held));
    const JointState arrive = r.motion.state(req.t_end);
    EXPECT_LT((arrive.q - held.q).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((arrive.qd - held.qd).cwiseAbs().maxCoeff(), 1e-7);
    // Plus the first and last segments' Hermite terms, which carry the end velocities.
    const double delta = transit_piece_time(req.t_start, req.t_end);
    const double ends = std::max(r.motion.state(req.t_start + delta).qd.cwiseAbs().maxCoeff(),
                                 r.motion.state(req.t_end - delta).qd.cwiseAbs().maxCoeff());
    for (double t = req.t_start + delta + 1e-6; t < req.t_end - delta; t += 0.002)
      EXPECT_LE(r.motion.state(t).qd.cwiseAbs().maxCoeff(), 1.875 * kTransitJointSpeed + ends + 1e-6) << t;
  }
  EXPECT_GT(found, 0);
}

// The middle piece passes its waypoints without stopping (smooth_middle): on the baton's transits
// between two contacts, planned again from the same seed with and without it (the same search,
// so the same waypoints), the smoothed transit is clear (plan_transit re-checks it), continuous in
// acceleration (no step over 1e-5 s anywhere, where a rest-to-rest blend has none either: the
// check is of the waypoints' shared velocities and accelerations) and accelerates less at its
// peak than the rest-to-rest one; at least one transit is smoothed.
TEST_F(BatonPlanFixture, SmoothedTransitsKeepAccelerationContinuousAndLower) {
  const Task& task = model_->task();
  const RotationProfile profile(task.motion);
  int smoothed = 0;
  const auto peak = [](const FreeMotion& m) {
    double out = 0.0;
    for (double t = m.t_start; t <= m.t_end; t += 1e-4) out = std::max(out, m.state(t).qdd.cwiseAbs().maxCoeff());
    return out;
  };
  for (TransitRequest req : contact_transits(task, profile, phases_)) {
    (void)seed_ompl(7);
    const TransitResult smooth = plan_transit(req);
    req.smooth = false;
    (void)seed_ompl(7);
    const TransitResult rest = plan_transit(req);
    ASSERT_TRUE(smooth.ok) << smooth.error;
    ASSERT_TRUE(rest.ok) << rest.error;
    EXPECT_FALSE(rest.smoothed);
    EXPECT_EQ(smooth.waypoints, rest.waypoints);
    if (!smooth.smoothed) continue;
    ++smoothed;
    EXPECT_LT(peak(smooth.motion), peak(rest.motion)) << "finger " << req.finger;
    // The largest change of qdd between samples 1e-5 s apart; both are C2, so it is their
    // jerk times 1e-5 (a step at a waypoint would be tens to hundreds of rad/s^2).
    const auto largest_step = [&](const FreeMotion& m) {
      constexpr double h = 1e-5;
      double out = 0.0;
      JointState prev = m.state(req.t_start);
      for (double t = req.t_start + h; t <= req.t_end; t += h) {
        const JointState s = m.state(t);
        out = std::max(out, (s.qdd - prev.qdd).cwiseAbs().maxCoeff());
        prev = s;
      }
      return out;
    };
    EXPECT_LT(largest_step(smooth.motion), 1.0) << "finger " << req.finger << ": an acceleration step";
  }
  EXPECT_GT(smoothed, 0);
}

// A free end of a transit (a finger free from the start, or released for good) may be any
// configuration clear at its time (transit.hpp). With RRTConnect given no iterations, the grid
// searches from all the start candidates to all the goal candidates at once: every such transit
// of the baton plan is still found, starts or ends at rest, clear of the object and the holding
// fingers, and meets its contact end exactly.
TEST_F(BatonPlanFixture, FreeEndsTakeAnyClearConfiguration) {
  const Task& task = model_->task();
  const RotationProfile profile(task.motion);
  const std::vector<HandoverWindow> windows = phase_windows(task, phases_);
  const double D = profile.duration();
  int free_starts = 0, free_ends = 0, grids = 0;
  for (int fi = 0; fi < static_cast<int>(task.scene.fingers.size()); ++fi) {
    TransitRequest req;
    req.scene = &task.scene;
    req.profile = &profile;
    req.phases = &phases_;
    req.finger = fi;
    req.handover_time = task.planner.handover_time;
    req.max_iterations = 0;
    const std::size_t n = phases_.size();
    if (!point_of(phases_[0], fi, nullptr)) {
      // Free from the start: to its first contact.
      std::size_t q = 1;
      while (q < n && !point_of(phases_[q], fi, &req.regrasp_point)) ++q;
      if (q == n) continue;
      req.to_contact = true;
      req.t_start = 0.0;
      req.t_end = windows[q - 1].t_contact;
      ++free_starts;
    } else if (!point_of(phases_[n - 1], fi, nullptr)) {
      // Released for good: from its last contact to the end.
      std::size_t p = n - 1;
      while (!point_of(phases_[p - 1], fi, &req.release_point)) --p;
      req.from_contact = true;
      req.t_start = windows[p - 1].t_release;
      req.t_end = D;
      ++free_ends;
    } else {
      continue;
    }
    const TransitResult r = plan_transit(req);
    ASSERT_TRUE(r.ok) << task.scene.fingers[static_cast<std::size_t>(fi)].name << ": " << r.error;
    grids += r.grid ? 1 : 0;
    const double t_free = req.from_contact ? req.t_end : req.t_start;
    const JointState free_end = r.motion.state(t_free);
    EXPECT_LT(free_end.qd.cwiseAbs().maxCoeff(), 1e-9) << "a free end is at rest";
    FingerState me;
    me.finger = fi;
    me.q = free_end.q;
    me.in_contact = false;
    std::vector<FingerState> all{me};
    const std::size_t ph = req.from_contact ? n - 1 : 0;
    for (const Contact& c : phases_[ph].contacts) {
      JointState js;
      ASSERT_TRUE(contact_joint_state(task.scene, profile, c, t_free, js));
      FingerState st;
      st.finger = c.finger;
      st.q = js.q;
      all.push_back(st);
    }
    EXPECT_GT(clearance(task.scene, profile.pose(t_free), all).clearance, 0.0);
    // The contact end is the contact itself, reached (left) at rest relative to it.
    Contact c;
    c.finger = fi;
    c.p_OC = req.from_contact ? req.release_point : req.regrasp_point;
    const double t_contact = req.from_contact ? req.t_start : req.t_end;
    JointState held;
    ASSERT_TRUE(contact_joint_state(task.scene, profile, c, t_contact, held));
    EXPECT_LT((r.motion.state(t_contact).q - held.q).cwiseAbs().maxCoeff(), 1e-9);
  }
  EXPECT_GT(free_starts + free_ends, 0) << "the baton plan has no free end: the test says nothing";
  EXPECT_GT(grids, 0) << "no free end needed the grid's middle piece: the test says nothing";
}

// The pieces' lower bound (transit.hpp kTransitPieceSamples): delta is min(0.1 s, span / 6) raised
// to min_piece, a span holds a transit when its middle keeps min_piece too, and plan_transit
// refuses a shorter span in one line that names the sample rate.
TEST_F(BatonPlanFixture, TransitPiecesLastAtLeastThreeSamples) {
  const double piece = transit_min_piece(100.0);
  EXPECT_DOUBLE_EQ(piece, 0.03);
  EXPECT_DOUBLE_EQ(transit_min_piece(0.0), 0.0);
  EXPECT_DOUBLE_EQ(transit_piece_time(0.0, 1.0, piece), 0.1);
  EXPECT_DOUBLE_EQ(transit_piece_time(0.0, 0.12, 0.0), 0.02);
  EXPECT_DOUBLE_EQ(transit_piece_time(0.0, 0.12, piece), piece);
  EXPECT_DOUBLE_EQ(transit_piece_time(1.0, 1.3, piece), 0.05);
  EXPECT_TRUE(transit_fits(0.0, 0.0901, piece));
  EXPECT_FALSE(transit_fits(0.0, 0.0899, piece));
  EXPECT_TRUE(transit_fits(0.0, 0.0899, 0.0));
  EXPECT_FALSE(transit_fits(0.0, 0.0, 0.0));

  const Task& task = model_->task();
  const RotationProfile profile(task.motion);
  const std::vector<TransitRequest> transits = contact_transits(task, profile, phases_);
  ASSERT_FALSE(transits.empty());
  TransitRequest req = transits.front();
  req.min_piece_time = piece;
  req.t_end = req.t_start + 0.085;
  const TransitResult r = plan_transit(req);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.error.find("shorter than three pieces of 3 sample intervals (0.09 s at planner.sample_rate 100 Hz)"),
            std::string::npos)
      << r.error;
  EXPECT_FALSE(transit_in_time(task.scene, profile, req.finger, req.release_point, req.t_start, req.regrasp_point,
                               req.t_end, piece));
}

// Why the pieces last three samples: the plan's samples are what the replay and a
// JointTrajectory consumer follow, interpolating q between them by cubic Hermite of the samples'
// q and qd, and the feedforward (effort, an affine function of qdd for a free finger) linearly.
// The baton's transits squeezed into 0.13 s (delta = span / 6 = 22 ms: two samples at 100 Hz)
// and so interpolated miss the planned joint path and, far more, its acceleration at mid-sample;
// the same transits with a retreat and an approach of three samples each miss both by at most
// half as much (the interpolation error of a piece of duration delta falls as (h / delta)^2 or
// faster: 22 -> 30 ms alone gives 0.54; measured 0.37 on the one transit both plan). A transit
// that only one of the two plans is not compared.
TEST_F(BatonPlanFixture, TransitPiecesOfThreeSamplesAreRepresentedBySamples) {
  const Task& task = model_->task();
  const RotationProfile profile(task.motion);
  const double h = 0.01;  // 100 Hz, the samples on the plan's grid t = k h
  struct Miss {
    double q = 0.0;    // rad, cubic Hermite of q, qd against q
    double qdd = 0.0;  // rad/s^2, linear interpolation of qdd against qdd
  };
  // The largest misses at the midpoints of the sample intervals inside [t0, t1].
  const auto miss = [&](const FreeMotion& m, double t0, double t1) {
    Miss worst;
    for (double k = std::ceil(t0 / h); (k + 1.0) * h <= t1; k += 1.0) {
      const JointState a = m.state(k * h), b = m.state((k + 1.0) * h), mid = m.state((k + 0.5) * h);
      // Cubic Hermite at the midpoint: (q_a + q_b) / 2 + h (qd_a - qd_b) / 8.
      const FingerVec q = 0.5 * (a.q + b.q) + (h / 8.0) * (a.qd - b.qd);
      worst.q = std::max(worst.q, (q - mid.q).cwiseAbs().maxCoeff());
      worst.qdd = std::max(worst.qdd, (0.5 * (a.qdd + b.qdd) - mid.qdd).cwiseAbs().maxCoeff());
    }
    return worst;
  };
  int compared = 0;
  Miss plain_worst, pieces_worst;
  for (TransitRequest req : contact_transits(task, profile, phases_)) {
    req.t_end = req.t_start + 0.13;
    req.min_piece_time = 0.0;
    const TransitResult plain = plan_transit(req);
    req.min_piece_time = transit_min_piece(1.0 / h);
    const TransitResult pieces = plan_transit(req);
    if (!plain.ok || !pieces.ok) continue;
    ++compared;
    const Miss a = miss(plain.motion, req.t_start, req.t_end), b = miss(pieces.motion, req.t_start, req.t_end);
    std::cout << "finger " << req.finger << ": mid-sample miss " << a.q << " rad, " << a.qdd
              << " rad/s^2 (pieces of span / 6); " << b.q << " rad, " << b.qdd << " rad/s^2 (3 samples)\n";
    plain_worst = {std::max(plain_worst.q, a.q), std::max(plain_worst.qdd, a.qdd)};
    pieces_worst = {std::max(pieces_worst.q, b.q), std::max(pieces_worst.qdd, b.qdd)};
  }
  ASSERT_GT(compared, 0) << "no squeezed transit planned both ways: the test says nothing";
  EXPECT_LT(pieces_worst.q, 0.5 * plain_worst.q);
  EXPECT_LT(pieces_worst.qdd, 0.5 * plain_worst.qdd);
}

}  // namespace
}  // namespace regrasp::planner
