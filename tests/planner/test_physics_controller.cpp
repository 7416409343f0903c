// The physics replay's object-level controller (planner/physics_controller.hpp): its math against
// independent computations. The replays that use it are in test_physics.cpp (PhysicsBaton.*).
//
// The grasp matrix against the wrench of each force computed by hand, W W# = I; the object-space
// inertia against core/dynamics.hpp's Lambda_O ((Lambda_O J^T W#)^-1, the acceleration the core's
// system model gives a wrench applied through W# and J^T); J^T against central differences of the
// fingertip's forward kinematics; the controller's torques reproduce the plan's at the plan's
// state and, under a pose error, exert exactly w_plan + w_c on the object with the plan's
// internal force carried with it; the squeeze guard raises that internal force by the smallest
// factor that restores the planned cone margins; the plan's object velocities are exact for a
// quadratic motion.
#include "core/contact.hpp"
#include "core/dynamics.hpp"
#include "core/io/plan_io.hpp"
#include "core/io/scene_io.hpp"
#include "core/kinematics.hpp"
#include "core/stiffness.hpp"
#include "planner/physics_controller.hpp"
#include "planner/plan_task.hpp"
#include "planner/task_io.hpp"

#include <Eigen/LU>
#include <gtest/gtest.h>

#include <cmath>
#include <string>

using namespace regrasp;
using namespace regrasp::planner;

namespace {

const std::string kFixture = std::string(REGRASP_SOURCE_DIR) + "/tests/data/plans/peg_regrasp.plan.json";

struct Fixture {
  Plan plan;
  Task task;
};

const Fixture& setup() {
  static const Fixture s = [] {
    Fixture x;
    x.plan = io::read_plan_file(kFixture);
    x.task = io::parse_task(x.plan.task);
    return x;
  }();
  return s;
}

Eigen::Vector3d pose3(const PlanSample& s) { return Eigen::Vector3d(s.pose.position.x(), s.pose.position.y(), s.pose.phi); }

Eigen::Vector2d turn(double phi, const Eigen::Vector2d& v) { return Eigen::Rotation2Dd(phi) * v; }

// The controller's input at plan sample k, every holding finger at its planned state.
ObjectControlInput input_at(int k) {
  const Fixture& s = setup();
  const Scene& scene = s.task.scene;
  const PlanSample& ps = s.plan.samples[static_cast<std::size_t>(k)];
  const PlanPhase* phase = nullptr;
  for (const PlanPhase& p : s.plan.phases)
    if (ps.t + 1e-9 >= p.t_start) phase = &p;
  ObjectControlInput in;
  in.x = in.x_ref = pose3(ps);
  in.xd = in.xd_ref = Eigen::Vector3d(0.01, -0.02, 0.3);
  for (std::size_t i = 0; i < phase->fingers.size(); ++i) {
    ObjectControlFinger f;
    f.finger = scene.finger_index(phase->fingers[i]);
    for (int c = 0; c < 2; ++c) {
      const auto a = static_cast<Eigen::Index>(2 * f.finger + c);  // joint_names: hand order, q1 q2
      f.q[c] = f.q_ref[c] = ps.q[a];
      f.qd[c] = f.qd_ref[c] = ps.qd[a];
      f.tau_ff[c] = ps.tau[a];
    }
    for (const PlanContactForce& cf : ps.contact_forces)
      if (cf.finger == phase->fingers[i]) {
        f.f_ref = cf.force.head<2>();
        f.n_ref = cf.normal->head<2>();
      }
    f.f_meas = f.f_ref;
    const Eigen::Vector2d r = turn(ps.pose.phi, phase->contacts[i].head<2>());
    in.w_plan += Eigen::Vector3d(f.f_ref.x(), f.f_ref.y(), r.x() * f.f_ref.y() - r.y() * f.f_ref.x());
    in.fingers.push_back(f);
  }
  return in;
}

// The load shares D of physics_controller.hpp, by hand: d_i = max(n_i . f_ref,i, 0) + floor *
// their mean, per force component.
Eigen::VectorXd load_shares(const ObjectControlInput& in, double floor) {
  const auto k = static_cast<Eigen::Index>(in.fingers.size());
  Eigen::VectorXd d(2 * k);
  double mean = 0.0;
  for (Eigen::Index i = 0; i < k; ++i) {
    const ObjectControlFinger& f = in.fingers[static_cast<std::size_t>(i)];
    d.segment<2>(2 * i).setConstant(std::max(f.n_ref.dot(f.f_ref), 0.0));
    mean += d[2 * i] / static_cast<double>(k);
  }
  return d.array() + floor * mean;
}

// W# = D W^T (W D W^T)^-1.
Eigen::MatrixXd weighted_pinv(const Eigen::MatrixXd& W, const Eigen::VectorXd& d) {
  return d.asDiagonal() * W.transpose() * (W * d.asDiagonal() * W.transpose()).inverse();
}

Eigen::Matrix2d jacobian(const Finger& finger, const Eigen::Vector2d& q2) {
  FingerVec q = FingerVec::Zero();
  q.head<2>() = q2;
  FingerKinematics fk;
  forward_kinematics(finger, q, fk);
  return fk.J.topLeftCorner<2, 2>();
}

}  // namespace

