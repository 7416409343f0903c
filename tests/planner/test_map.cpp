// The peg-in-hole pinch map (paper section IV-A, Fig. 5(a)): the paper's qualitative findings.
#include "planner/map_sweep.hpp"

#include <gtest/gtest.h>

namespace regrasp::planner {
namespace {

struct PegMap : ::testing::Test {
  static OptimizeFile file;
  static PinchMap map;
  static void SetUpTestSuite() {
    file = read_optimize_file(std::string(REGRASP_SOURCE_DIR) + "/tasks/peg_in_hole.json");
    map = sweep_pinch_map(file.scene, file.map, file.request.pose, file.request.weights, file.request.feasibility);
  }
  // mu_T of the cell nearest to (y_t, y_c).
  static double at(double y_t, double y_c) {
    const auto near = [](const MapAxis& a, double v) {
      return static_cast<int>(std::lround((v - a.lo) / (a.hi - a.lo) * (a.count - 1)));
    };
    const std::size_t c = map.index(near(map.y_t, y_t), near(map.y_c, y_c));
    EXPECT_TRUE(map.evaluable[c]);
    return map.mu_T[c];
  }
};
OptimizeFile PegMap::file;
PinchMap PegMap::map;

TEST_F(PegMap, DefaultIs200By200WithAFeasibleOptimum) {
  EXPECT_EQ(map.y_t.count, 200);
  EXPECT_EQ(map.y_c.count, 200);
  ASSERT_GE(map.best, 0);
  EXPECT_TRUE(map.feasible[static_cast<std::size_t>(map.best)]);
  for (std::size_t c = 0; c < map.mu_T.size(); ++c) {
    ASSERT_TRUE(std::isfinite(map.mu_T[c]));
    if (!map.evaluable[c]) EXPECT_EQ(map.mu_T[c], 0.0);
    if (map.feasible[c]) EXPECT_TRUE(map.evaluable[c]);
  }
}

TEST_F(PegMap, MatchesModelMdReferenceCell) {
  // The reference (y_t, y_c) = (1.5, 0.5) is not on the grid; evaluate the cell's grasp directly
  // and check that the map's neighbourhood brackets it (mu_T is continuous there).
  std::vector<Contact> contacts;
  Pose pose;
  pinch_grasp(file.scene, file.map, file.request.pose, 1.5, 0.5, contacts, pose);
  MeasureWorkspace ws;
  ASSERT_TRUE(evaluate_measure(file.scene, Grasp{pose, contacts}, file.scene.weights, ws).ok());
  EXPECT_NEAR(ws.mu_T, 0.0975538, 5e-7);
  EXPECT_NEAR(at(1.5, 0.5), 0.0975538, 0.005);  // one grid cell away: |grad mu_T| * 0.01 m
}

TEST_F(PegMap, MeasureRisesWithFingertipHeight) {
  // Paper: "the higher the height y_t of the finger tip is, the larger the value of mu_T".
  // Row means over y_c rise from y_t = 0.4 to 1.6 (past that the collapse towards y_t = 2 pulls
  // the mean of the lower contacts down); row maxima rise from y_t = 1 to 1.83 (below
  // that the map has a small local hump near y_c = 0, y_t = 0.4, which the paper's coarser
  // description does not mention, so the maxima are not compared there).
  auto row = [](int i, bool max) {
    double m = 0.0;
    int n = 0;
    for (int j = 0; j < map.y_c.count; ++j)
      if (map.evaluable[map.index(i, j)]) {
        const double v = map.mu_T[map.index(i, j)];
        m = max ? std::max(m, v) : m + v;
        ++n;
      }
    return max || n == 0 ? m : m / n;
  };
  const int r04 = 22, r10 = 88, r16 = 155, r18 = 180;  // y_t = 0.4, 1.0, 1.6, 1.83
  EXPECT_LT(row(r04, false), row(r10, false));
  EXPECT_LT(row(r10, false), row(r16, false));
  EXPECT_LT(row(r10, true), row(r16, true));
  EXPECT_LT(row(r16, true), row(r18, true));
  // The optimum is at a stretched, but not fully stretched, finger.
  const int bi = map.best / map.y_c.count;
  EXPECT_GT(map.y_t.at(bi), 1.7);
  EXPECT_LT(map.y_t.at(bi), 1.98);
}

TEST_F(PegMap, MeasureCollapsesNearTheStretchedSingularity) {
  // Paper: mu_T "becomes lower drastically around y_t = 2". The last evaluable rows before
  // y_t = l1 + l2 = 2 fall to a small fraction of the optimum, and y_t = 2 is singular.
  const double best = map.mu_T[static_cast<std::size_t>(map.best)];
  for (double y_c : {-0.5, 0.0, 0.5, 0.9}) EXPECT_LT(at(1.99, y_c), 0.35 * best) << "y_c " << y_c;
  const int last = map.y_t.count - 1;
  EXPECT_DOUBLE_EQ(map.y_t.at(last), 2.0);
  for (int j = 0; j < map.y_c.count; j += 37) {
    EXPECT_FALSE(map.evaluable[map.index(last, j)]);
    EXPECT_EQ(map.failure[map.index(last, j)], GraspFailure::Singular);
  }
}

TEST_F(PegMap, ContactsAboveTheMassCentreBeatContactsBelow) {
  // Paper: "the grasp of which contact points locate upper than the object's mass center can
  // come to be more optimal". Mirror pairs (y_c, -y_c) at the tall heights where the optimum is.
  int above_wins = 0, pairs = 0;
  for (double y_t : {1.6, 1.7, 1.8, 1.85})
    for (double y_c : {0.3, 0.5, 0.7, 0.9}) {
      ++pairs;
      if (at(y_t, y_c) > at(y_t, -y_c)) ++above_wins;
    }
  EXPECT_EQ(above_wins, pairs);
  const int bj = map.best % map.y_c.count;
  EXPECT_GT(map.y_c.at(bj), 0.0);
}

TEST_F(PegMap, ThreadCountDoesNotChangeTheMap) {
  MapSpec spec = file.map;
  spec.y_t.count = spec.y_c.count = 23;
  spec.threads = 1;
  const PinchMap one = sweep_pinch_map(file.scene, spec, file.request.pose, file.request.weights, file.request.feasibility);
  spec.threads = 3;
  const PinchMap three = sweep_pinch_map(file.scene, spec, file.request.pose, file.request.weights, file.request.feasibility);
  EXPECT_EQ(one.mu_T, three.mu_T);
  EXPECT_EQ(one.feasible, three.feasible);
  EXPECT_EQ(one.best, three.best);
}

}  // namespace
}  // namespace regrasp::planner
