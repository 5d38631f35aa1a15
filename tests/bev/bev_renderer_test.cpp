#include "ecml/bev/bev_renderer.h"

#include <cmath>
#include <random>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "testing.h"

namespace ecml::bev {
namespace {

PointCloud Cloud(std::initializer_list<Point> pts) {
  PointCloud c;
  c.points = pts;
  return c;
}

int CountOn(const Image& im, int ch = 0) {
  int n = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) n += im.at(ch, y, x) > 0;
  return n;
}

TEST(BevRenderer, PlacesAPointByHeadingEastAndNorth) {
  BevRenderer r;  // 64 px, 1.83 m/px, occupancy above the sensor
  const auto cloud = Cloud({{10.0f, 0.0f, 1.0f, 0.0f}});
  // Heading 0 = facing east: 10 m ahead is 10 m east -> column 32 + 10/1.83 = 37.46.
  Image east = r.Render(cloud, 0.0);
  EXPECT_EQ(east.at(0, 32, 37), 1.0f);
  EXPECT_EQ(CountOn(east), 1);
  // Heading 90 deg = facing north: 10 m ahead is up in the image (row 32 - 5.46 = 26.5).
  Image north = r.Render(cloud, DegToRad(90));
  EXPECT_EQ(north.at(0, 26, 32), 1.0f);
  // A point to the left (+y) while facing east is north of the vehicle.
  Image left = r.Render(Cloud({{0.0f, 10.0f, 1.0f, 0.0f}}), 0.0);
  EXPECT_EQ(left.at(0, 26, 32), 1.0f);
}

TEST(BevRenderer, KeepsOnlyPointsAboveTheSensorByDefault) {
  BevRenderer r;
  Image im = r.Render(Cloud({{5, 0, 0.5f, 0}, {0, 5, -0.5f, 0}, {-5, 0, 0.0f, 0}}), 0.0);
  EXPECT_EQ(CountOn(im), 1);  // z = 0 is not above (paper: z > 0)
}

TEST(BevRenderer, RotatingThePointsEqualsRenderingWithTheHeading) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> xy(-55.f, 55.f), z(0.01f, 5.f);
  PointCloud cloud;
  for (int i = 0; i < 3000; ++i) cloud.points.push_back({xy(rng), xy(rng), z(rng), 0});
  BevRenderer r;
  for (double deg : {17.0, -93.0, 181.5}) {
    const double h = DegToRad(deg);
    PointCloud rotated = cloud;  // rotate into the map frame by hand, then render facing east
    for (auto& p : rotated.points) {
      const double e = std::cos(h) * p.x - std::sin(h) * p.y, n = std::sin(h) * p.x + std::cos(h) * p.y;
      p.x = static_cast<float>(e);
      p.y = static_cast<float>(n);
    }
    Image a = r.Render(cloud, h), b = r.Render(rotated, 0.0);
    int differ = 0;
    for (std::size_t i = 0; i < a.data.size(); ++i) differ += a.data[i] != b.data[i];
    // float rounding of the hand rotation may move a point lying on a pixel border
    EXPECT_LE(differ, 3) << deg;
  }
}

TEST(BevRenderer, QuarterTurnRotatesTheImageExactly) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> cell(-30, 29);
  PointCloud cloud;  // points at pixel centres so no point sits on a border
  for (int i = 0; i < 500; ++i)
    cloud.points.push_back({static_cast<float>((cell(rng) + 0.5) * 1.83), static_cast<float>((cell(rng) + 0.5) * 1.83), 1.0f, 0});
  BevRenderer r;
  Image a = r.Render(cloud, 0.0), b = r.Render(cloud, DegToRad(90));
  // A quarter turn counter-clockwise maps pixel (row, col) to (d-1-col, row).
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) ASSERT_EQ(a.at(0, y, x), b.at(0, 63 - x, y)) << y << "," << x;
}

TEST(BevRenderer, ChannelsCarryHeightIntensityAndDensity) {
  BevOptions o;
  o.channels = {BevChannel::kOccupancy, BevChannel::kMaxHeight, BevChannel::kIntensity, BevChannel::kDensity};
  o.intensity_scale = 100.0;
  BevRenderer r(o);
  Image im = r.Render(Cloud({{0.5f, 0.5f, 2.0f, 20.0f}, {0.6f, 0.6f, 4.0f, 60.0f}}), 0.0);
  EXPECT_EQ(im.channels, 4);
  EXPECT_FLOAT_EQ(im.at(0, 31, 32), 1.0f);
  EXPECT_FLOAT_EQ(im.at(1, 31, 32), 0.4f);  // 4 m / 10 m
  EXPECT_FLOAT_EQ(im.at(2, 31, 32), 0.4f);  // mean 40 / 100
  EXPECT_NEAR(im.at(3, 31, 32), std::log1p(2.0) / std::log1p(16.0), 1e-6);
}

TEST(BevRenderer, GroundPlaneReferenceFollowsASlope) {
  // Ground sloping up to the east (5 %), 1.73 m below the sensor; a 1 m post 20 m east.
  PointCloud cloud;
  for (int i = -25; i <= 25; ++i)
    for (int j = -25; j <= 25; ++j)
      cloud.points.push_back({float(i), float(j), static_cast<float>(-1.73 + 0.05 * i), 0});
  cloud.points.push_back({20.0f, 0.0f, static_cast<float>(-1.73 + 1.0 + 0.05 * 20), 0});
  const GroundPlane g = EstimateGroundPlane(cloud);
  EXPECT_NEAR(g.a, 0.05, 1e-3);
  EXPECT_NEAR(g.c, -1.73, 1e-3);
  BevOptions o;
  o.height_reference = HeightReference::kGroundPlane;
  o.min_height_m = 0.5;
  Image im = BevRenderer(o).Render(cloud, 0.0);
  EXPECT_EQ(CountOn(im), 1);  // only the post; sloping ground above z = 0 is not an obstacle
  EXPECT_EQ(im.at(0, 32, 42), 1.0f);
}

TEST(BevRenderer, NoPointsAboveTheThresholdIsAClearError) {
  BevRenderer r;
  try {
    r.Render(Cloud({{1, 1, -1, 0}}), 0.0);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no points above the height threshold"), std::string::npos);
  }
  BevOptions bad;
  bad.size_px = 0;
  EXPECT_THROW(BevRenderer{bad}, Error);
  EXPECT_THROW(ParseBevChannel("colour"), Error);
}

}  // namespace
}  // namespace ecml::bev
