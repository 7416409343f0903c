// Evaluating mu_T in a loop allocates nothing (Model/Workspace split). This binary compiles the
// core with EIGEN_RUNTIME_NO_MALLOC (Eigen asserts on any heap allocation while it is disallowed;
// NDEBUG is undefined for this target so the assertion is live) and also counts every call of
// the global operator new, which catches std:: containers too.
#include "core/io/scene_io.hpp"
#include "core/measure.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t size) {
  ++g_allocations;
  if (void* p = std::malloc(size)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace regrasp {
namespace {

long allocations_during_evaluations(const char* file, int repetitions,
                                    MeasureScale scale = MeasureScale::Raw) {
  const io::GraspFile g = io::read_grasp_file(std::string(REGRASP_SOURCE_DIR) + "/" + file);
  MeasureWorkspace ws;
  EXPECT_TRUE(evaluate_measure(g.scene, g.grasp, g.scene.weights, ws, false, scale).ok());
  Grasp grasp = g.grasp;
  double sum = 0.0;
  const long before = g_allocations.load();
  Eigen::internal::set_is_malloc_allowed(false);
  for (int i = 0; i < repetitions; ++i) {
    grasp.pose.position.x() = g.grasp.pose.position.x() + 1e-4 * (i % 7);
    const EvalStatus st = evaluate_measure(g.scene, grasp, g.scene.weights, ws, /*warm=*/true, scale);
    sum += st.ok() ? ws.mu_T : 0.0;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  const long allocated = g_allocations.load() - before;
  EXPECT_GT(sum, 0.0);
  return allocated;
}

TEST(NoMalloc, PlanarMeasureLoopAllocatesNothing) {
  EXPECT_EQ(allocations_during_evaluations("tasks/peg_in_hole_grasp.json", 200), 0);
}

TEST(NoMalloc, SpatialMeasureLoopAllocatesNothing) {
  EXPECT_EQ(allocations_during_evaluations("tasks/nda_box_grasp.json", 200), 0);
}

TEST(NoMalloc, TimeNormalisedMeasureLoopAllocatesNothing) {
  EXPECT_EQ(allocations_during_evaluations("tasks/peg_in_hole_grasp.json", 200, MeasureScale::TimeNormalised), 0);
  EXPECT_EQ(allocations_during_evaluations("tasks/nda_box_grasp.json", 200, MeasureScale::TimeNormalised), 0);
}

TEST(NoMalloc, CounterSeesAllocations) {
  // The counter works: a std::vector growth is seen.
  const long before = g_allocations.load();
  std::vector<double>* v = new std::vector<double>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
}

}  // namespace
}  // namespace regrasp
