#include "ecml/search/pose_grid.h"

#include <gtest/gtest.h>

#include <set>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

// A tile centred on corner c covers c - d/2 .. c - d/2 + d - 1 (SatelliteMap::Crop).
bool TileInside(int c, int d, int size) { return c - d / 2 >= 0 && c - d / 2 + d <= size; }

TEST(PoseGrid, PositionsAreExactlyTheCentresWhereTheTileFits) {
  for (int d : {1, 4, 7, 16}) {
    const int w = 37, h = 23;
    const PoseGrid grid(w, h, d, HeadingRange{30.0, 10.0});
    for (int x = -5; x < w + 5; ++x)
      for (int y = -5; y < h + 5; ++y)
        EXPECT_EQ(grid.ContainsPosition(x, y), TileInside(x, d, w) && TileInside(y, d, h))
            << "d " << d << " x " << x << " y " << y;
    EXPECT_EQ(grid.num_x(), w - d + 1);
    EXPECT_EQ(grid.num_y(), h - d + 1);
  }
}

TEST(PoseGrid, HeadingsArePriorPlusMinusToleranceAtOneDegree) {
  const PoseGrid grid(100, 100, 64, HeadingRange{37.5, 10.0});
  EXPECT_FALSE(grid.circular());
  ASSERT_EQ(grid.num_headings(), 21);
  EXPECT_DOUBLE_EQ(grid.HeadingDeg(0), 27.5);
  EXPECT_DOUBLE_EQ(grid.HeadingDeg(grid.prior_index()), 37.5);
  EXPECT_DOUBLE_EQ(grid.HeadingDeg(20), 47.5);
  EXPECT_EQ(grid.WrapHeadingIndex(21), -1);
  EXPECT_EQ(grid.WrapHeadingIndex(-1), -1);
  EXPECT_EQ(grid.size(), 37u * 37u * 21u);
  EXPECT_EQ(PoseGrid(100, 100, 64, HeadingRange{0.0, 2.7}).num_headings(), 5);
  EXPECT_EQ(PoseGrid(100, 100, 64, HeadingRange{0.0, 0.0}).num_headings(), 1);
}

TEST(PoseGrid, FullCircleWithoutPriorWraps) {
  const PoseGrid grid(64, 64, 64, HeadingRange{std::nullopt, 10.0});
  EXPECT_TRUE(grid.circular());
  EXPECT_EQ(grid.num_headings(), 360);
  EXPECT_EQ(grid.size(), 360u);
  EXPECT_EQ(grid.WrapHeadingIndex(-1), 359);
  EXPECT_EQ(grid.WrapHeadingIndex(361), 1);
  EXPECT_EQ(grid.HeadingIndexDistance(1, 359), 2);
  // A tolerance of 180 or more is the full circle, starting at the prior.
  const PoseGrid wide(64, 64, 64, HeadingRange{90.0, 180.0});
  EXPECT_TRUE(wide.circular());
  EXPECT_DOUBLE_EQ(wide.HeadingDeg(0), 90.0);
}

TEST(PoseGrid, RegionOfInterestClipsTheCentres) {
  const PoseGrid grid(200, 150, 64, HeadingRange{0.0, 1.0}, RegionPx{10, 40, 90, 60});
  EXPECT_EQ(grid.x_min(), 32);
  EXPECT_EQ(grid.x_max(), 90);
  EXPECT_EQ(grid.y_min(), 40);
  EXPECT_EQ(grid.y_max(), 60);
}

TEST(PoseGrid, KeysAreUnique) {
  const PoseGrid grid(20, 18, 8, HeadingRange{std::nullopt, 0.0});
  std::set<std::uint64_t> keys;
  for (int h = 0; h < grid.num_headings(); ++h)
    for (int y = grid.y_min(); y <= grid.y_max(); ++y)
      for (int x = grid.x_min(); x <= grid.x_max(); ++x) keys.insert(grid.Key(x, y, h));
  EXPECT_EQ(keys.size(), grid.size());
}

TEST(PoseGrid, MapSmallerThanOneTileIsAnError) {
  try {
    PoseGrid(63, 100, 64, HeadingRange{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "map of 63 x 100 px is smaller than one 64 x 64 px tile");
  }
  EXPECT_NO_THROW(PoseGrid(64, 64, 64, HeadingRange{}));
}

TEST(PoseGrid, RegionOutsideTheMapIsAnError) {
  try {
    PoseGrid(100, 100, 64, HeadingRange{}, RegionPx{80, 0, 90, 99});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("holds no tile centre"), std::string::npos) << e.what();
  }
}

TEST(PoseGrid, NegativeToleranceIsAnError) {
  EXPECT_THROW(PoseGrid(100, 100, 64, HeadingRange{0.0, -1.0}), Error);
}

}  // namespace
}  // namespace ecml::search
