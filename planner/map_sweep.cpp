// The pinch map sweep (map_sweep.hpp).
#include "planner/map_sweep.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace regrasp::planner {

void pinch_grasp(const Scene& scene, const MapSpec& spec, const Pose& pose, double y_t, double y_c,
                 std::vector<Contact>& contacts, Pose& cell_pose) {
  const double half_w = 0.5 * scene.object.shape.size.x();
  contacts.resize(2);
  contacts[0].finger = spec.left;
  contacts[0].p_OC = Vec3(-half_w, y_c, 0.0);
  contacts[1].finger = spec.right;
  contacts[1].p_OC = Vec3(half_w, y_c, 0.0);
  cell_pose = Pose::planar(pose.position.x(), y_t - y_c, pose.phi);
}

PinchMap sweep_pinch_map(const Scene& scene, const MapSpec& spec, const Pose& pose,
                         const Eigen::VectorXd& weights, const FeasibilityOptions& options) {
  if (scene.dimension != 2 || scene.object.shape.type != ShapeType::Box)
    throw std::invalid_argument("the pinch map needs a planar scene with a box object");
  const int nf = static_cast<int>(scene.fingers.size());
  if (spec.left < 0 || spec.right < 0 || spec.left >= nf || spec.right >= nf || spec.left == spec.right)
    throw std::invalid_argument("the pinch map needs two different fingers");
  if (spec.y_t.count < 1 || spec.y_c.count < 1) throw std::invalid_argument("empty map axis");
  const auto t0 = std::chrono::steady_clock::now();
  PinchMap m;
  m.y_t = spec.y_t;
  m.y_c = spec.y_c;
  const std::size_t cells = static_cast<std::size_t>(spec.y_t.count) * static_cast<std::size_t>(spec.y_c.count);
  m.mu_T.assign(cells, 0.0);
  m.evaluable.assign(cells, 0);
  m.feasible.assign(cells, 0);
  m.failure.assign(cells, GraspFailure::None);
  int threads = spec.threads > 0 ? spec.threads : static_cast<int>(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, spec.y_c.count);
  m.threads = threads;

  // Thread t takes a contiguous block of y_c columns, so that neighbouring cells (which share
  // cache lines in the result vectors) are written by the same thread.
  auto work = [&](int t) {
    GraspChecker checker(scene);
    std::vector<Contact> contacts;
    Pose cell;
    const int j0 = static_cast<int>(static_cast<long>(spec.y_c.count) * t / threads);
    const int j1 = static_cast<int>(static_cast<long>(spec.y_c.count) * (t + 1) / threads);
    for (int j = j0; j < j1; ++j) {
      ContactConditions cache;  // per y_c column: holding and closure do not depend on y_t
      for (int i = 0; i < spec.y_t.count; ++i) {
        pinch_grasp(scene, spec, pose, spec.y_t.at(i), spec.y_c.at(j), contacts, cell);
        const GraspCheck r = checker.check(cell, contacts, weights, options, &cache);
        const std::size_t c = m.index(i, j);
        m.failure[c] = r.failure;
        if (!r.evaluable) continue;
        m.evaluable[c] = 1;
        m.mu_T[c] = r.mu_T;
        m.feasible[c] = r.ok() ? 1 : 0;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();

  for (std::size_t c = 0; c < cells; ++c)
    if (m.feasible[c] && (m.best < 0 || m.mu_T[c] > m.mu_T[static_cast<std::size_t>(m.best)])) m.best = static_cast<int>(c);
  m.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return m;
}

}  // namespace regrasp::planner
