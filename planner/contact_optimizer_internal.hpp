// Internals of the contact optimiser (planner/contact_optimizer.hpp), shared by its sources and
// not installed (it includes Ipopt's headers, which no public header does):
//
//   contact_optimizer.cpp          optimize_contacts: the request's checks, the face
//                                  combinations, the coarse sampling, the starts, the multistart
//                                  of Ipopt solves with their local boxes
//   contact_optimizer_problem.cpp  ContactProblem (planner/optimizer_problem.hpp): z, sigma(z),
//                                  c(z) and their Jacobian
//   contact_optimizer_nlp.cpp      the epigraph TNLP, Ipopt's options and one solve, the statuses
//   contact_optimizer_result.cpp   the result: status names, the derivative checker's report, the
//                                  best point re-verified or the cause of failure
#pragma once

#include "planner/optimizer_problem.hpp"

#include <coin/IpIpoptApplication.hpp>

#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace regrasp::planner::optimizer_internal {

// Ipopt solves are serialised (the header comment: MUMPS is not thread-safe).
std::mutex& ipopt_mutex();

const char* ipopt_status_name(Ipopt::ApplicationReturnStatus s);

// Statuses after which the final point is a usable local result (feasibility re-checked anyway).
bool ipopt_succeeded(Ipopt::ApplicationReturnStatus s);

// Sets the optimiser's Ipopt options on `app` (before Initialize); with request.derivative_test
// also the derivative checker, writing to a temporary file whose path is returned (else "").
std::string configure_ipopt(Ipopt::IpoptApplication& app, const OptimizeRequest& request);

// One Ipopt solve of the epigraph TNLP of `problem` from z0 in the box [lo, hi] with t = t0 and
// the pair constraints scaled by sigma_ref; z_final receives the final z (empty when Ipopt set
// none).
Ipopt::ApplicationReturnStatus solve_epigraph(Ipopt::IpoptApplication& app, ContactProblem& problem,
                                              const Eigen::VectorXd& z0, const Eigen::VectorXd& lo,
                                              const Eigen::VectorXd& hi, double t0, double sigma_ref,
                                              Eigen::VectorXd& z_final);

struct Sample {
  int problem = 0;
  Eigen::VectorXd z;
  double mu = 0.0;
  double violation = 0.0;  // sum of negative parts of c
  bool feasible = false;
};

// What the Ipopt starts returned.
struct IpoptRuns {
  std::vector<std::string> statuses;  // per start
  int failures = 0;
  std::string best_status;            // of the start that improved the best point most
  double best_before = -1.0;
};

OptimizeResult invalid(const std::string& message);

// The derivative checker's part of Ipopt's output file at log_path (removed) into
// result.derivative_test_output, and the number of entries it flagged.
void read_derivative_test(const std::string& log_path, OptimizeResult& result);

// The result from the best feasible point over all evaluations, re-verified, or the cause of
// failure (samples sorted, least infeasible first; sig, cons: scratch of the problems' sizes).
void finish_result(const OptimizeRequest& request, const std::vector<std::unique_ptr<ContactProblem>>& problems,
                   const std::vector<Sample>& samples, const IpoptRuns& runs, Eigen::VectorXd& sig,
                   Eigen::VectorXd& cons, OptimizeResult& result);

}  // namespace regrasp::planner::optimizer_internal
