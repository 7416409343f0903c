// The contact optimiser's result (planner/contact_optimizer.hpp, OptimizeResult): the status
// names, the invalid-request result, the report of Ipopt's derivative checker, and the result
// from the best feasible point (mu_T of eq. (19) of core/MODEL.md, re-verified with check_grasp,
// planner/grasp_check.hpp) or the cause of failure.
#include "planner/contact_optimizer_internal.hpp"

#include <cstdio>
#include <fstream>
#include <sstream>

namespace regrasp::planner {

const char* status_name(OptimizeStatus status) {
  switch (status) {
    case OptimizeStatus::Solved: return "solved";
    case OptimizeStatus::Infeasible: return "infeasible";
    case OptimizeStatus::IpoptFailure: return "ipopt_failure";
    case OptimizeStatus::InvalidRequest: return "invalid_request";
  }
  return "unknown";
}

namespace optimizer_internal {

OptimizeResult invalid(const std::string& message) {
  OptimizeResult r;
  r.status = OptimizeStatus::InvalidRequest;
  r.message = message;
  return r;
}

void read_derivative_test(const std::string& log_path, OptimizeResult& result) {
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

void finish_result(const OptimizeRequest& request, const std::vector<std::unique_ptr<ContactProblem>>& problems,
                   const std::vector<Sample>& samples, const IpoptRuns& runs, Eigen::VectorXd& sig,
                   Eigen::VectorXd& cons, OptimizeResult& result) {
  // Best feasible point over all evaluations, re-verified.
  int best = -1;
  for (std::size_t i = 0; i < problems.size(); ++i)
    if (problems[i]->best_z() && (best < 0 || problems[i]->best_mu() > problems[static_cast<std::size_t>(best)]->best_mu()))
      best = static_cast<int>(i);
  result.ipopt_status =
      runs.best_status.empty() ? (runs.statuses.empty() ? "not_run" : runs.statuses.front()) : runs.best_status;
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
  } else if (result.starts_used > 0 && runs.failures == result.starts_used) {
    result.status = OptimizeStatus::IpoptFailure;
    result.message = "Ipopt failed on every start (" + runs.statuses.front() + ") and no sample was feasible";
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
}

}  // namespace optimizer_internal
}  // namespace regrasp::planner
