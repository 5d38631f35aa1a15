/// The real ECML route as a source of frames: its map at its true scale, the authors' pixel
/// labels as the truth and the odometry heading turned from the UTM grid to true north.
#include <gtest/gtest.h>

#include <cmath>

#include "ecml/core/pose.h"
#include "ecml/train/dataset.h"
#include "testing.h"

namespace ecml::train {
namespace {

TEST(RouteSource, TheSampleRouteLoadsOnItsOwnMapWithTheAuthorsLabels) {
  ECML_REQUIRE_SHARED(shared);
  const std::string route = shared + "/fixtures/ecml-sample/2_2024-02-15-14-03-43_0";
  const RouteTruth truth = EcmlRouteTruth(route);
  EXPECT_NEAR(truth.source_mpp, 1.7624, 1e-3);  // zoom-18 tiles shrunk 4 times at latitude 42.46
  ASSERT_EQ(truth.yaw_rad.size(), 5u);
  // UTM zone 19 (central meridian 69 W): at 71.27 W, 42.46 N grid north is 1.53 deg west of true north.
  EXPECT_NEAR(RadToDeg(truth.yaw_rad[0] - 2 * std::atan2(-0.4539703529412846, 0.8910167892079057)), 1.53, 0.01);

  TrainConfig config;
  config.data.sources = ResolveSources({}, "", {}, {route});
  ASSERT_EQ(config.data.sources.size(), 1u);
  config.data.val_fraction = 0;
  const TrainingData data = LoadTrainingData(config, 64);
  ASSERT_EQ(data.maps.size(), 1u);
  EXPECT_FALSE(data.maps[0]->georeferenced());
  EXPECT_EQ(data.maps[0]->width(), 555);  // 576 px at 1.7624 m/px on the 1.83 m/px working grid
  ASSERT_EQ(data.train.size(), 5u);
  EXPECT_NEAR(data.train[0].truth_px.x, 1082 / 4.0 * truth.source_mpp / 1.83, 0.6);
  EXPECT_NEAR(data.train[0].truth_px.y, 1121 / 4.0 * truth.source_mpp / 1.83, 0.6);
  EXPECT_DOUBLE_EQ(data.train[0].yaw_rad, truth.yaw_rad[0]);
}

TEST(RouteSource, AFolderThatIsNoRouteIsRefusedNamingIt) {
  try {
    ResolveSources({}, "", {}, {"/nonexistent/route"});
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "`route` /nonexistent/route: not a route in the ECML authors' layout (lidar_data/, sat_images/pixel_gps.txt)");
  }
}

}  // namespace
}  // namespace ecml::train
