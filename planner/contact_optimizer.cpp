// The contact optimiser: epigraph TNLP plus multistart (design in contact_optimizer.hpp). This
// file is the multistart: the request's checks, the face combinations, the coarse sampling (grid
// cell centres or Halton points), the choice of starts and the Ipopt solves in local boxes
// around them (recentred up to kRecentres times). The problem, mu_T = sigma_n / sigma_1 of N_T
// (eq. (19) of core/MODEL.md) with the feasibility constraints, is in
// contact_optimizer_problem.cpp, the TNLP in contact_optimizer_nlp.cpp, the result in
// contact_optimizer_result.cpp (planner/contact_optimizer_internal.hpp).
#include "planner/contact_optimizer.hpp"

#include "planner/contact_optimizer_internal.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>

namespace regrasp::planner {

using namespace optimizer_internal;

namespace {
constexpr double kTrustCells = 1.5;    // half-width of the local box, in sampling cells
constexpr int kRecentres = 3;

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
  IpoptRuns runs;
  if (request.polish && nz > 0 && !starts.empty()) {
    std::lock_guard<std::mutex> lock(ipopt_mutex());
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    const std::string log_path = configure_ipopt(*app, request);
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
        Eigen::VectorXd zf;
        st = solve_epigraph(*app, p, centre, lo, hi, t0, sig[0], zf);
        if (!ipopt_succeeded(st) || zf.size() != nz) break;
        const double tol = 1e-6;
        bool on_local_box = false;
        for (int d = 0; d < nz; ++d)
          if ((zf[d] - lo[d] < tol * cell[d] && lo[d] > p.lower()[d]) ||
              (hi[d] - zf[d] < tol * cell[d] && hi[d] < p.upper()[d]))
            on_local_box = true;
        if (!on_local_box) break;
        centre = zf;
      }
      runs.statuses.push_back(ipopt_status_name(st));
      if (!ipopt_succeeded(st)) ++runs.failures;
      if (p.best_mu() > before && p.best_mu() > runs.best_before) {
        runs.best_before = p.best_mu();
        runs.best_status = ipopt_status_name(st);
      }
      ++result.starts_used;
      if (request.derivative_test && si == 0) {
        app->Options()->SetStringValue("derivative_test", "none");
        app->Options()->SetStringValue("output_file", "");
        read_derivative_test(log_path, result);
      }
    }
  }

  finish_result(request, problems, samples, runs, sig, cons, result);
  result.evaluations = total_evaluations();
  return result;
}

}  // namespace regrasp::planner
