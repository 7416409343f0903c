// Contact feasibility: friction cones, holding (internal-force selection) and force closure
// (MODEL.md "Feasibility"; paper eq. 4 and section IV-B "force closure condition and friction
// constraint").
//
// Conventions (MODEL.md): f_k is the force of finger k on the object, n_k the inward unit
// surface normal at the contact, c = contact dim (2 planar, 3 spatial), K contacts. Stacked
// quantities follow the grasp matrix: f_C = [f_1; ...; f_K] in R^{cK}; normals are the columns
// of a c x K matrix.
//
// Friction cone of contact k (MODEL.md):
//   f_k.n_k >= f_min >= 0   and   |f_k - (f_k.n_k) n_k| <= mu f_k.n_k
// Planar: the second condition is the two linear inequalities  mu f_n -+ f_t >= 0  with
// f_t = f.tau, tau = n turned +90 deg. Spatial: a second-order cone; ConeModel::Pyramid replaces
// it, only when asked for, by the inscribed pyramid of `pyramid_sides` facets.
//
// Cone margin of one contact, in newtons:
//   m_k(f) = min( f.n - f_min ,  (mu f.n - |f_t|) / sqrt(1 + mu^2) )
// For f inside the cone this is exactly the Euclidean distance from f to the cone's boundary
// (the distance to the complement of an intersection of convex sets is the smallest distance to
// the complement of each; (mu f_n - |f_t|)/sqrt(1+mu^2) is the distance to the lateral surface).
// Outside the cone it is negative (a signed violation, not a distance). The grasp margin is the
// smallest m_k over the contacts. Its gradient w.r.t. f is that of the active term (where
// f_t = 0 the lateral term uses the subgradient with u = 0). Pyramid: each facet j contributes
// (mu cos(pi/m) f.n - f.d_j) / sqrt(1 + mu^2 cos^2(pi/m)), d_j the facet's tangent direction.
#pragma once

#include "core/model.hpp"

#include <Eigen/Core>

