// NearestNeighborsLinearOnce (planner/nearest_neighbors_internal.hpp) against OMPL's own
// NearestNeighborsLinear: the same neighbours in the same order, for k-nearest and radius
// queries, on data with many equal distances (where a different sort would reorder ties), and
// each element's distance computed once per query.
#include "planner/nearest_neighbors_internal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <random>
#include <vector>

namespace {

using regrasp::planner::NearestNeighborsLinearOnce;

TEST(NearestNeighbors, SameNeighboursInTheSameOrderAsOmplsLinearStructure) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> value(0, 40);
  // Elements are indices into `points`; the distance is coarse (integers), so ties are common,
  // and asymmetric, as the sequence space's is.
  std::vector<int> points(300);
  for (int& p : points) p = value(rng);
  long calls = 0;
  const auto dist = [&](const int& a, const int& b) {
    ++calls;
    const int d = points[static_cast<std::size_t>(a)] - points[static_cast<std::size_t>(b)];
    return d >= 0 ? static_cast<double>(d) : 0.5 - d;
  };
  for (const std::size_t n : {0u, 1u, 2u, 7u, 64u, 299u}) {
    ompl::NearestNeighborsLinear<int> reference;
    NearestNeighborsLinearOnce<int> once;
    reference.setDistanceFunction(dist);
    once.setDistanceFunction(dist);
    for (std::size_t i = 0; i < n; ++i) {
      reference.add(static_cast<int>(i));
      once.add(static_cast<int>(i));
    }
    const int query = 299;
    for (const std::size_t k : {1u, 3u, 10u, 500u}) {
      std::vector<int> a, b;
      reference.nearestK(query, k, a);
      calls = 0;
      once.nearestK(query, k, b);
      EXPECT_EQ(a, b) << "n " << n << ", k " << k;
      EXPECT_EQ(calls, static_cast<long>(n < 2 ? 0 : n)) << "n " << n << ", k " << k;
    }
    for (const double r : {0.0, 2.0, 5.5, 100.0}) {
      std::vector<int> a, b;
      reference.nearestR(query, r, a);
      once.nearestR(query, r, b);
      EXPECT_EQ(a, b) << "n " << n << ", radius " << r;
    }
  }
}

}  // namespace
