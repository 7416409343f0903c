// OMPL's linear nearest-neighbour structure, with each query's distances computed once.
//
// ompl::NearestNeighborsLinear sorts its elements with a comparator that calls the distance
// function on both sides of every comparison, about 2 n log k calls per k-nearest query. The
// sequence space's distance is not cheap (it asks the model whether one regrasp joins two
// grasps), and RRT* makes one such query per iteration, so the sorting cost a tenth of a grasp-
// size-3 search. This structure computes the n distances once, in element order, and then runs
// the same std::partial_sort (or std::sort) over (distance, element) pairs with a comparator on
// the distance alone. The comparisons see the same outcomes in the same order, so the results
// are the same elements in the same order as OMPL's (tests/planner/test_nearest_neighbors.cpp);
// only the order in which the distances are evaluated differs. With fewer than two elements no
// distance is computed, as in OMPL's; k = 0 (which RRT* never asks) returns no element at once.
// The scratch vector makes a query non-reentrant: one structure per planner, as RRT* uses it.
#pragma once

#include <ompl/datastructures/NearestNeighborsLinear.h>

#include <algorithm>
#include <cstddef>
#include <utility>
#include <vector>

namespace regrasp::planner {

template <typename T>
class NearestNeighborsLinearOnce : public ompl::NearestNeighborsLinear<T> {
 public:
  void nearestK(const T& data, std::size_t k, std::vector<T>& nbh) const override {
    const std::vector<T>& all = this->data_;
    if (k == 0) {
      nbh.clear();
      return;
    }
    if (all.size() < 2) {
      nbh = all;
      return;
    }
    std::vector<Entry>& d = scratch(data, all);
    if (d.size() > k) {
      std::partial_sort(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(k), d.end(), closer);
      d.resize(k);
    } else {
      std::sort(d.begin(), d.end(), closer);
    }
    take(d, nbh);
  }

  void nearestR(const T& data, double radius, std::vector<T>& nbh) const override {
    const std::vector<T>& all = this->data_;
    std::vector<Entry>& d = entries_;
    d.clear();
    for (const T& e : all) {
      const double r = this->distFun_(e, data);
      if (r <= radius) d.emplace_back(r, e);
    }
    std::sort(d.begin(), d.end(), closer);
    take(d, nbh);
  }

 private:
  using Entry = std::pair<double, T>;
  static bool closer(const Entry& a, const Entry& b) { return a.first < b.first; }

  std::vector<Entry>& scratch(const T& data, const std::vector<T>& all) const {
    entries_.clear();
    entries_.reserve(all.size());
    for (const T& e : all) entries_.emplace_back(this->distFun_(e, data), e);
    return entries_;
  }
  static void take(const std::vector<Entry>& d, std::vector<T>& nbh) {
    nbh.clear();
    nbh.reserve(d.size());
    for (const Entry& e : d) nbh.push_back(e.second);
  }

  mutable std::vector<Entry> entries_;
};

}  // namespace regrasp::planner