namespace regrasp {

enum class ConeModel { SecondOrder, Pyramid };

inline constexpr int kDefaultPyramidSides = 8;

struct ConeParams {
  double mu = 0.5;      // friction coefficient, >= 0
  double f_min = 0.0;   // minimum normal force (N), >= 0
  ConeModel model = ConeModel::SecondOrder;  // spatial only; planar cones are always exact
  int pyramid_sides = kDefaultPyramidSides;  // ConeModel::Pyramid, >= 3
};

// Throws std::invalid_argument unless n has 2 or 3 components and unit length (within 1e-9).
void check_unit_normal(const Eigen::Ref<const Eigen::VectorXd>& n);

// Tangent basis (t1, t2) of a spatial contact, right-handed with t1 x t2 = n, deterministic in
// n: t1 = normalise(e x n) with e the unit axis of the smallest |n_i|, t2 = n x t1.
void tangent_basis(const Vec3& n, Vec3& t1, Vec3& t2);

// Margin of one contact force f (size c) against the cone of inward unit normal n (size c).
// Throws std::invalid_argument for mismatched sizes, |n| != 1 (tolerance 1e-9) or bad params.
double cone_margin(const Eigen::Ref<const Eigen::VectorXd>& f,
                   const Eigen::Ref<const Eigen::VectorXd>& n, const ConeParams& params);

// The same, and its gradient d m / d f (size c) written to grad.
double cone_margin(const Eigen::Ref<const Eigen::VectorXd>& f,
                   const Eigen::Ref<const Eigen::VectorXd>& n, const ConeParams& params,
                   Eigen::Ref<Eigen::VectorXd> grad);

struct GraspMargin {
  double margin = 0.0;        // min_k m_k
  int contact = -1;           // the minimising contact
  Eigen::VectorXd gradient;   // d margin / d f_C (size cK, nonzero only in the active block)
};

// Grasp margin of stacked forces f_C (size cK) with normals the columns of `normals` (c x K).
GraspMargin grasp_margin(const Eigen::Ref<const Eigen::VectorXd>& f_C,
                         const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& params);

// ---------------------------------------------------------------------------------------------
// Holding (MODEL.md, eq. 4): f_C = f_m + E lambda with f_m = W# (M_O x_O'' + g_O).
//
//   maximise t  over (lambda, t)  subject to  m_k(f_m + E lambda) >= t  for every k,
//                                             |lambda_i| <= L
//
// Every m_k is concave in lambda, so this is a convex problem; the object can be held iff the
// optimum t* >= 0.
// * Planar (and ConeModel::Pyramid): all m_k terms are linear, so it is an LP, solved exactly by
//   a dense simplex with Bland's rule (no cycling; the origin of the shifted problem is a
//   feasible vertex, so no phase I).
// * Spatial second-order cones: Kelley's cutting planes. The lateral term is replaced by facets
//   (mu n - u).f / sqrt(1 + mu^2) >= t for a growing set of tangent directions u (start: +-t1,
//   +-t2). Because u.f_t <= |f_t| every facet is implied by the cone, so the LP optimum is an
//   upper bound on t*; the exact margin at the LP's lambda is a lower bound. Each round adds,
//   for each contact whose true margin is below the LP value, the facet at u = f_t / |f_t|
//   (the supporting plane there), until upper - lower <= tolerance. The result carries both
//   bounds, so the answer is exact to a certified tolerance.
// The box |lambda_i| <= L is what keeps the LP bounded: for a force-closure grasp the margin
// grows without limit as the fingers squeeze harder (the unbounded-LP case). When the optimum
// lies on that box, `at_bound` is set: the margin is then limited by L, not by the cones, and
// holding is possible with any larger squeeze. Default L (lambda_bound <= 0):
// kLambdaBoundFactor * max(|f_m|, f_min, 1 N), i.e. internal forces up to ten times the load.
inline constexpr double kLambdaBoundFactor = 10.0;
inline constexpr double kHoldingRelTolerance = 1e-10;  // of the force scale max(|f_m|, f_min, L)
inline constexpr int kHoldingMaxRounds = 500;

struct HoldingOptions {
  ConeParams cone;
  double lambda_bound = 0.0;  // L; <= 0: default above
  double tolerance = 0.0;     // absolute gap (N); <= 0: kHoldingRelTolerance * force scale
  int max_rounds = kHoldingMaxRounds;
};

struct [[nodiscard]] HoldingResult {
  bool holding = false;       // margin >= -tolerance
  double margin = 0.0;        // exact margin at lambda (lower bound on the optimum)
  double upper_bound = 0.0;   // optimum <= upper_bound (== margin for LPs up to round-off)
  Eigen::VectorXd lambda;     // size cols(E)
  Eigen::VectorXd f_C;        // f_m + E lambda
  int limiting_contact = -1;
  bool at_bound = false;      // some |lambda_i| == L at the optimum
  bool converged = true;      // cutting planes closed the gap within max_rounds
  int rounds = 0;             // LPs solved
  double lambda_bound = 0.0;  // the L used
  double tolerance = 0.0;     // the tolerance used
};

// f_m: size cK; E: cK x r (r may be 0); normals: c x K. Throws std::invalid_argument on size
// mismatch, non-finite input or bad cone parameters.
HoldingResult solve_holding(const Eigen::Ref<const Eigen::VectorXd>& f_m,
                            const Eigen::Ref<const Eigen::MatrixXd>& E,
                            const Eigen::Ref<const Eigen::MatrixXd>& normals,
                            const HoldingOptions& options);

// The smallest multiple s lambda (s in [0, 1]) of the internal force lambda whose grasp margin
// m(f_m + E s lambda) reaches min(target, m(f_m + E lambda)). The margin is a minimum of concave
// functions of s, so bisection (60 halvings) finds it. Returns s.
double smallest_squeeze(const Eigen::Ref<const Eigen::VectorXd>& f_m,
                        const Eigen::Ref<const Eigen::MatrixXd>& E,
                        const Eigen::Ref<const Eigen::VectorXd>& lambda,
                        const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& cone,
                        double target);

// Robust holding (MODEL.md "Robust holding"): several loads, the columns of F_m (cK x V, the
// nominal one first), held with one internal force: the same problem with m_k(F_m.col(v) +
// E lambda) >= t for every load v. f_C is the nominal load's force, margin and limiting_contact
// the worst over the loads. One column is solve_holding.
HoldingResult solve_holding_robust(const Eigen::Ref<const Eigen::MatrixXd>& F_m,
                                   const Eigen::Ref<const Eigen::MatrixXd>& E,
                                   const Eigen::Ref<const Eigen::MatrixXd>& normals,
                                   const HoldingOptions& options);
// smallest_squeeze with the margin the worst over the loads (columns of F_m).
double smallest_squeeze_robust(const Eigen::Ref<const Eigen::MatrixXd>& F_m,
                               const Eigen::Ref<const Eigen::MatrixXd>& E,
                               const Eigen::Ref<const Eigen::VectorXd>& lambda,
                               const Eigen::Ref<const Eigen::MatrixXd>& normals, const ConeParams& cone,
                               double target);
// The loads of the mass margin: W# S w for the object wrench w = M_O x_O'' + g_O (planar 3: the
// first 2 rows are forces; spatial 6: the first 3), S scaling the forces by s_m and the moments
// by s_I, (s_m, s_I) = (1, 1) first, then the four corners of [1 - margin, 1 + margin]^2 (none
// when margin is 0). The mass scales the force part (M_O's mass block and g_O) and the inertia
// the moment part, exactly so when the wrench is taken at the mass centre (MODEL.md).
Eigen::MatrixXd load_vertices(const Eigen::Ref<const Eigen::MatrixXd>& W_pinv, const Eigen::Ref<const Eigen::VectorXd>& wrench,
                              double mass_margin);

// Dense LP:  maximise c.x  subject to  A x <= b,  x >= 0, with b >= 0 (x = 0 feasible).
// Bland's rule. Returns false when the LP is unbounded. Exposed for tests.
bool solve_lp_nonneg(const Eigen::Ref<const Eigen::MatrixXd>& A,
                     const Eigen::Ref<const Eigen::VectorXd>& b,
                     const Eigen::Ref<const Eigen::VectorXd>& c, Eigen::VectorXd& x, double& value);

// ---------------------------------------------------------------------------------------------
// Force closure and the Ferrari-Canny epsilon (section IV-B; defined in core/force_closure.cpp).
//
// Each cone is replaced by its edges with unit normal component: planar f = n +- mu tau (2 per
// contact), spatial f = n + mu (cos a_j t1 + sin a_j t2), a_j = 2 pi j / m (m = cone_edges).
// Edge wrench w = [f; (a x f) / rho] with a the contact point relative to the mass centre in U
// (planar torque a_x f_y - a_y f_x) and rho the characteristic length, which makes the torque
// rows newtons. The grasp is force closure iff the origin is strictly inside the convex hull of
// all edge wrenches; epsilon = min over hull facets of the distance from the origin to the
// facet's plane, signed so that it is > 0 exactly when the origin is strictly inside (the
// Ferrari-Canny L1 quality). The hull comes from Qhull (libqhull_r, option Qt), silenced.
// Fewer than dim+1 wrenches, a flat hull (e.g. mu = 0 with two planar contacts) or any other
// Qhull error give code Degenerate: not force closure, epsilon = 0.
inline constexpr int kDefaultConeEdges = 8;

enum class ClosureCode { Closure, NotClosure, Degenerate };

struct ForceClosureOptions {
  double mu = 0.5;
  double characteristic_length = 1.0;  // rho (m), > 0: default for callers is the shape's
                                       // bounding radius (characteristic_length() below)
  int cone_edges = kDefaultConeEdges;  // spatial, >= 3
};

struct [[nodiscard]] ForceClosureResult {
  ClosureCode code = ClosureCode::Degenerate;
  double epsilon = 0.0;
  int wrenches = 0;
  int facets = 0;
  bool force_closure() const { return code == ClosureCode::Closure; }
};

// Edge wrenches (columns), (3 or 6) x (2K or mK).
Eigen::MatrixXd cone_edge_wrenches(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                   const Eigen::Ref<const Eigen::MatrixXd>& normals,
                                   const ForceClosureOptions& options);

// points: contact points relative to the mass centre in U (a_k = R p_OC_k), c x K;
// normals: inward unit normals in U, c x K.
ForceClosureResult force_closure(const Eigen::Ref<const Eigen::MatrixXd>& points,
                                 const Eigen::Ref<const Eigen::MatrixXd>& normals,
                                 const ForceClosureOptions& options);

// Epsilon of the convex hull of arbitrary points (columns) about the origin (exposed for tests).
ForceClosureResult hull_epsilon(const Eigen::Ref<const Eigen::MatrixXd>& points);

// The default characteristic length: the shape's bounding radius (max |p_O| on its boundary).
double characteristic_length(const ShapeSpec& shape, int dimension);

}  // namespace regrasp
