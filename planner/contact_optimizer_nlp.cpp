// The Ipopt side of the contact optimiser (planner/contact_optimizer.hpp, "Smooth epigraph
// form"): the epigraph TNLP over x = [z; t], maximise t subject to (sigma_i(z) - t sigma_j(z)) /
// sigma_ref >= 0 for all i != j and the feasibility constraints c(z) >= 0 of
// planner/optimizer_problem.hpp, with its finite-difference Hessian; the Ipopt options, one solve
// from a start, the global Ipopt mutex and the return statuses' names.
#include "planner/contact_optimizer_internal.hpp"

#include <coin/IpTNLP.hpp>

#include <algorithm>
#include <unistd.h>

namespace regrasp::planner::optimizer_internal {

// ---------------------------------------------------------------------------------------------
// The epigraph TNLP (header comment): x = [z; t], minimise -t.

namespace {

constexpr double kHessianStep = 1e-4;  // forward step on the FD gradient (m or rad)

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

}  // namespace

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

std::string configure_ipopt(Ipopt::IpoptApplication& app, const OptimizeRequest& request) {
  app.Options()->SetIntegerValue("print_level", std::clamp(request.print_level, 0, 12));
  app.Options()->SetStringValue("sb", "yes");
  app.Options()->SetStringValue("hessian_approximation", request.exact_hessian ? "exact" : "limited-memory");
  app.Options()->SetIntegerValue("max_iter", std::max(1, request.max_iterations));
  app.Options()->SetNumericValue("tol", 1e-7);
  // MUMPS' default work space (1000 % extra) is allocated and freed at every factorisation;
  // for these tiny KKT systems that page-faulting dominated the solve time.
  app.Options()->SetIntegerValue("mumps_mem_percent", 5);
  // Near a (near-)crossing of singular values the quasi-Newton iterates oscillate at the 1e-6
  // level without meeting tol; the acceptable test stops there once the objective has stopped
  // changing (the best feasible point seen is returned anyway, so nothing is lost).
  app.Options()->SetNumericValue("acceptable_tol", 1e-1);
  app.Options()->SetNumericValue("acceptable_constr_viol_tol", 1e-6);
  app.Options()->SetNumericValue("acceptable_obj_change_tol", 1e-6);
  app.Options()->SetIntegerValue("acceptable_iter", 4);
  app.Options()->SetStringValue("mu_strategy", "adaptive");
  std::string log_path;
  if (request.derivative_test) {
    char tmpl[] = "/tmp/regrasp_derivative_test_XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd >= 0) close(fd);
    log_path = tmpl;
    app.Options()->SetStringValue("derivative_test", "first-order");
    app.Options()->SetStringValue("output_file", log_path);
    app.Options()->SetIntegerValue("file_print_level", 4);
  }
  return log_path;
}

Ipopt::ApplicationReturnStatus solve_epigraph(Ipopt::IpoptApplication& app, ContactProblem& problem,
                                              const Eigen::VectorXd& z0, const Eigen::VectorXd& lo,
                                              const Eigen::VectorXd& hi, double t0, double sigma_ref,
                                              Eigen::VectorXd& z_final) {
  Ipopt::SmartPtr<EpigraphNlp> nlp = new EpigraphNlp(problem, z0, lo, hi, t0, sigma_ref);
  const Ipopt::ApplicationReturnStatus st = app.OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(nlp));
  z_final = nlp->z_final();
  return st;
}

}  // namespace regrasp::planner::optimizer_internal
