// The scan's BEV rendered with the ground-truth pose lines up with the DSM's cells above the
// sensor; a wrong pose does not.
#include <gtest/gtest.h>

#include <cmath>

#include "ecml/bev/bev_renderer.h"
#include "ecml/sim/lidar_raycaster.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/route_planner.h"

namespace ecml::sim {
namespace {

/// The DSM seen like a BEV: pixel (row, col) of a d x d grid centred on `centre` (+x east,
/// +y south, mpp metres) is 1 when any DSM cell in it rises above `level_m`.
Image DsmBev(const World& world, EastNorth centre, int d, double mpp, double level_m) {
  Image out(1, d, d, 0.0f);
  for (int r = 0; r < world.height(); ++r)
    for (int c = 0; c < world.width(); ++c) {
      if (world.dsm.at(0, r, c) <= level_m) continue;
      const EastNorth en = world.ToCrs({c + 0.5, r + 0.5});
      const int col = static_cast<int>(std::floor(d / 2.0 + (en.easting - centre.easting) / mpp));
      const int row = static_cast<int>(std::floor(d / 2.0 - (en.northing - centre.northing) / mpp));
      if (col >= 0 && row >= 0 && col < d && row < d) out.at(0, row, col) = 1.0f;
    }
  return out;
}

/// Fraction of the BEV's occupied pixels that the reference has occupied (3 x 3 neighbourhood).
double Precision(const Image& bev, const Image& ref) {
  int on = 0, hit = 0;
  for (int r = 0; r < bev.height; ++r)
    for (int c = 0; c < bev.width; ++c) {
      if (bev.at(0, r, c) <= 0) continue;
      ++on;
      bool any = false;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          const int rr = r + dr, cc = c + dc;
          any |= rr >= 0 && cc >= 0 && rr < ref.height && cc < ref.width && ref.at(0, rr, cc) > 0;
        }
      hit += any;
    }
  return on ? static_cast<double>(hit) / on : 0.0;
}

TEST(BevOverlap, ScanBevLinesUpWithTheDsmAboveTheSensor) {
  ProceduralOptions po;
  po.kind = WorldKind::kSuburb;
  po.seed = 4;
  po.size_m = 400;
  const World world = GenerateProceduralWorld(po);
  RouteOptions ro;
  ro.min_leg_m = 80;
  ro.spacing_m = 25;
  const auto route = RoutePlanner(ro).Plan(world, 5, 2);
  LidarOptions lo;
  lo.azimuth_step_deg = 0.4;
  const LidarRaycaster lidar(lo);
  const bev::BevRenderer bev;  // the paper's: 64 x 64 at 1.83 m/px, points above the sensor
  double right_sum = 0, wrong_sum = 0;
  int frames = 0;
  for (const RoutePose& pose : route) {
    const SensorPose sensor = SensorOnGround(world, pose.position, pose.heading_rad, 1.73);
    const PointCloud cloud = lidar.Scan(world, sensor, 1);
    int above = 0;
    for (const Point& p : cloud.points) above += p.z > 0;
    if (above < 50) continue;  // nothing tall around this pose
    const Image image = bev.Render(cloud, pose.heading_rad);
    const Image ref = DsmBev(world, pose.position, 64, 1.83, sensor.up_m);
    const double right = Precision(image, ref);
    const Image wrong_image = bev.Render(cloud, pose.heading_rad + kPi / 2);
    const double wrong = Precision(wrong_image, ref);
    std::printf("frame: %d points above the sensor, overlap %.3f with the true pose, %.3f turned 90 deg\n", above,
                right, wrong);
    EXPECT_GT(right, 0.97);
    right_sum += right;
    wrong_sum += wrong;
    ++frames;
  }
  ASSERT_GE(frames, 3);
  EXPECT_LT(wrong_sum / frames, right_sum / frames - 0.15);
}

}  // namespace
}  // namespace ecml::sim
