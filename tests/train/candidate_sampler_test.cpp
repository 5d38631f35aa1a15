#include "ecml/train/candidate_sampler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <set>

#include "ecml/core/error.h"

namespace ecml::train {
namespace {

geo::SatelliteMap MakeMap(int w, int h) {
  Image rgb(3, h, w, 0.5f);
  return geo::SatelliteMap::FromImage(rgb, 1.83, geo::GeoTransform::NorthUp(500000, 4000000, 1.83), "EPSG:32610");
}

TEST(CandidateSampler, DenseGridIsCentredOnTheTruthAndRandomTilesAreFar) {
  const auto map = MakeMap(300, 260);
  const CandidateSampler sampler({64, 16, 330, 40});
  std::mt19937_64 rng(42);
  const CandidateSet set = sampler.Sample(map, 120, 110, rng);
  EXPECT_EQ(set.window_px, 96);
  ASSERT_EQ(set.dense_count(), 1089);
  // Row-major (dy, dx) from -16 to 16: first, centre and last tiles.
  EXPECT_EQ(set.dense(0).cx, 104);
  EXPECT_EQ(set.dense(0).cy, 94);
  EXPECT_EQ(set.dense(544).cx, 120);
  EXPECT_EQ(set.dense(544).cy, 110);
  EXPECT_EQ(set.dense(1088).cx, 136);
  EXPECT_EQ(set.dense(1088).cy, 126);
  std::set<std::pair<int, int>> unique;
  for (int i = 0; i < set.dense_count(); ++i) {
    const auto c = set.dense(i);
    EXPECT_LE(std::max(std::abs(c.cx - 120), std::abs(c.cy - 110)), 16);
    EXPECT_TRUE(map.TileFits(c.cx, c.cy, 64));
    unique.insert({c.cx, c.cy});
  }
  EXPECT_EQ(unique.size(), 1089u);
  ASSERT_EQ(set.random.size(), 330u);
  for (const auto& c : set.random) {
    EXPECT_GE(std::max(std::abs(c.cx - 120), std::abs(c.cy - 110)), 40);
    EXPECT_TRUE(map.TileFits(c.cx, c.cy, 64)) << c.cx << ", " << c.cy;
  }
}

TEST(CandidateSampler, SeededAndSpread) {
  const auto map = MakeMap(400, 400);
  const CandidateSampler sampler({64, 4, 200, 32});
  std::mt19937_64 a(7), b(7);
  const auto sa = sampler.Sample(map, 200, 200, a), sb = sampler.Sample(map, 200, 200, b);
  int min_x = 1 << 30, max_x = 0;
  for (std::size_t i = 0; i < sa.random.size(); ++i) {
    EXPECT_EQ(sa.random[i].cx, sb.random[i].cx);
    EXPECT_EQ(sa.random[i].cy, sb.random[i].cy);
    min_x = std::min(min_x, sa.random[i].cx);
    max_x = std::max(max_x, sa.random[i].cx);
  }
  // Uniform over the centres that fit (32 .. 368): the spread covers most of it.
  EXPECT_LT(min_x, 60);
  EXPECT_GT(max_x, 340);
}

TEST(CandidateSampler, WindowOutsideTheMapIsAnError) {
  const auto map = MakeMap(200, 200);
  const CandidateSampler sampler({64, 16, 10, 32});
  std::mt19937_64 rng(1);
  try {
    sampler.Sample(map, 40, 100, rng);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("96-px window"), std::string::npos) << e.what();
  }
  // A map with no room for far tiles.
  const auto small = MakeMap(100, 100);
  const CandidateSampler far({64, 2, 5, 60});
  EXPECT_THROW(far.Sample(small, 50, 50, rng), Error);
}

}  // namespace
TEST(CandidateSampler, OnRouteTilesComeFromOtherFramesFarFromTheTruth) {
  const auto map = MakeMap(400, 400);
  const CandidateSampler sampler({64, 4, 10, 32, 50});
  // A route: a near frame (must be skipped), two far ones and one whose tile leaves the map.
  const std::vector<CandidateSet::Centre> route{{205, 200}, {300, 100}, {80, 350}, {10, 10}};
  std::mt19937_64 rng(3);
  const CandidateSet set = sampler.Sample(map, 200, 200, rng, &route);
  ASSERT_EQ(set.random.size(), 60u);
  std::set<std::pair<int, int>> seen;
  for (std::size_t i = 10; i < set.random.size(); ++i) seen.insert({set.random[i].cx, set.random[i].cy});
  EXPECT_EQ(seen, (std::set<std::pair<int, int>>{{300, 100}, {80, 350}}));
  // No eligible route frame: the on-route tiles are drawn like random ones, still far.
  const std::vector<CandidateSet::Centre> near{{201, 199}};
  const CandidateSet fallback = sampler.Sample(map, 200, 200, rng, &near);
  ASSERT_EQ(fallback.random.size(), 60u);
  for (const auto& c : fallback.random) EXPECT_GE(std::max(std::abs(c.cx - 200), std::abs(c.cy - 200)), 32);
  // Without a route the count is the same.
  EXPECT_EQ(sampler.Sample(map, 200, 200, rng).random.size(), 60u);
}

}  // namespace ecml::train
