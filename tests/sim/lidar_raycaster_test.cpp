#include "ecml/sim/lidar_raycaster.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "sim_worlds.h"

namespace ecml::sim {
namespace {

using testing::AddBox;
using testing::FlatWorld;

LidarOptions Exact() {
  LidarOptions o;
  o.range_noise_m = 0;
  o.dropout = 0;
  return o;
}

/// The sensor 1.73 m above the centre of a flat 200 m x 200 m world, facing `heading_rad`.
SensorPose Centre(const World& world, double heading_rad) {
  const EastNorth c = world.ToCrs({world.width() / 2.0, world.height() / 2.0});
  return SensorOnGround(world, c, heading_rad, 1.73);
}

TEST(LidarRaycaster, BoxBuildingAtTheRightRangeBearingAndHeight) {
  World world = FlatWorld(400, 400);
  const EastNorth c = world.ToCrs({200, 200});
  // A 12 m tall block whose near wall is 20 m east and 10 m north of the sensor... seen from a
  // vehicle heading north-east (45 deg): wall at bearing -(45 - atan2(10, 20)) from forward.
  AddBox(world, c.easting + 20, c.northing + 5, c.easting + 30, c.northing + 15, 12.0);
  LidarOptions o = Exact();
  o.max_elevation_deg = 40;  // see the whole wall up to the roof edge
  o.min_elevation_deg = -20;
  o.beams = 121;
  o.azimuth_step_deg = 0.25;
  const double heading = DegToRad(45);
  const PointCloud cloud = LidarRaycaster(o).Scan(world, SensorOnGround(world, c, heading, 1.73), 1);
  ASSERT_FALSE(cloud.empty());
  double nearest = 1e9, top = -1e9;
  int above_ground = 0;
  for (const Point& p : cloud.points) {
    if (p.z < -1.6) continue;  // the ground is at -1.73
    ++above_ground;
    // back to world-aligned offsets (flat ground: roll = pitch = 0)
    const double e = std::cos(heading) * p.x - std::sin(heading) * p.y;
    const double n = std::sin(heading) * p.x + std::cos(heading) * p.y;
    EXPECT_GE(e, 19.9) << "a point off the building at e=" << e << " n=" << n << " z=" << p.z;
    EXPECT_LE(e, 30.6);
    EXPECT_GE(n, 4.4);
    EXPECT_LE(n, 15.6);
    nearest = std::min(nearest, static_cast<double>(std::hypot(p.x, p.y)));
    top = std::max(top, static_cast<double>(p.z));
    EXPECT_NEAR(p.intensity, 0.6f, 1e-6);
  }
  EXPECT_GT(above_ground, 200);
  // Closest wall point: the wall's nearest corner at (20, 5) -> 20.6 m, grid-quantised to 0.5 m.
  EXPECT_NEAR(nearest, std::hypot(20.0, 5.0), 0.5);
  EXPECT_NEAR(top, 12.0 - 1.73, 0.3);
  // The bearing of the wall's centre (20 m east, 10 m north) relative to the heading.
  const double want_bearing = std::atan2(10.0, 20.0) - heading;
  int near_bearing = 0;
  for (const Point& p : cloud.points)
    if (p.z > 0 && std::abs(std::remainder(std::atan2(p.y, p.x) - want_bearing, 2 * kPi)) < DegToRad(0.3)) {
      ++near_bearing;
      EXPECT_NEAR(std::hypot(p.x, p.y), std::hypot(20.0, 10.0), 0.6);
    }
  EXPECT_GT(near_bearing, 5);
}

TEST(LidarRaycaster, LowBoxTopSeenFromAboveAtItsHeight) {
  World world = FlatWorld(400, 400);
  const EastNorth c = world.ToCrs({200, 200});
  AddBox(world, c.easting - 2, c.northing - 12, c.easting + 2, c.northing - 8, 1.0);  // 10 m south
  const PointCloud cloud = LidarRaycaster(Exact()).Scan(world, Centre(world, 0.0), 1);
  int on_top = 0;
  for (const Point& p : cloud.points) {
    if (p.z < -1.6) continue;
    EXPECT_LE(p.z, 1.0 - 1.73 + 1e-3) << p.x << " " << p.y;
    if (std::abs(p.z - (1.0 - 1.73)) < 1e-3) {
      ++on_top;
      EXPECT_NEAR(p.y, -10.0, 2.6);  // vehicle faces east: south = -y (right)
      EXPECT_NEAR(p.x, 0.0, 2.6);
    }
  }
  EXPECT_GT(on_top, 20);
}

/// Reference: march each ray in 1 mm steps and stop at the first sample inside a column.
double BruteRange(const World& world, const SensorPose& pose, double az, double el, double max_range) {
  const double dx = std::cos(el) * std::cos(az + pose.yaw_rad), dy = std::cos(el) * std::sin(az + pose.yaw_rad);
  const double dz = std::sin(el);
  for (double t = 0.001; t < max_range; t += 0.001) {
    const PixelXY p = world.ToCell({pose.position.easting + t * dx, pose.position.northing + t * dy});
    const int col = static_cast<int>(std::floor(p.x)), row = static_cast<int>(std::floor(p.y));
    if (!world.Contains(col, row)) return -1;
    if (pose.up_m + t * dz <= world.dsm.at(0, row, col)) return t;
  }
  return -1;
}

TEST(LidarRaycaster, GridMarchMatchesBruteForceWithOcclusion) {
  World world = FlatWorld(160, 160);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(5, 75), size(1, 6), height(0.3, 9);
  const EastNorth o = world.ToCrs({0, 160});
  for (int i = 0; i < 25; ++i) {
    const double e = o.easting + pos(rng), n = o.northing + pos(rng);
    AddBox(world, e, n, e + size(rng), n + size(rng), height(rng));
  }
  LidarOptions opt = Exact();
  opt.beams = 9;
  opt.max_elevation_deg = 4;
  opt.min_elevation_deg = -12;
  opt.azimuth_step_deg = 7.5;
  opt.min_range_m = 0;
  opt.max_range_m = 60;
  SensorPose pose;
  pose.position = world.ToCrs({80.3, 79.6});
  pose.up_m = 101.73;
  pose.yaw_rad = 0.3;
  world.dsm.at(0, 79, 80) = 100.0f;  // the sensor's own cell is free
  const PointCloud cloud = LidarRaycaster(opt).Scan(world, pose, 3);
  std::size_t k = 0;
  int hits = 0;
  for (int a = 0; a < 48; ++a)
    for (int b = 0; b < 9; ++b) {
      const double az = DegToRad(a * 7.5), el = DegToRad(4 - 2.0 * b);
      const double want = BruteRange(world, pose, az, el, opt.max_range_m);
      if (want < 0) continue;
      ASSERT_LT(k, cloud.size());
      const Point& p = cloud.points[k++];
      EXPECT_NEAR(std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z), want, 0.003) << "az " << a * 7.5 << " el " << 4 - 2.0 * b;
      EXPECT_NEAR(std::atan2(p.y, p.x), std::remainder(az, 2 * kPi), 1e-4);
      ++hits;
    }
  EXPECT_EQ(k, cloud.size());
  EXPECT_GT(hits, 200);
}

TEST(LidarRaycaster, WaterGivesNoReturnAndDropoutThinsTheScan) {
  World world = FlatWorld(400, 400);
  world.density = Image(1, 400, 400, 3.0f);
  for (int r = 0; r < 400; ++r)
    for (int c = 0; c < 200; ++c) world.density.at(0, r, c) = 0;  // western half is a lake
  LidarOptions o = Exact();
  const PointCloud full = LidarRaycaster(o).Scan(world, Centre(world, 0.0), 5);
  for (const Point& p : full.points) EXPECT_GT(p.x, -0.26) << "a return from the water";
  o.dropout = 0.25;
  const PointCloud thin = LidarRaycaster(o).Scan(world, Centre(world, 0.0), 5);
  EXPECT_NEAR(static_cast<double>(thin.size()) / full.size(), 0.75, 0.02);
}

TEST(LidarRaycaster, NoiseIsSeededAndRangeLimited) {
  World world = FlatWorld(800, 800);
  LidarOptions o;
  o.max_range_m = 50;
  const LidarRaycaster lidar(o);
  const PointCloud a = lidar.Scan(world, Centre(world, 1.0), 11), b = lidar.Scan(world, Centre(world, 1.0), 11);
  const PointCloud c = lidar.Scan(world, Centre(world, 1.0), 12);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) ASSERT_EQ(a.points[i].x, b.points[i].x);
  bool differs = c.size() != a.size();
  for (std::size_t i = 0; !differs && i < a.size(); ++i) differs = a.points[i].x != c.points[i].x;
  EXPECT_TRUE(differs);
  for (const Point& p : a.points) {
    EXPECT_LE(std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z), 50.1);
    EXPECT_NEAR(p.z, -1.73, 0.1);  // flat ground only
  }
}

TEST(LidarRaycaster, RejectsBadOptions) {
  LidarOptions o;
  o.beams = 0;
  EXPECT_THROW(
      {
        try {
          LidarRaycaster{o};
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("lidar: beams must be at least 1"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  o = {};
  o.dropout = 1.5;
  EXPECT_THROW(LidarRaycaster{o}, Error);
  o = {};
  o.azimuth_step_deg = 0;
  EXPECT_THROW(LidarRaycaster{o}, Error);
}

}  // namespace
}  // namespace ecml::sim
