// SatelliteMap on the real Autzen orthophoto in ../shared (skipped when absent).
#include <filesystem>

#include "ecml/geo/satellite_map.h"
#include "map_test_util.h"

namespace ecml::geo {
namespace {

TEST(SharedData, AutzenOrthoAtWorkingResolution) {
  ECML_REQUIRE_SHARED(shared);
  const std::string path = shared + "/data/autzen-west/ortho.tif";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
  // EPSG:26910 (NAD83 / UTM 10N), 0.5 m, 1260 x 2732 cells, origin E 493961.78 N 4878793.64.
  const SatelliteMap map = SatelliteMap::Load(path, fixtures::Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:26910");
  EXPECT_EQ(map.width(), 344);   // 630 m / 1.83
  EXPECT_EQ(map.height(), 746);  // 1366 m / 1.83
  const EastNorth corner = map.PixelToCrs({0, 0});
  EXPECT_NEAR(corner.easting, 493961.78, 1.0);
  EXPECT_NEAR(corner.northing, 4878793.64, 1.0);
  const PixelXY far = map.PixelToSource({344, 746});
  EXPECT_NEAR(far.x, 344 * 1.83 / 0.5, 1e-6);
  EXPECT_NEAR(far.y, 746 * 1.83 / 0.5, 1e-6);
  // Eugene, Oregon.
  const LatLon centre = map.PixelToLatLon({172, 373});
  EXPECT_NEAR(centre.lat, 44.06, 0.05);
  EXPECT_NEAR(centre.lon, -123.08, 0.05);
  const PixelXY back = map.LatLonToPixel(centre);
  EXPECT_LT(std::hypot(back.x - 172, back.y - 373) * map.mpp(), 0.01);
  // A real photo: neither blank nor saturated, and with texture.
  double sum = 0, sum2 = 0;
  for (float v : map.rgb().data) {
    sum += v;
    sum2 += static_cast<double>(v) * v;
  }
  const double n = static_cast<double>(map.rgb().data.size());
  const double mean = sum / n, stddev = std::sqrt(sum2 / n - mean * mean);
  EXPECT_GT(mean, 0.1);
  EXPECT_LT(mean, 0.9);
  EXPECT_GT(stddev, 0.03);
  EXPECT_TRUE(map.TileFits(172, 373, 64));
}

}  // namespace
}  // namespace ecml::geo
