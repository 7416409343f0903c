// The contact optimiser: epigraph TNLP plus multistart (design in contact_optimizer.hpp).
#include "planner/contact_optimizer.hpp"

#include "planner/optimizer_problem.hpp"

#include <coin/IpIpoptApplication.hpp>
#include <coin/IpTNLP.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <unistd.h>

namespace regrasp::planner {

namespace {
constexpr double kClearanceCap = 1.0;  // m
constexpr double kTrustCells = 1.5;    // half-width of the local box, in sampling cells
constexpr int kRecentres = 3;
constexpr double kHessianStep = 1e-4;  // forward step on the FD gradient (m or rad)
}

const char* status_name(OptimizeStatus status) {
  switch (status) {
    case OptimizeStatus::Solved: return "solved";
    case OptimizeStatus::Infeasible: return "infeasible";
    case OptimizeStatus::IpoptFailure: return "ipopt_failure";
    case OptimizeStatus::InvalidRequest: return "invalid_request";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// ContactProblem

ContactProblem::ContactProblem(const OptimizeRequest& request, const std::vector<int>& faces)
    : req_(request), later_(request.feasibility), scene_(*request.scene), faces_(faces) {
  later_.obstacles.clear();
  const Scene& sc = scene_;
  if (faces_.size() != req_.free.size()) throw std::invalid_argument("one face per free contact expected");
  if (sc.dimension == 2)
    planar_.emplace(sc.object.shape);
  else
    spatial_.emplace(sc.object.shape);
  checker_ = std::make_unique<GraspChecker>(sc);
  ns_ = sc.pose_dim();
  std::vector<double> lo, hi;
  for (std::size_t i = 0; i < faces_.size(); ++i) {
    offset_.push_back(static_cast<int>(lo.size()));
    const int f = faces_[i];
    if (planar_) {
      const auto& all = planar_->faces();
      if (f < 0 || f >= static_cast<int>(all.size())) throw std::invalid_argument("bad face index");
      const PlanarFace& pf = all[static_cast<std::size_t>(f)];
      const FreeContact& fc = req_.free[i];
      if (!(fc.window_lo >= 0.0 && fc.window_lo < fc.window_hi && fc.window_hi <= 1.0))
        throw std::invalid_argument("face window must satisfy 0 <= lo < hi <= 1");
      lo.push_back(pf.s_lo + fc.window_lo * (pf.s_hi - pf.s_lo));
      hi.push_back(pf.s_lo + fc.window_hi * (pf.s_hi - pf.s_lo));
      disk_.push_back(false);
    } else {
      const auto& all = spatial_->faces();
      if (f < 0 || f >= static_cast<int>(all.size())) throw std::invalid_argument("bad face index");
      const SpatialFace& sf = all[static_cast<std::size_t>(f)];
      if (sf.disk) {
        lo.insert(lo.end(), {-sf.disk_radius, -sf.disk_radius});
        hi.insert(hi.end(), {sf.disk_radius, sf.disk_radius});
      } else {
        lo.insert(lo.end(), {sf.u_lo, sf.v_lo});
        hi.insert(hi.end(), {sf.u_hi, sf.v_hi});
      }
      disk_.push_back(sf.disk);
    }
  }
  for (const FreePoseComponent& p : req_.free_pose) {
    if (p.index < 0 || p.index >= ns_) throw std::invalid_argument("free pose component index out of range");
    if (!(p.lo < p.hi)) throw std::invalid_argument("free pose component needs lo < hi");
    lo.push_back(p.lo);
    hi.push_back(p.hi);
  }
  nz_ = static_cast<int>(lo.size());
  lo_ = Eigen::Map<const Eigen::VectorXd>(lo.data(), nz_);
  hi_ = Eigen::Map<const Eigen::VectorXd>(hi.data(), nz_);
  force_scale_ = std::max(1.0, sc.object.mass * sc.gravity.head(sc.dimension).norm());
  const std::size_t k = req_.fixed.size() + req_.free.size();
  contacts_.resize(k);
  add_pose_constraints("pose");
  for (std::size_t p = 0; p < req_.also_feasible_at.size(); ++p)
    add_pose_constraints("also_feasible_at[" + std::to_string(p) + "]");
  for (std::size_t i = 0; i < disk_.size(); ++i)
    if (disk_[i]) names_.push_back("disk domain of free contact " + std::to_string(i));
  nc_ = static_cast<int>(names_.size());
}

void ContactProblem::add_pose_constraints(const std::string& where) {
  const FeasibilityOptions& fo = req_.feasibility;
  names_.push_back(where + ": holding margin");
  if (fo.check_force_closure) names_.push_back(where + ": force closure epsilon");
  if (fo.check_collisions) names_.push_back(where + ": link clearance");
  const std::size_t k = req_.fixed.size() + req_.free.size();
  for (std::size_t i = 0; i < k; ++i) {
    const int fi = i < req_.fixed.size() ? req_.fixed[i].finger : req_.free[i - req_.fixed.size()].finger;
    if (fi < 0 || fi >= static_cast<int>(scene_.fingers.size())) throw std::invalid_argument("bad finger index");
    const Finger& f = scene_.fingers[static_cast<std::size_t>(fi)];
    for (std::size_t j = 0; j < f.joint_limits.size(); ++j) {
      names_.push_back(where + ": " + f.name + " q" + std::to_string(j + 1) + " lower limit");
      names_.push_back(where + ": " + f.name + " q" + std::to_string(j + 1) + " upper limit");
    }
    for (std::size_t j = 0; j < f.torque_limits.size(); ++j) {
      names_.push_back(where + ": " + f.name + " tau" + std::to_string(j + 1) + " upper limit");
      names_.push_back(where + ": " + f.name + " tau" + std::to_string(j + 1) + " lower limit");
    }
    if (scene_.dimension == 2) {
      names_.push_back(where + ": " + f.name + " reach (outer)");
      names_.push_back(where + ": " + f.name + " reach (inner)");
    }
  }
}

void ContactProblem::decode(const Eigen::Ref<const Eigen::VectorXd>& z, std::vector<Contact>& contacts,
                            Pose& pose) const {
  const std::size_t nf = req_.fixed.size();
  contacts.resize(nf + req_.free.size());
  for (std::size_t i = 0; i < nf; ++i) contacts[i] = req_.fixed[i];
  for (std::size_t i = 0; i < req_.free.size(); ++i) {
    Contact& c = contacts[nf + i];
    c.finger = req_.free[i].finger;
    const int o = offset_[i];
    if (planar_) {
      const BoundaryPoint b = planar_->eval(z[o]);
      c.p_OC = Vec3(b.p.x(), b.p.y(), 0.0);
    } else {
      c.p_OC = spatial_->eval(faces_[i], z[o], z[o + 1]).p;
    }
  }
  pose = req_.pose;
  int o = nz_ - static_cast<int>(req_.free_pose.size());
  if (scene_.dimension == 2) {
    Eigen::Vector3d x(pose.position.x(), pose.position.y(), pose.phi);
    for (const FreePoseComponent& p : req_.free_pose) x[p.index] = z[o++];
    pose = Pose::planar(x[0], x[1], x[2]);
  } else {
    Eigen::VectorXd dx = Eigen::VectorXd::Zero(6);
    for (const FreePoseComponent& p : req_.free_pose) {
      const double v = z[o++];
      if (p.index < 3)
        pose.position[p.index] = v;
      else
        dx[p.index] = v;  // rotation-vector offset from the request's orientation
    }
    if (dx.tail(3).squaredNorm() > 0.0) pose = pose.perturbed(dx, 3);
  }
}

bool ContactProblem::evaluate(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::VectorXd> sigma,
                              Eigen::Ref<Eigen::VectorXd> cons, Eigen::MatrixXd* U) {
  ++evaluations_;
  if (!z.allFinite()) return false;
  Pose pose;
  decode(z, contacts_, pose);
  const FeasibilityOptions& fo = req_.feasibility;
  static const Eigen::VectorXd kNoWeights;
  int ci = 0;
  for (std::size_t p = 0; p <= req_.also_feasible_at.size(); ++p) {
    const Pose& P = p == 0 ? pose : req_.also_feasible_at[p - 1];
    const GraspCheck r = checker_->check(P, contacts_, p == 0 ? req_.weights : kNoWeights, p == 0 ? fo : later_);
    if (!r.evaluable) return false;
    if (p == 0) {
      sigma = checker_->measure().sigma.head(ns_);
      if (U) *U = checker_->measure().U.topLeftCorner(ns_, ns_);
    }
    cons[ci++] = (r.holding_margin - fo.holding_margin) / force_scale_;
    if (fo.check_force_closure) cons[ci++] = r.epsilon - fo.min_epsilon;
    // Clearance far from any contact does not matter; capping keeps the value finite.
    if (fo.check_collisions) cons[ci++] = std::min(r.clearance, kClearanceCap) - fo.min_clearance;
    for (std::size_t i = 0; i < contacts_.size(); ++i) {
      const Finger& f = scene_.fingers[static_cast<std::size_t>(contacts_[i].finger)];
      const auto row = static_cast<Eigen::Index>(i);
      for (std::size_t j = 0; j < f.joint_limits.size(); ++j) {
        const double q = r.q(row, static_cast<Eigen::Index>(j));
        cons[ci++] = q - f.joint_limits[j].lo;
        cons[ci++] = f.joint_limits[j].hi - q;
      }
      for (std::size_t j = 0; j < f.torque_limits.size(); ++j) {
        const double tau = r.tau[static_cast<Eigen::Index>(scene_.dimension * i + j)];
        const double lim = f.torque_limits[j];
        cons[ci++] = (lim - tau) / lim;
        cons[ci++] = (lim + tau) / lim;
      }
      if (scene_.dimension == 2) {
        const Vec3 tip = P.position + contact_offset(scene_, P, contacts_[i].p_OC);
        const double d = (tip.head<2>() - f.base).norm();
        const double l1 = f.planar_links[0].length, l2 = f.planar_links[1].length;
        cons[ci++] = l1 + l2 - d - kReachMargin;
        cons[ci++] = d - std::abs(l1 - l2) - kReachMargin;
      }
    }
  }
  for (std::size_t i = 0; i < disk_.size(); ++i) {
    if (!disk_[i]) continue;
    const double r = hi_[offset_[i]];
    const double u = z[offset_[i]], v = z[offset_[i] + 1];
    cons[ci++] = (r * r - u * u - v * v) / (r * r);
  }
  if (!sigma.allFinite() || !cons.allFinite()) return false;
  if ((cons.array() >= 0.0).all() && sigma[0] > 0.0) {
    const double mu = sigma[ns_ - 1] / sigma[0];
    if (mu > best_mu_) {
      best_mu_ = mu;
      best_z_ = z;
    }
  }
  return true;
}

std::vector<int> branch_permutation(const Eigen::MatrixXd& U0, const Eigen::MatrixXd& V) {
  const Eigen::Index n = U0.cols();
  const Eigen::MatrixXd overlap = (U0.transpose() * V).cwiseAbs();
  std::vector<bool> row_done(static_cast<std::size_t>(n), false), col_done(static_cast<std::size_t>(n), false);
  std::vector<int> perm(static_cast<std::size_t>(n), 0);
  for (Eigen::Index step = 0; step < n; ++step) {
    double best = -1.0;
    Eigen::Index bi = 0, bj = 0;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j)
        if (!row_done[static_cast<std::size_t>(i)] && !col_done[static_cast<std::size_t>(j)] && overlap(i, j) > best) {
          best = overlap(i, j);
          bi = i;
          bj = j;
        }
    row_done[static_cast<std::size_t>(bi)] = col_done[static_cast<std::size_t>(bj)] = true;
    perm[static_cast<std::size_t>(bi)] = static_cast<int>(bj);
  }
  return perm;
}

namespace {
void match_branches(const Eigen::MatrixXd& U0, const Eigen::MatrixXd& V, Eigen::VectorXd& s) {
  const std::vector<int> perm = branch_permutation(U0, V);
  const Eigen::VectorXd in = s;
  for (std::size_t i = 0; i < perm.size(); ++i) s[static_cast<Eigen::Index>(i)] = in[perm[i]];
}
}  // namespace

bool ContactProblem::jacobian(const Eigen::Ref<const Eigen::VectorXd>& z, Eigen::Ref<Eigen::MatrixXd> d_sigma,
                              Eigen::Ref<Eigen::MatrixXd> d_cons, double step, Eigen::MatrixXd* U0_out) {
  Eigen::VectorXd zp = z, zm = z;
  Eigen::VectorXd sp(ns_), sm(ns_), cp(nc_), cm(nc_), s0(ns_), c0(nc_);
  Eigen::MatrixXd U0, Up, Um;
  if (!evaluate(z, s0, c0, &U0)) return false;
  if (U0_out) *U0_out = U0;
  for (int i = 0; i < nz_; ++i) {
    zp[i] = z[i] + step;
    zm[i] = z[i] - step;
    const bool okp = evaluate(zp, sp, cp, &Up);
    const bool okm = evaluate(zm, sm, cm, &Um);
    zp[i] = zm[i] = z[i];
    if (okp) match_branches(U0, Up, sp);
    if (okm) match_branches(U0, Um, sm);
    if (okp && okm) {
      d_sigma.col(i) = (sp - sm) / (2.0 * step);
      d_cons.col(i) = (cp - cm) / (2.0 * step);
    } else if (okp) {
      d_sigma.col(i) = (sp - s0) / step;
      d_cons.col(i) = (cp - c0) / step;
    } else if (okm) {
      d_sigma.col(i) = (s0 - sm) / step;
      d_cons.col(i) = (c0 - cm) / step;
    } else {
      return false;
    }
  }
  return d_sigma.allFinite() && d_cons.allFinite();
}

GraspCheck ContactProblem::check(const Eigen::Ref<const Eigen::VectorXd>& z) {
  Pose pose;
  decode(z, contacts_, pose);
  return checker_->check(pose, contacts_, req_.weights, req_.feasibility);
}

std::string ContactProblem::face_name(int i) const {
  const int f = faces_[static_cast<std::size_t>(i)];
  if (planar_) return planar_->faces()[static_cast<std::size_t>(f)].name;
  return spatial_->faces()[static_cast<std::size_t>(f)].name;
}

// ---------------------------------------------------------------------------------------------
// The epigraph TNLP (header comment): x = [z; t], minimise -t.

namespace {

using Ipopt::Index;
using Ipopt::Number;

class EpigraphNlp : public Ipopt::TNLP {
 public:
  EpigraphNlp(ContactProblem& problem, const Eigen::VectorXd& z0, const Eigen::VectorXd& lo,
              const Eigen::VectorXd& hi, double t0, double sigma_ref)
      : p_(problem), z0_(z0), lo_(lo), hi_(hi), t0_(t0), sigma_ref_(sigma_ref), nz_(problem.num_vars()),
        ns_(problem.num_sigma()), nc_(problem.num_constraints()) {
    for (int i = 0; i < ns_; ++i)
      for (int j = 0; j < ns_; ++j)
        if (i != j) pairs_.emplace_back(i, j);
    sig_.resize(ns_);
    cons_.resize(nc_);
    dsig_.resize(ns_, nz_);
    dcons_.resize(nc_, nz_);
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& style) override {
    n = nz_ + 1;
    m = static_cast<Index>(pairs_.size()) + nc_;
    nnz_jac_g = n * m;
    nnz_h_lag = n * (n + 1) / 2;
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    for (int i = 0; i < nz_; ++i) {
      x_l[i] = lo_[i];
      x_u[i] = hi_[i];
    }
    x_l[n - 1] = 0.0;
    x_u[n - 1] = 1.0;
    for (Index i = 0; i < m; ++i) {
      g_l[i] = 0.0;
      g_u[i] = 2e19;  // above nlp_upper_bound_inf (1e19): no upper bound
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number*, Number*, Index,
                          bool init_lambda, Number*) override {
    if (!init_x || init_z || init_lambda) return false;
    for (int i = 0; i < nz_; ++i) x[i] = z0_[i];
    x[n - 1] = t0_;
    return true;
  }

  bool eval_f(Index n, const Number* x, bool, Number& obj) override {
    obj = -x[n - 1];
    return true;
  }

  bool eval_grad_f(Index n, const Number*, bool, Number* grad) override {
    std::fill(grad, grad + n, 0.0);
    grad[n - 1] = -1.0;
    return true;
  }

  bool eval_g(Index n, const Number* x, bool new_x, Index, Number* g) override {
    if (!values(x, new_x)) return false;
    const double t = x[n - 1];
    Index r = 0;
    for (const auto& [i, j] : pairs_) g[r++] = (sig_[i] - t * sig_[j]) / sigma_ref_;
    for (int c = 0; c < nc_; ++c) g[r++] = cons_[c];
    return true;
  }

  bool eval_jac_g(Index n, const Number* x, bool new_x, Index m, Index, Index* iRow, Index* jCol,
                  Number* values_out) override {
    if (values_out == nullptr) {
      Index k = 0;
      for (Index r = 0; r < m; ++r)
        for (Index c = 0; c < n; ++c) {
          iRow[k] = r;
          jCol[k] = c;
          ++k;
        }
      return true;
    }
    if (!values(x, new_x)) return false;
    if (!have_jac_) {
      Eigen::Map<const Eigen::VectorXd> z(x, nz_);
      if (!p_.jacobian(z, dsig_, dcons_, kFdStep, &U0_)) return false;
      have_jac_ = true;
    }
    const double t = x[n - 1];
    Index k = 0;
    for (const auto& [i, j] : pairs_) {
      for (int c = 0; c < nz_; ++c) values_out[k++] = (dsig_(i, c) - t * dsig_(j, c)) / sigma_ref_;
      values_out[k++] = -sig_[j] / sigma_ref_;
    }
    for (int r = 0; r < nc_; ++r) {
      for (int c = 0; c < nz_; ++c) values_out[k++] = dcons_(r, c);
      values_out[k++] = 0.0;
    }
    return true;
  }

  // Hessian of the Lagrangian. The objective -t is linear; the pair constraints are bilinear in
  // (sigma(z), t); so H_zz = Hessian of phi(z) = w_s . sigma(z) + w_c . c(z) with the
  // multiplier weights w, by forward differences (step kHessianStep) of the branch-matched
  // central-difference gradient, H_tz = -sum lambda_ij dsigma_j / sigma_ref, H_tt = 0.
  bool eval_h(Index n, const Number* x, bool new_x, Number, Index m, const Number* lambda, bool,
              Index nele, Index* iRow, Index* jCol, Number* values_out) override {
    if (values_out == nullptr) {
      Index k = 0;
      for (Index r = 0; r < n; ++r)
        for (Index c = 0; c <= r; ++c) {
          iRow[k] = r;
          jCol[k] = c;
          ++k;
        }
      return k == nele;
    }
    if (!values(x, new_x)) return false;
    Eigen::Map<const Eigen::VectorXd> z(x, nz_);
    if (!have_jac_ || U0_.size() == 0) {
      if (!p_.jacobian(z, dsig_, dcons_, kFdStep, &U0_)) return false;
      have_jac_ = true;
    }
    const double t = x[n - 1];
    Eigen::VectorXd ws = Eigen::VectorXd::Zero(ns_);
    Eigen::VectorXd wt = Eigen::VectorXd::Zero(ns_);  // d^2 L / dt dsigma
    Index r = 0;
    for (const auto& [i, j] : pairs_) {
      ws[i] += lambda[r] / sigma_ref_;
      ws[j] -= lambda[r] * t / sigma_ref_;
      wt[j] -= lambda[r] / sigma_ref_;
      ++r;
    }
    const Eigen::VectorXd wc = Eigen::Map<const Eigen::VectorXd>(lambda + r, nc_);
    (void)m;
    const Eigen::VectorXd g0 = dsig_.transpose() * ws + dcons_.transpose() * wc;
    Eigen::MatrixXd H(nz_, nz_);
    Eigen::MatrixXd Ds(ns_, nz_), Dc(nc_, nz_), Ui, Dsp(ns_, nz_);
    for (int i = 0; i < nz_; ++i) {
      Eigen::VectorXd zi = z;
      zi[i] += kHessianStep;
      if (!p_.jacobian(zi, Ds, Dc, kFdStep, &Ui)) return false;
      const std::vector<int> perm = branch_permutation(U0_, Ui);
      for (int b = 0; b < ns_; ++b) Dsp.row(b) = Ds.row(perm[static_cast<std::size_t>(b)]);
      H.col(i) = (Dsp.transpose() * ws + Dc.transpose() * wc - g0) / kHessianStep;
    }
    const Eigen::MatrixXd Hs = 0.5 * (H + H.transpose());
    const Eigen::VectorXd htz = dsig_.transpose() * wt;
    Index k = 0;
    for (Index a = 0; a < n; ++a)
      for (Index c = 0; c <= a; ++c) {
        if (a < nz_) values_out[k] = Hs(a, c);
        else if (c < nz_) values_out[k] = htz[c];
        else values_out[k] = 0.0;
        ++k;
      }
    return Hs.allFinite() && htz.allFinite();
  }

  void finalize_solution(Ipopt::SolverReturn, Index, const Number* x, const Number*, const Number*, Index,
                         const Number*, const Number*, Number, const Ipopt::IpoptData*,
                         Ipopt::IpoptCalculatedQuantities*) override {
    z_final_ = Eigen::Map<const Eigen::VectorXd>(x, nz_);
  }

  const Eigen::VectorXd& z_final() const { return z_final_; }

 private:
  // Evaluates sigma and c at x's z (cached while x does not change).
  bool values(const Number* x, bool new_x) {
    Eigen::Map<const Eigen::VectorXd> z(x, nz_);
    if (new_x || !have_val_ || zc_.size() != nz_ || zc_ != z) {
      zc_ = z;
      have_jac_ = false;
      U0_.resize(0, 0);
      have_val_ = p_.evaluate(z, sig_, cons_);
      ok_ = have_val_;
    }
    return ok_;
  }

  ContactProblem& p_;
  Eigen::VectorXd z0_, lo_, hi_;
  double t0_, sigma_ref_;
  int nz_, ns_, nc_;
  std::vector<std::pair<int, int>> pairs_;
  Eigen::VectorXd zc_, sig_, cons_, z_final_;
  Eigen::MatrixXd dsig_, dcons_, U0_;
  bool have_val_ = false, have_jac_ = false, ok_ = false;
};

std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}

const char* ipopt_status_name(Ipopt::ApplicationReturnStatus s) {
  using namespace Ipopt;
  switch (s) {
    case Solve_Succeeded: return "Solve_Succeeded";
    case Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Diverging_Iterates: return "Diverging_Iterates";
    case User_Requested_Stop: return "User_Requested_Stop";
    case Feasible_Point_Found: return "Feasible_Point_Found";
    case Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Restoration_Failed: return "Restoration_Failed";
    case Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Invalid_Option: return "Invalid_Option";
    case Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Unrecoverable_Exception: return "Unrecoverable_Exception";
    case NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Insufficient_Memory: return "Insufficient_Memory";
    case Internal_Error: return "Internal_Error";
  }
  return "Unknown_Status";
}

// Statuses after which the final point is a usable local result (feasibility re-checked anyway).
bool ipopt_succeeded(Ipopt::ApplicationReturnStatus s) {
  using namespace Ipopt;
  return s == Solve_Succeeded || s == Solved_To_Acceptable_Level || s == Feasible_Point_Found ||
         s == Search_Direction_Becomes_Too_Small || s == Maximum_Iterations_Exceeded ||
         s == Maximum_CpuTime_Exceeded;
}

std::vector<std::string> face_names(const Scene& scene) { return face_names(scene.object.shape, scene.dimension); }

// Radical-inverse (Halton) coordinate for high-dimensional sampling.
double halton(int index, int base) {
  double f = 1.0, r = 0.0;
  for (int i = index; i > 0; i /= base) {
    f /= base;
    r += f * (i % base);
  }
  return r;
}

struct Sample {
  int problem = 0;
  Eigen::VectorXd z;
  double mu = 0.0;
  double violation = 0.0;  // sum of negative parts of c
  bool feasible = false;
};

OptimizeResult invalid(const std::string& message) {
  OptimizeResult r;
  r.status = OptimizeStatus::InvalidRequest;
  r.message = message;
  return r;
}

}  // namespace

OptimizeResult optimize_contacts(const OptimizeRequest& request) {
  if (request.scene == nullptr) return invalid("no scene");
  const Scene& scene = *request.scene;
  if (request.weights.size() != scene.pose_dim())
    return invalid("weights: expected " + std::to_string(scene.pose_dim()) + " values");
  if (request.fixed.size() + request.free.size() < 1 ||
      request.fixed.size() + request.free.size() > static_cast<std::size_t>(kMaxContacts))
    return invalid("expected 1 to " + std::to_string(kMaxContacts) + " contacts");
  std::vector<bool> used(scene.fingers.size(), false);
  auto use = [&](int f) {
    if (f < 0 || f >= static_cast<int>(scene.fingers.size()) || used[static_cast<std::size_t>(f)]) return false;
    used[static_cast<std::size_t>(f)] = true;
    return true;
  };
  for (const Contact& c : request.fixed)
    if (!use(c.finger)) return invalid("fixed contact names an unknown or repeated finger");
  for (const FreeContact& c : request.free)
    if (!use(c.finger)) return invalid("free contact names an unknown or repeated finger");
  for (const FreePoseComponent& p : request.free_pose)
    if (p.index < 0 || p.index >= scene.pose_dim() || !(p.lo < p.hi))
      return invalid("free pose component " + std::to_string(p.index) + ": bad index or bounds");

  // Face combinations.
  std::vector<std::string> names;
  try {
    names = face_names(scene);
  } catch (const std::exception& e) {
    return invalid(std::string("object shape: ") + e.what());
  }
  std::vector<std::vector<int>> options;
  for (const FreeContact& c : request.free) {
    std::vector<int> idx;
    if (c.faces.empty()) {
      for (std::size_t i = 0; i < names.size(); ++i) idx.push_back(static_cast<int>(i));
    } else {
      for (const std::string& f : c.faces) {
        const auto it = std::find(names.begin(), names.end(), f);
        if (it == names.end()) return invalid("unknown face \"" + f + "\"");
        idx.push_back(static_cast<int>(it - names.begin()));
      }
    }
    options.push_back(idx);
  }
  std::vector<std::vector<int>> combos{{}};
  for (const auto& opt : options) {
    std::vector<std::vector<int>> next;
    for (const auto& c : combos)
      for (int f : opt) {
        auto d = c;
        d.push_back(f);
        next.push_back(d);
      }
    combos.swap(next);
    if (combos.size() > 4096) return invalid("too many face combinations (restrict the faces)");
  }
  std::vector<std::unique_ptr<ContactProblem>> problems;
  try {
    for (const auto& c : combos) problems.push_back(std::make_unique<ContactProblem>(request, c));
  } catch (const std::exception& e) {
    return invalid(e.what());
  }
  const int nz = problems.front()->num_vars();
  const int ns = problems.front()->num_sigma();
  const int nc = problems.front()->num_constraints();

  OptimizeResult result;
  auto total_evaluations = [&] {
    int e = 0;
    for (const auto& p : problems) e += p->evaluations();
    return e;
  };

  // Coarse sampling (cell centres of a grid, or Halton points when the grid would be too big).
  std::vector<Sample> samples;
  Eigen::VectorXd sig(ns), cons(nc);
  const double per_combo = std::max(1.0, double(kSampleBudget) / double(combos.size()));
  int k = request.samples_per_variable;
  if (k <= 0) k = std::clamp(static_cast<int>(std::lround(std::pow(per_combo, 1.0 / std::max(nz, 1)))), 3, 9);
  const double grid_size = std::pow(double(k), double(nz));
  const bool use_grid = grid_size * double(combos.size()) <= 4.0 * kSampleBudget || request.samples_per_variable > 0;
  const int count = nz == 0 ? 1 : use_grid ? static_cast<int>(grid_size) : std::max(4, static_cast<int>(per_combo));
  static const int kPrimes[] = {2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53, 59, 61};
  for (std::size_t pi = 0; pi < problems.size(); ++pi) {
    ContactProblem& p = *problems[pi];
    for (int s = 0; s < count; ++s) {
      Eigen::VectorXd z(nz);
      int rest = s;
      for (int d = 0; d < nz; ++d) {
        double u;
        if (use_grid) {
          u = (rest % k + 0.5) / k;
          rest /= k;
        } else {
          u = halton(s + 1, kPrimes[d % 18]);
        }
        z[d] = p.lower()[d] + u * (p.upper()[d] - p.lower()[d]);
      }
      if (!p.evaluate(z, sig, cons)) continue;
      Sample smp;
      smp.problem = static_cast<int>(pi);
      smp.z = z;
      smp.mu = sig[0] > 0.0 ? sig[ns - 1] / sig[0] : 0.0;
      smp.violation = (-cons.array()).max(0.0).sum();
      smp.feasible = smp.violation == 0.0;
      samples.push_back(std::move(smp));
    }
  }
  result.samples = total_evaluations();

  // Starts: best feasible samples that are not grid neighbours of a chosen one; else the least
  // infeasible ones.
  const int want = request.starts > 0 ? request.starts : nz <= 1 ? 1 : kDefaultStarts;
  std::sort(samples.begin(), samples.end(), [](const Sample& a, const Sample& b) {
    if (a.feasible != b.feasible) return a.feasible;
    return a.feasible ? a.mu > b.mu : a.violation < b.violation;
  });
  std::vector<const Sample*> starts;
  for (const Sample& s : samples) {
    if (static_cast<int>(starts.size()) >= want) break;
    bool distinct = true;
    for (const Sample* c : starts) {
      if (c->problem != s.problem) continue;
      const ContactProblem& p = *problems[static_cast<std::size_t>(s.problem)];
      const Eigen::ArrayXd d = (c->z - s.z).array().abs() / (p.upper() - p.lower()).array();
      if ((d <= 1.01 / k).all()) distinct = false;
    }
    if (distinct) starts.push_back(&s);
  }

  // Ipopt from each start (serialised).
  std::vector<std::string> statuses;
  int failures = 0;
  std::string best_status;
  double best_before = -1.0;
  if (request.polish && nz > 0 && !starts.empty()) {
    std::lock_guard<std::mutex> lock(ipopt_mutex());
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    app->Options()->SetIntegerValue("print_level", std::clamp(request.print_level, 0, 12));
    app->Options()->SetStringValue("sb", "yes");
    app->Options()->SetStringValue("hessian_approximation", request.exact_hessian ? "exact" : "limited-memory");
    app->Options()->SetIntegerValue("max_iter", std::max(1, request.max_iterations));
    app->Options()->SetNumericValue("tol", 1e-7);
    // MUMPS' default work space (1000 % extra) is allocated and freed at every factorisation;
    // for these tiny KKT systems that page-faulting dominated the solve time.
    app->Options()->SetIntegerValue("mumps_mem_percent", 5);
    // Near a (near-)crossing of singular values the quasi-Newton iterates oscillate at the 1e-6
    // level without meeting tol; the acceptable test stops there once the objective has stopped
    // changing (the best feasible point seen is returned anyway, so nothing is lost).
    app->Options()->SetNumericValue("acceptable_tol", 1e-1);
    app->Options()->SetNumericValue("acceptable_constr_viol_tol", 1e-6);
    app->Options()->SetNumericValue("acceptable_obj_change_tol", 1e-6);
    app->Options()->SetIntegerValue("acceptable_iter", 4);
    app->Options()->SetStringValue("mu_strategy", "adaptive");
    std::string log_path;
    if (request.derivative_test) {
      char tmpl[] = "/tmp/regrasp_derivative_test_XXXXXX";
      const int fd = mkstemp(tmpl);
      if (fd >= 0) close(fd);
      log_path = tmpl;
      app->Options()->SetStringValue("derivative_test", "first-order");
      app->Options()->SetStringValue("output_file", log_path);
      app->Options()->SetIntegerValue("file_print_level", 4);
    }
    if (app->Initialize() != Ipopt::Solve_Succeeded) return invalid("Ipopt failed to initialise");
    for (std::size_t si = 0; si < starts.size(); ++si) {
      const Sample& s = *starts[si];
      ContactProblem& p = *problems[static_cast<std::size_t>(s.problem)];
      // Local box of kTrustCells grid cells around the start (clipped to the global bounds): it
      // keeps the quasi-Newton iterates in the start's basin. A result on the local box (not on
      // a global bound) recentres the box and solves again, up to kRecentres times.
      const Eigen::VectorXd cell = (p.upper() - p.lower()) / double(k);
      Eigen::VectorXd centre = s.z;
      const double before = p.best_mu();
      Ipopt::ApplicationReturnStatus st = Ipopt::Internal_Error;
      for (int round = 0; round <= kRecentres; ++round) {
        if (!p.evaluate(centre, sig, cons)) break;
        const Eigen::VectorXd lo = (centre - kTrustCells * cell).cwiseMax(p.lower());
        const Eigen::VectorXd hi = (centre + kTrustCells * cell).cwiseMin(p.upper());
        const double t0 = 0.9 * (sig[ns - 1] / sig[0]);
        Ipopt::SmartPtr<EpigraphNlp> nlp = new EpigraphNlp(p, centre, lo, hi, t0, sig[0]);
        st = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(nlp));
        if (!ipopt_succeeded(st) || nlp->z_final().size() != nz) break;
        const Eigen::VectorXd& zf = nlp->z_final();
        const double tol = 1e-6;
        bool on_local_box = false;
        for (int d = 0; d < nz; ++d)
          if ((zf[d] - lo[d] < tol * cell[d] && lo[d] > p.lower()[d]) ||
              (hi[d] - zf[d] < tol * cell[d] && hi[d] < p.upper()[d]))
            on_local_box = true;
        if (!on_local_box) break;
        centre = zf;
      }
      statuses.push_back(ipopt_status_name(st));
      if (!ipopt_succeeded(st)) ++failures;
      if (p.best_mu() > before && p.best_mu() > best_before) {
        best_before = p.best_mu();
        best_status = ipopt_status_name(st);
      }
      ++result.starts_used;
      if (request.derivative_test && si == 0) {
        app->Options()->SetStringValue("derivative_test", "none");
        app->Options()->SetStringValue("output_file", "");
        std::ifstream in(log_path);
        std::stringstream text;
        text << in.rdbuf();
        std::remove(log_path.c_str());
        int flagged = 0;
        std::string line;
        std::istringstream lines(text.str());
        std::string kept;
        bool in_check = false;
        while (std::getline(lines, line)) {
          if (line.find("Starting derivative checker") != std::string::npos) in_check = true;
          if (!in_check) continue;
          if (!line.empty() && line[0] == '*') ++flagged;
          kept += line + "\n";
          if (line.find("derivative checker") != std::string::npos &&
              (line.find("No errors") != std::string::npos || line.find("detected") != std::string::npos))
            in_check = false;
        }
        result.derivative_test_output = kept;
        result.derivative_test_errors = kept.empty() ? -1 : flagged;
      }
    }
  }

  // Best feasible point over all evaluations, re-verified.
  int best = -1;
  for (std::size_t i = 0; i < problems.size(); ++i)
    if (problems[i]->best_z() && (best < 0 || problems[i]->best_mu() > problems[static_cast<std::size_t>(best)]->best_mu()))
      best = static_cast<int>(i);
  result.ipopt_status = best_status.empty() ? (statuses.empty() ? "not_run" : statuses.front()) : best_status;
  if (best >= 0) {
    ContactProblem& p = *problems[static_cast<std::size_t>(best)];
    const Eigen::VectorXd z = *p.best_z();
    result.check = p.check(z);
    p.decode(z, result.contacts, result.pose);
    result.mu_T = result.check.mu_T;
    for (std::size_t i = 0; i < request.free.size(); ++i) result.faces.push_back(p.face_name(static_cast<int>(i)));
    if (result.check.ok()) {
      result.status = OptimizeStatus::Solved;
    } else {
      result.status = OptimizeStatus::Infeasible;
      result.message = "best point fails the final check: " + result.check.message();
    }
  } else if (result.starts_used > 0 && failures == result.starts_used) {
    result.status = OptimizeStatus::IpoptFailure;
    result.message = "Ipopt failed on every start (" + statuses.front() + ") and no sample was feasible";
  } else {
    result.status = OptimizeStatus::Infeasible;
    if (samples.empty()) {
      result.message = "no sampled contact placement can be evaluated (unreachable or singular everywhere)";
    } else {
      // Name the constraint violated at the least infeasible sample.
      ContactProblem& p = *problems[static_cast<std::size_t>(samples.front().problem)];
      (void)p.evaluate(samples.front().z, sig, cons);
      Eigen::Index worst = 0;
      cons.minCoeff(&worst);
      result.message = "no feasible grasp found; at the least infeasible sample the most violated constraint is " +
                       p.constraint_names()[static_cast<std::size_t>(worst)];
      const GraspCheck c = p.check(samples.front().z);
      if (!c.ok()) result.message += " (" + c.message() + ")";
    }
  }
  result.evaluations = total_evaluations();
  return result;
}

}  // namespace regrasp::planner
