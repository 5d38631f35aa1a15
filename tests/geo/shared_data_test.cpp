// SatelliteMap on the real Autzen orthophoto in ../shared (skipped when absent).
#include <gdal_utils.h>

#include <filesystem>

#include "ecml/geo/satellite_map.h"
#include "ecml/geo/web_mercator.h"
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

/// Bilinear sample of channel c at continuous pixel q (GDAL convention), or -1 outside.
double Bilinear(const Image& image, int c, PixelXY q) {
  const double x = q.x - 0.5, y = q.y - 0.5;
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.width || y0 + 1 >= image.height) return -1;
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * image.at(c, y0, x0) + fx * image.at(c, y0, x0 + 1)) +
         fy * ((1 - fx) * image.at(c, y0 + 1, x0) + fx * image.at(c, y0 + 1, x0 + 1));
}

TEST(SharedData, AutzenOrthoThroughWebMercatorLandsOnTheSameGround) {
  ECML_REQUIRE_SHARED(shared);
  const std::string path = shared + "/data/autzen-west/ortho.tif";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
  ecml::testing::TempDir dir;
  // The orthophoto as a Web Mercator GeoTIFF (what tile servers hand out), made with GDAL.
  const std::string mercator = dir.file("ortho_3857.tif");
  {
    EnsureGdalRegistered();
    DatasetPtr source(GDALOpen(path.c_str(), GA_ReadOnly));
    ASSERT_TRUE(source);
    CPLStringList args;
    for (const char* a : {"-t_srs", "EPSG:3857", "-r", "bilinear", "-of", "GTiff"}) args.AddString(a);
    GDALWarpAppOptions* options = GDALWarpAppOptionsNew(args.List(), nullptr);
    GDALDatasetH sources[] = {source.get()};
    DatasetPtr out(GDALWarp(mercator.c_str(), nullptr, 1, sources, options, nullptr));
    GDALWarpAppOptionsFree(options);
    ASSERT_TRUE(out);
  }
  const SatelliteMap reference = SatelliteMap::Load(path, fixtures::Options(1.83));
  const SatelliteMap map = SatelliteMap::Load(mercator, fixtures::Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32610");
  // Same ground, same size (nominal 3857 metres would make it 1/cos(44.06) = 1.39 times larger).
  EXPECT_NEAR(map.width(), reference.width(), 4);
  EXPECT_NEAR(map.height(), reference.height(), 4);
  // Pixel by pixel through lat/lon: the same colours at the same places.
  double diff = 0;
  int count = 0;
  for (int y = 0; y < map.height(); y += 3)
    for (int x = 0; x < map.width(); x += 3) {
      const PixelXY q = reference.LatLonToPixel(map.PixelToLatLon({x + 0.5, y + 0.5}));
      const double r = Bilinear(reference.rgb(), 0, q);
      if (r <= 0.02 || map.rgb().at(0, y, x) <= 0.02f) continue;  // outside or no-data black
      for (int c = 0; c < 3; ++c) diff += std::abs(Bilinear(reference.rgb(), c, q) - map.rgb().at(c, y, x));
      count += 3;
    }
  ASSERT_GT(count, 3 * map.width() * map.height() / 9 / 2);
  EXPECT_LT(diff / count, 0.015);  // measured 0.007; a 1 px misregistration gives 0.024
}

TEST(SharedData, EcmlSampleMapIsWebMercatorZoom18ShrunkFourTimes) {
  ECML_REQUIRE_SHARED(shared);
  const std::string route = shared + "/fixtures/ecml-sample/2_2024-02-15-14-03-43_0";
  const std::string path = route + "/sat_images/processed_maps64/map_79178_96864.png";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " not found";
  // First GPS record of the route (from *_gps_synced.txt) and its labelled zoom-18 pixel
  // (sat_images/pixel_gps.txt, on the 2304 px grid the 576 px map was shrunk from).
  const LatLon gps{42.455524725698886, -71.26531635005034};
  const PixelXY label{1082, 1121};
  // The map is named after the zoom-18 tile holding the vehicle, the centre of 9 x 9 tiles.
  const TileXY tile = LatLonToTile(gps, 18);
  EXPECT_EQ(static_cast<int>(tile.x), 79178);
  EXPECT_EQ(static_cast<int>(tile.y), 96864);
  const PixelXY arithmetic{(tile.x - (79178 - 4)) * 256.0, (tile.y - (96864 - 4)) * 256.0};
  // The authors' label sits 12 px (5 m) east and 5 px south of the plain tile arithmetic.
  EXPECT_NEAR(arithmetic.x, label.x, 16.0);
  EXPECT_NEAR(arithmetic.y, label.y, 16.0);

  const double source_mpp = 4.0 * GroundMetresPerPixel(18, gps.lat);  // ~1.762 m/px
  EXPECT_NEAR(source_mpp, 1.7624, 1e-3);
  EXPECT_EQ(fixtures::ErrorOf([&] { SatelliteMap::Load(path, fixtures::Options(1.83)); }),
            path + " has no georeference; pass its resolution (`source_mpp`, metres per pixel)");
  const SatelliteMap map = SatelliteMap::Load(path, fixtures::Options(1.83, source_mpp));
  EXPECT_FALSE(map.georeferenced());
  EXPECT_EQ(map.width(), 555);  // 576 * 1.7624 / 1.83
  EXPECT_EQ(map.height(), 555);
  const PixelXY vehicle = map.SourceToPixel({label.x / 4.0, label.y / 4.0});
  EXPECT_NEAR(vehicle.x, label.x / 4.0 * source_mpp / 1.83, 1e-9);
  EXPECT_TRUE(map.TileFits(static_cast<int>(vehicle.x), static_cast<int>(vehicle.y), 64));
}

}  // namespace
}  // namespace ecml::geo
