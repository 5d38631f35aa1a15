#include "ecml/geo/web_mercator.h"

#include <random>

#include "ecml/geo/gdal_handles.h"
#include "raster_fixtures.h"
#include "testing.h"

namespace ecml::geo {
namespace {

TEST(WebMercator, KnownTiles) {
  const TileXY centre = LatLonToTile({0.0, 0.0}, 1);
  EXPECT_EQ(centre.zoom, 1);
  EXPECT_DOUBLE_EQ(centre.x, 1.0);
  EXPECT_NEAR(centre.y, 1.0, 1e-12);
  const TileXY top_left = LatLonToTile({85.05112877980659, -180.0}, 0);
  EXPECT_NEAR(top_left.x, 0.0, 1e-12);
  EXPECT_NEAR(top_left.y, 0.0, 1e-9);
  const LatLon corner = TileToLatLon({3, 0.0, 0.0});
  EXPECT_NEAR(corner.lat, 85.05112877980659, 1e-9);
  EXPECT_NEAR(corner.lon, -180.0, 1e-12);
  const LatLon middle = TileToLatLon({5, 16.0, 16.0});
  EXPECT_NEAR(middle.lat, 0.0, 1e-12);
  EXPECT_NEAR(middle.lon, 0.0, 1e-12);
}

TEST(WebMercator, AgreesWithProjEpsg3857) {
  // Reference: PROJ's EPSG:3857 metres mapped onto the 2^z x 2^z tile grid.
  const auto wgs84 = Wgs84();
  const auto mercator = fixtures::Srs("EPSG:3857");
  TransformPtr to_3857 = MakeTransform(wgs84, mercator, "test");
  const double half = kPi * 6378137.0;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> lat(-85.0, 85.0), lon(-180.0, 180.0);
  std::uniform_int_distribution<int> zoom(0, 22);
  for (int i = 0; i < 500; ++i) {
    const LatLon ll{lat(rng), lon(rng)};
    const int z = zoom(rng);
    double x = ll.lon, y = ll.lat;
    ASSERT_TRUE(to_3857->Transform(1, &x, &y));
    const double n = std::ldexp(1.0, z);
    const TileXY t = LatLonToTile(ll, z);
    EXPECT_NEAR(t.x, (x + half) / (2 * half) * n, 1e-9 * n);
    EXPECT_NEAR(t.y, (half - y) / (2 * half) * n, 1e-9 * n);
    const LatLon back = TileToLatLon(t);
    EXPECT_NEAR(back.lat, ll.lat, 1e-9);
    EXPECT_NEAR(back.lon, ll.lon, 1e-9);
  }
}

TEST(WebMercator, GroundResolution) {
  EXPECT_DOUBLE_EQ(GroundMetresPerPixel(0, 0.0), 156543.03392804097);
  EXPECT_NEAR(GroundMetresPerPixel(1, 60.0), 156543.03392804097 / 4.0, 1e-9);
  // The ECML authors' maps: zoom 18 at Ann Arbor (lat 42.455), shrunk 4x to ~1.76 m/px.
  const double mpp = GroundMetresPerPixel(18, 42.455);
  EXPECT_NEAR(mpp, 0.4406, 5e-5);
  EXPECT_NEAR(4 * mpp, 1.7624, 1e-4);
  // Independent check: the ground length of one zoom-18 pixel along the parallel, on the
  // sphere Web Mercator uses (R = 6378137 m): 360 deg / 2^18 / 256 of longitude.
  const double dlon = 360.0 / std::ldexp(256.0, 18);
  EXPECT_NEAR(mpp, 6378137.0 * std::cos(DegToRad(42.455)) * DegToRad(dlon), 1e-9);
}

TEST(WebMercator, OutOfRangeInputsAreErrors) {
  try {
    LatLonToTile({89.0, 0.0}, 3);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("outside Web Mercator's range"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LatLonToTile({0.0, 0.0}, -1), Error);
  EXPECT_THROW(GroundMetresPerPixel(31, 0.0), Error);
}

}  // namespace
}  // namespace ecml::geo