TEST(PhysicsController, Names) {
  EXPECT_STREQ(controller_name(PhysicsController::Object), "object");
  EXPECT_STREQ(controller_name(PhysicsController::JointPd), "joint-pd");
  EXPECT_EQ(parse_controller("object"), PhysicsController::Object);
  EXPECT_EQ(parse_controller("joint-pd"), PhysicsController::JointPd);
  EXPECT_FALSE(parse_controller("jointpd").has_value());
  EXPECT_FALSE(parse_controller("").has_value());
}

// W f is the total force and the moment sum a_i x f_i, computed by hand; W W# = I.
TEST(PhysicsController, GraspMatrixIsTheWrenchOfTheForces) {
  Eigen::Matrix2Xd a(2, 3);
  a << 0.3, -0.2, 0.05, 0.1, 0.4, -0.35;
  Eigen::VectorXd f(6);
  f << 1.0, -2.0, 0.5, 3.0, -4.0, 0.25;
  const Eigen::MatrixXd W = planar_grasp_matrix(a);
  ASSERT_EQ(W.rows(), 3);
  ASSERT_EQ(W.cols(), 6);
  Eigen::Vector3d wrench = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) {
    const double fx = f[2 * i], fy = f[2 * i + 1];
    wrench += Eigen::Vector3d(fx, fy, a(0, i) * fy - a(1, i) * fx);
  }
  EXPECT_LT((W * f - wrench).norm(), 1e-14);
  const Eigen::MatrixXd W_pinv = W.transpose() * (W * W.transpose()).inverse();
  EXPECT_LT((W * W_pinv - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  // The projector onto internal forces exerts no wrench.
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(6, 6) - W_pinv * W;
  EXPECT_LT((W * P).norm(), 1e-12);
}

// Lambda = M_O + sum W_i J_i^-T M_i J_i^-1 W_i^T is the inverse of what the core's system model
// gives: with tau = J^T W# w (at rest, no gravity) eq. (8) gives xdd = Lambda_O tau, so
// Lambda_O J^T W# = Lambda^-1, at every sample of the fixture.
TEST(PhysicsController, ObjectSpaceInertiaMatchesTheCoresLambdaO) {
  const Fixture& s = setup();
  const Scene& scene = s.task.scene;
  int checked = 0;
  for (std::size_t k = 0; k < s.plan.samples.size(); k += 20) {
    const PlanSample& ps = s.plan.samples[k];
    const PlanPhase* phase = nullptr;
    for (const PlanPhase& p : s.plan.phases)
      if (ps.t + 1e-9 >= p.t_start) phase = &p;
    Grasp grasp;
    grasp.pose = Pose::planar(ps.pose.position.x(), ps.pose.position.y(), ps.pose.phi);
    for (std::size_t i = 0; i < phase->fingers.size(); ++i) {
      Contact c;
      c.finger = scene.finger_index(phase->fingers[i]);
      c.p_OC = Vec3(phase->contacts[i].x(), phase->contacts[i].y(), 0.0);
      grasp.contacts.push_back(c);
    }
    Workspace ws;
    ASSERT_TRUE(evaluate_dynamics(scene, grasp, ws, false).ok());
    const int kc = ws.k;
    Eigen::Matrix2Xd a(2, kc);
    std::vector<Eigen::Matrix2d> J(static_cast<std::size_t>(kc)), M(static_cast<std::size_t>(kc));
    for (int i = 0; i < kc; ++i) {
      const Finger& f = scene.fingers[static_cast<std::size_t>(grasp.contacts[static_cast<std::size_t>(i)].finger)];
      a.col(i) = ws.a[static_cast<std::size_t>(i)].head<2>();
      J[static_cast<std::size_t>(i)] = ws.fk[static_cast<std::size_t>(i)].J.topLeftCorner<2, 2>();
      M[static_cast<std::size_t>(i)] = finger_inertia(f, ws.fk[static_cast<std::size_t>(i)]).topLeftCorner<2, 2>();
    }
    Eigen::Matrix3d M_O = Eigen::Matrix3d::Zero();
    M_O(0, 0) = M_O(1, 1) = scene.object.mass;
    M_O(2, 2) = scene.object.inertia_planar;
    const Eigen::Matrix3d L = object_space_inertia(M_O, a, J, M);
    const Eigen::MatrixXd Lambda_O = ws.Lambda_O, Jall = ws.J, W_pinv = ws.W_pinv;
    const Eigen::Matrix3d reference = (Lambda_O * Jall.transpose() * W_pinv).inverse();
    EXPECT_LT((L - reference).norm(), 1e-9 * reference.norm()) << "sample " << k << "\n" << L << "\nvs\n" << reference;
    // The same W as the core's (W_O^T transposed).
    EXPECT_LT((planar_grasp_matrix(a) - Eigen::MatrixXd(ws.WOt).transpose()).norm(), 1e-12);
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

// tau = J^T f is the gradient of f . p_tip(q) (central differences of the forward kinematics).
TEST(PhysicsController, JacobianTransposeMapsForcesToTorques) {
  const Scene& scene = setup().task.scene;
  const Eigen::Vector2d f(3.0, -7.0);
  for (const Finger& finger : scene.fingers)
    for (const Eigen::Vector2d q : {Eigen::Vector2d(0.3, 1.1), Eigen::Vector2d(1.9, -0.7)}) {
      const Eigen::Vector2d tau = jacobian(finger, q).transpose() * f;
      const double h = 1e-6;
      for (int i = 0; i < 2; ++i) {
        FingerVec qp = FingerVec::Zero(), qm = FingerVec::Zero();
        qp.head<2>() = qm.head<2>() = q;
        qp[i] += h;
        qm[i] -= h;
        const double fd = (f.dot(fingertip(finger, qp).head<2>()) - f.dot(fingertip(finger, qm).head<2>())) / (2 * h);
        EXPECT_NEAR(tau[i], fd, 1e-7) << finger.name;
      }
    }
}

// At the plan's state the controller commands the plan's torques.
TEST(PhysicsController, AtThePlansStateTheTorquesAreThePlans) {
  const Scene& scene = setup().task.scene;
  for (int k : {10, 40, 90}) {
    const ObjectControlInput in = input_at(k);
    const ObjectControlOutput out = object_control(scene, ObjectControlOptions{}, in);
    ASSERT_TRUE(out.ok);
    for (std::size_t i = 0; i < in.fingers.size(); ++i)
      EXPECT_LT((out.tau[i] - in.fingers[i].tau_ff).norm(), 1e-6 * std::max(1.0, in.fingers[i].tau_ff.norm()))
          << "sample " << k << " finger " << in.fingers[i].finger;
    EXPECT_LT(out.w_c.norm(), 1e-12);
  }
}

// The squeeze guard: s = 1 when every contact keeps its planned cone margin; otherwise the
// smallest s that gives every contact its planned margin back (checked against the cone margins
// of the commanded forces, computed here), or max_squeeze when none does.
TEST(PhysicsController, SqueezeGuardRestoresThePlannedMargins) {
  const Scene& scene = setup().task.scene;
  ConeParams cone;
  cone.mu = scene.object.friction;
  int raised = 0, kept = 0;
  for (double dy : {-0.03, -0.01, -0.003, 0.0, 0.003, 0.01, 0.03})
    for (double dphi : {-0.05, 0.0, 0.05}) {
      ObjectControlInput in = input_at(60);
      in.x += Eigen::Vector3d(0.0, dy, dphi);
      ObjectControlOptions off;
      off.max_squeeze = 1.0;
      const ObjectControlOutput g = object_control(scene, ObjectControlOptions{}, in), n = object_control(scene, off, in);
      ASSERT_TRUE(g.ok && n.ok);
      EXPECT_DOUBLE_EQ(n.squeeze, 1.0);
      ASSERT_GE(g.squeeze, 1.0);
      ASSERT_LE(g.squeeze, 3.0);
      // deficiency(f) = min_i (m_i(f_i) - max(m_i(R_d f_ref,i), 0))
      const Eigen::Matrix2d R_d = Eigen::Rotation2Dd(in.x.z() - in.x_ref.z()).toRotationMatrix();
      auto deficiency = [&](const Eigen::VectorXd& f) {
        double d = 1e300;
        for (std::size_t i = 0; i < in.fingers.size(); ++i) {
          const Eigen::Vector2d nn = R_d * in.fingers[i].n_ref;
          const double t = std::max(cone_margin(R_d * in.fingers[i].f_ref, nn, cone), 0.0);
          d = std::min(d, cone_margin(f.segment<2>(2 * static_cast<Eigen::Index>(i)), nn, cone) - t);
        }
        return d;
      };
      if (g.squeeze == 1.0) {
        EXPECT_GE(deficiency(g.f_d), -1e-9);
        EXPECT_LT((g.f_d - n.f_d).norm(), 1e-12);
        ++kept;
        continue;
      }
      EXPECT_LT(deficiency(n.f_d), 0.0);  // the guard was needed
      const Eigen::VectorXd f_int = (g.f_d - n.f_d) / (g.squeeze - 1.0);  // P R_d f_ref
      if (g.squeeze < 3.0 - 1e-9) {
        EXPECT_GE(deficiency(g.f_d), -1e-6) << dy << " " << dphi;
        EXPECT_LT(deficiency(n.f_d + (g.squeeze - 1.0 - 1e-3) * f_int), 0.0) << "not the smallest s";
        ++raised;
      }
    }
  EXPECT_GT(raised, 0);
  EXPECT_GT(kept, 0);
}

// Under a pose error (the fingers where they are, the object displaced), the commanded forces
// J^-T (tau - plan's finger dynamics) exert w_plan + Lambda w_o^2 e on the object (W from the
// measured fingertips, built by hand), and their internal part is the plan's turned by the angle
// error.
TEST(PhysicsController, UnderAPoseErrorTheForcesExertTheCorrectiveWrench) {
  const Scene& scene = setup().task.scene;
  ObjectControlInput in = input_at(60);
  in.x += Eigen::Vector3d(0.004, -0.003, 0.05);
  ObjectControlOptions o;
  o.force_gain = 0.0;
  o.max_squeeze = 1.0;  // the guard off: the internal force is the plan's, turned
  const ObjectControlOutput out = object_control(scene, o, in);
  ASSERT_TRUE(out.ok);
  const int k = static_cast<int>(in.fingers.size());
  Eigen::VectorXd f(2 * k), f_turned(2 * k);
  Eigen::Matrix2Xd a(2, k);
  for (int i = 0; i < k; ++i) {
    const ObjectControlFinger& x = in.fingers[static_cast<std::size_t>(i)];
    const Finger& finger = scene.fingers[static_cast<std::size_t>(x.finger)];
    const Eigen::Matrix2d J = jacobian(finger, x.q);
    const Eigen::Vector2d dynamics = x.tau_ff - jacobian(finger, x.q_ref).transpose() * x.f_ref;
    f.segment<2>(2 * i) = J.transpose().inverse() * (out.tau[static_cast<std::size_t>(i)] - dynamics);
    FingerVec q = FingerVec::Zero();
    q.head<2>() = x.q;
    a.col(i) = fingertip(finger, q).head<2>() - in.x.head<2>();
    f_turned.segment<2>(2 * i) = turn(in.x.z() - in.x_ref.z(), x.f_ref);
  }
  Eigen::Vector3d wrench = Eigen::Vector3d::Zero();
  for (int i = 0; i < k; ++i)
    wrench += Eigen::Vector3d(f[2 * i], f[2 * i + 1], a(0, i) * f[2 * i + 1] - a(1, i) * f[2 * i]);
  const double w = o.frequency;
  const Eigen::Vector3d w_c = out.Lambda * (w * w * (in.x_ref - in.x));
  EXPECT_LT((out.w_c - w_c).norm(), 1e-9 * w_c.norm());
  EXPECT_LT((wrench - (in.w_plan + w_c)).norm(), 1e-8 * (in.w_plan.norm() + w_c.norm()));
  const Eigen::MatrixXd W = planar_grasp_matrix(a);
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(2 * k, 2 * k) - weighted_pinv(W, load_shares(in, o.share_floor)) * W;
  EXPECT_LT((P * f - P * f_turned).norm(), 1e-8 * f.norm());
}

// Load shares: a contact that the plan is unloading (a releasing finger in a handover window)
// takes a part of the corrective wrench in proportion to its planned normal force; with equal
// shares it takes as much as the others. The forces still exert w_plan + w_c either way.
TEST(PhysicsController, LoadSharesUnloadWhatThePlanUnloads) {
  const Scene& scene = setup().task.scene;
  ObjectControlInput in = input_at(60);
  ASSERT_GE(in.fingers.size(), 2u);
  in.x += Eigen::Vector3d(0.004, -0.003, 0.02);
  const int k = static_cast<int>(in.fingers.size());
  // A third, unloaded contact: the first finger's again, its planned force scaled to 1 %.
  ObjectControlFinger leaving = in.fingers[0];
  in.fingers[0].f_ref *= 0.99;  // the others keep the plan's wrench: f_1 is split 99 : 1
  leaving.f_ref *= 0.01;
  leaving.f_meas = leaving.f_ref;
  in.fingers.push_back(leaving);
  ObjectControlOptions o, equal;
  o.force_gain = equal.force_gain = 0.0;
  o.max_squeeze = equal.max_squeeze = 1.0;
  equal.share_floor = 0.0;
  const ObjectControlOutput w = object_control(scene, o, in), u = object_control(scene, equal, in);
  ASSERT_TRUE(w.ok && u.ok);
  // The correction each contact adds to its turned plan force.
  const Eigen::Matrix2d R_d = Eigen::Rotation2Dd(in.x.z() - in.x_ref.z()).toRotationMatrix();
  auto correction = [&](const ObjectControlOutput& out, int i) {
    return (out.f_d.segment<2>(2 * i) - R_d * in.fingers[static_cast<std::size_t>(i)].f_ref).norm();
  };
  const double big_w = correction(w, 0), small_w = correction(w, k), big_u = correction(u, 0), small_u = correction(u, k);
  EXPECT_GT(small_u, 0.3 * big_u);  // equal shares: comparable corrections
  const Eigen::VectorXd d = load_shares(in, o.share_floor);
  // The two contacts act at one point (identical blocks of W), so the weighted pseudo-inverse splits
  // their correction exactly as d_k : d_0; the factor 3 only says "of that order".
  EXPECT_LT(small_w / big_w, 3.0 * d[2 * k] / d[0]) << small_w << " vs " << big_w;
  EXPECT_LT(small_w, 0.5 * small_u);
  // Both exert the same wrench: f_d = W# (w_plan + w_c) + P R_d f_ref with W P = 0.
  Eigen::Matrix2Xd a(2, k + 1);
  for (int i = 0; i <= k; ++i) {
    const ObjectControlFinger& x = in.fingers[static_cast<std::size_t>(i)];
    FingerVec q = FingerVec::Zero();
    q.head<2>() = x.q;
    a.col(i) = fingertip(scene.fingers[static_cast<std::size_t>(x.finger)], q).head<2>() - in.x.head<2>();
  }
  const Eigen::MatrixXd W = planar_grasp_matrix(a);
  EXPECT_LT((W * w.f_d - W * u.f_d).norm(), 1e-8 * (W * u.f_d).norm());
}

// Internal-force feedback: a measured internal force short of the plan's by d gets k_f d more.
TEST(PhysicsController, InternalForceFeedbackActsOnTheInternalPartOnly) {
  const Scene& scene = setup().task.scene;
  const ObjectControlInput base = input_at(60);
  ObjectControlInput in = base;
  const int k = static_cast<int>(in.fingers.size());
  // The measured forces: the plan's plus a manipulating error (no effect) and an internal one.
  Eigen::Matrix2Xd a(2, k);
  for (int i = 0; i < k; ++i) {
    const ObjectControlFinger& x = in.fingers[static_cast<std::size_t>(i)];
    FingerVec q = FingerVec::Zero();
    q.head<2>() = x.q;
    a.col(i) = fingertip(scene.fingers[static_cast<std::size_t>(x.finger)], q).head<2>() - in.x.head<2>();
  }
  const Eigen::MatrixXd W = planar_grasp_matrix(a);
  ObjectControlOptions o;
  const Eigen::MatrixXd W_pinv = weighted_pinv(W, load_shares(in, o.share_floor));
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(2 * k, 2 * k) - W_pinv * W;
  Eigen::VectorXd d_int = P * Eigen::VectorXd::LinSpaced(2 * k, 1.0, -2.0);
  const Eigen::VectorXd d_man = W_pinv * Eigen::Vector3d(5.0, -3.0, 1.0);
  for (int i = 0; i < k; ++i) in.fingers[static_cast<std::size_t>(i)].f_meas -= (d_int + d_man).segment<2>(2 * i);
  o.force_gain = 0.7;
  o.max_squeeze = 1.0;
  const ObjectControlOutput ref = object_control(scene, o, base), out = object_control(scene, o, in);
  ASSERT_TRUE(ref.ok && out.ok);
  for (int i = 0; i < k; ++i) {
    const ObjectControlFinger& x = in.fingers[static_cast<std::size_t>(i)];
    const Eigen::Matrix2d J = jacobian(scene.fingers[static_cast<std::size_t>(x.finger)], x.q);
    const Eigen::Vector2d expected = J.transpose() * (0.7 * d_int.segment<2>(2 * i));
    EXPECT_LT((out.tau[static_cast<std::size_t>(i)] - ref.tau[static_cast<std::size_t>(i)] - expected).norm(), 1e-9 * std::max(1.0, expected.norm()));
  }
}

// Central differences (one-sided second order at the ends) are exact for a quadratic motion.
TEST(PhysicsController, PlanObjectVelocitiesAreExactForAQuadraticMotion) {
  Plan plan;
  const Eigen::Vector3d x0(0.1, -0.2, 0.3), v(0.5, 0.25, -1.0), acc(2.0, -1.0, 3.0);
  for (int k = 0; k <= 20; ++k) {
    PlanSample s;
    s.t = 0.01 * k;
    const Eigen::Vector3d x = x0 + v * s.t + 0.5 * acc * s.t * s.t;
    s.pose.position = Eigen::Vector3d(x.x(), x.y(), 0.0);
    s.pose.phi = x.z();
    plan.samples.push_back(s);
  }
  const std::vector<Eigen::Vector3d> vel = plan_object_velocities(plan);
  ASSERT_EQ(vel.size(), plan.samples.size());
  for (std::size_t k = 0; k < vel.size(); ++k)
    EXPECT_LT((vel[k] - (v + acc * plan.samples[k].t)).norm(), 1e-11) << "sample " << k;
}

// No grasp with fewer than two fingers.
TEST(PhysicsController, OneFingerIsNoGrasp) {
  ObjectControlInput in = input_at(60);
  in.fingers.resize(1);
  EXPECT_FALSE(object_control(setup().task.scene, ObjectControlOptions{}, in).ok);
}

// The stiffness check expressed against the object controller (object_control_stiffness): on
// the baton's last grasp, which squeezes near one end of the baton and diverges under 40 rad/s
// joint servos (core/stiffness.hpp's H has a negative eigenvalue there, planner/physics.hpp),
// the object controller's restoring wrench, by central differences of the controller's own
// torques with the fingertips following the displaced object (inverse kinematics of the
// body-fixed contacts, at rest), is -w_o^2 Lambda (x - x_ref): symmetric and positive definite.
TEST(PhysicsControllerBaton, StiffnessIsLambdaTimesWSquaredWhereJointPdIsUnstable) {
  const io::Json doc = io::read_file_strict(std::string(REGRASP_SOURCE_DIR) + "/tests/data/tasks/baton_stiff_servos.json");
  const Task task = io::parse_task(doc);
  const PlanTaskResult r = plan_task(task, doc);
  ASSERT_TRUE(r.ok) << r.error;
  const Scene& scene = task.scene;
  const Plan& plan = r.plan;
  const PlanPhase& last = plan.phases.back();
  const double t_mid = 0.5 * (last.t_start + last.t_end);
  std::size_t k = 0;
  for (std::size_t i = 0; i < plan.samples.size(); ++i)
    if (std::abs(plan.samples[i].t - t_mid) < std::abs(plan.samples[k].t - t_mid)) k = i;
  const PlanSample& s = plan.samples[k];
  ASSERT_EQ(s.contact_forces.size(), last.fingers.size()) << "a sample outside the handover windows";
  std::vector<Contact> contacts;
  Eigen::VectorXd forces(2 * static_cast<Eigen::Index>(last.fingers.size()));
  ObjectControlInput ref;
  ref.x_ref = pose3(s);
  ref.xd = ref.xd_ref = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < last.fingers.size(); ++i) {
    ObjectControlFinger f;
    f.finger = scene.finger_index(last.fingers[i]);
    contacts.push_back({f.finger, Vec3(last.contacts[i].x(), last.contacts[i].y(), 0.0)});
    for (int c = 0; c < 2; ++c) {
      f.q_ref[c] = s.q[static_cast<Eigen::Index>(2 * f.finger + c)];
      f.qd[c] = f.qd_ref[c] = 0.0;
    }
    for (const PlanContactForce& cf : s.contact_forces)
      if (cf.finger == last.fingers[i]) {
        f.f_ref = cf.force.head<2>();
        f.n_ref = cf.normal->head<2>();
      }
    forces.segment<2>(2 * static_cast<Eigen::Index>(i)) = f.f_ref;
    f.f_meas = f.f_ref;
    // The fingers' own dynamics left out of the feedforward and of the balance below alike.
    f.tau_ff = jacobian(scene.fingers[static_cast<std::size_t>(f.finger)], f.q_ref).transpose() * f.f_ref;
    const Eigen::Vector2d a = turn(s.pose.phi, last.contacts[i].head<2>());
    ref.w_plan += Eigen::Vector3d(f.f_ref.x(), f.f_ref.y(), a.x() * f.f_ref.y() - a.y() * f.f_ref.x());
    ref.fingers.push_back(f);
  }
  ObjectControlOptions o;
  o.force_gain = 0.0;   // no internal-force feedback (it needs the measured forces)
  o.max_squeeze = 1.0;  // the guard off
  // The wrench the controller's torques exert on the object at pose x_ref + dx, the fingertips on
  // their body-fixed contacts: f_i = J_i(q_i)^-T tau_i.
  const auto wrench = [&](const Eigen::Vector3d& dx) {
    ObjectControlInput in = ref;
    in.x = ref.x_ref + dx;
    const Pose p = Pose::planar(in.x.x(), in.x.y(), in.x.z());
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    for (ObjectControlFinger& f : in.fingers) {
      const Finger& finger = scene.fingers[static_cast<std::size_t>(f.finger)];
      FingerVec q = FingerVec::Zero();
      const Contact& c = contacts[static_cast<std::size_t>(&f - in.fingers.data())];
      EXPECT_EQ(inverse_kinematics(finger, 2, p.position + contact_offset(scene, p, c.p_OC), q), IkStatus::Ok);
      f.q = q.head<2>();
    }
    const ObjectControlOutput out = object_control(scene, o, in);
    EXPECT_TRUE(out.ok);
    for (std::size_t i = 0; i < in.fingers.size(); ++i) {
      const ObjectControlFinger& f = in.fingers[i];
      const Finger& finger = scene.fingers[static_cast<std::size_t>(f.finger)];
      const Eigen::Vector2d fi = jacobian(finger, f.q).transpose().inverse() * out.tau[i];
      FingerVec q = FingerVec::Zero();
      q.head<2>() = f.q;
      const Eigen::Vector2d a = fingertip(finger, q).head<2>() - in.x.head<2>();
      w += Eigen::Vector3d(fi.x(), fi.y(), a.x() * fi.y() - a.y() * fi.x());
    }
    return w;
  };
  EXPECT_LT((wrench(Eigen::Vector3d::Zero()) - ref.w_plan).norm(), 1e-6 * ref.w_plan.norm());
  const double h = 1e-5;
  Eigen::Matrix3d K_fd;
  for (int j = 0; j < 3; ++j) {
    const Eigen::Vector3d e = h * Eigen::Vector3d::Unit(j);
    K_fd.col(j) = -(wrench(e) - wrench(-e)) / (2.0 * h);
  }
  const Pose pose = Pose::planar(ref.x_ref.x(), ref.x_ref.y(), ref.x_ref.z());
  const ObjectControlStiffness st = object_control_stiffness(scene, pose, contacts, o);
  ASSERT_TRUE(st.evaluable);
  EXPECT_LT((K_fd - st.K).norm(), 1e-5 * st.K.norm()) << "finite differences\n" << K_fd << "\nw_o^2 Lambda\n" << st.K;
  EXPECT_GT(st.min_eigenvalue, 0.0);
  // The same grasp under joint PD: unstable at 40 rad/s, stable at the baton's 100.
  EXPECT_LT(grasp_stiffness(scene, pose, contacts, forces, 40.0).min_eigenvalue, 0.0);
  EXPECT_GT(grasp_stiffness(scene, pose, contacts, forces, 100.0).min_eigenvalue, 0.0);
}
