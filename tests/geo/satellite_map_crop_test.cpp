// SatelliteMap::FromImage, Crop and TileFits semantics, copies.
#include <random>
#include <thread>

#include "ecml/geo/satellite_map.h"
#include "map_test_util.h"
#include "raster_fixtures.h"

namespace ecml::geo {
namespace {

using fixtures::ErrorOf;

/// A 3 x h x w image whose value encodes (c, y, x).
Image Indexed(int h, int w) {
  Image rgb(3, h, w);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) rgb.at(c, y, x) = static_cast<float>(c * 1000000 + y * 1000 + x);
  return rgb;
}

TEST(SatelliteMapCrop, TileIsRowsAndColumnsAroundTheCentreCorner) {
  const SatelliteMap map = SatelliteMap::FromImage(Indexed(90, 120), 1.83, GeoTransform::NorthUp(0, 0, 1.83), "");
  std::mt19937 rng(42);
  for (int trial = 0; trial < 200; ++trial) {
    const int d = std::uniform_int_distribution<int>(1, 64)(rng);
    const int cx = std::uniform_int_distribution<int>(d / 2, 120 - d + d / 2)(rng);
    const int cy = std::uniform_int_distribution<int>(d / 2, 90 - d + d / 2)(rng);
    ASSERT_TRUE(map.TileFits(cx, cy, d));
    const Image tile = map.Crop(cx, cy, d);
    ASSERT_EQ(tile.channels, 3);
    ASSERT_EQ(tile.height, d);
    ASSERT_EQ(tile.width, d);
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < d; ++y)
        for (int x = 0; x < d; ++x)
          ASSERT_EQ(tile.at(c, y, x), static_cast<float>(c * 1000000 + (cy - d / 2 + y) * 1000 + (cx - d / 2 + x)));
  }
}

TEST(SatelliteMapCrop, TileFitsExactlyUpToTheBorders) {
  const SatelliteMap map = SatelliteMap::FromImage(Indexed(70, 100), 1.83, GeoTransform::NorthUp(0, 0, 1.83), "");
  const int d = 64;
  EXPECT_TRUE(map.TileFits(32, 32, d));          // rows/cols 0 .. 63
  EXPECT_FALSE(map.TileFits(31, 32, d));
  EXPECT_FALSE(map.TileFits(32, 31, d));
  EXPECT_TRUE(map.TileFits(100 - 32, 70 - 32, d));  // last col 99, last row 69
  EXPECT_FALSE(map.TileFits(100 - 31, 40, d));
  EXPECT_FALSE(map.TileFits(50, 70 - 31, d));
  EXPECT_FALSE(map.TileFits(50, 40, 0));
  EXPECT_TRUE(map.TileFits(2, 2, 5));  // odd: rows 0 .. 4
  EXPECT_FALSE(map.TileFits(1, 2, 5));
  const std::string message = ErrorOf([&] { map.Crop(31, 32, d); });
  EXPECT_NE(message.find("64 x 64 px tile centred at pixel (31, 32) reaches outside the 100 x 70 px map"),
            std::string::npos) << message;
  EXPECT_NE(ErrorOf([&] { map.Crop(50, 40, 0); }).find("tile size must be positive"), std::string::npos);
}

TEST(SatelliteMapCrop, PaddedTileKeepsTheMapsPixelsAndFillsTheRestWithTheirMeanColour) {
  const SatelliteMap map = SatelliteMap::FromImage(Indexed(70, 100), 1.83, GeoTransform::NorthUp(0, 0, 1.83), "");
  const int d = 20;
  // Inside: the same as Crop.
  const Image inside = map.CropPadded(50, 40, d), plain = map.Crop(50, 40, d);
  EXPECT_EQ(inside.data, plain.data);
  // Over the top-left corner: rows and columns 0..4 of the map are pixels 5..9 of the tile.
  const Image corner = map.CropPadded(5, 5, d);
  for (int c = 0; c < 3; ++c) {
    double sum = 0;
    for (int y = 0; y < 15; ++y)
      for (int x = 0; x < 15; ++x) sum += c * 1000000 + y * 1000 + x;
    const float mean = static_cast<float>(sum / 225.0);
    for (int y = 0; y < d; ++y)
      for (int x = 0; x < d; ++x) {
        const bool on_map = y >= 5 && x >= 5;
        ASSERT_EQ(corner.at(c, y, x), on_map ? static_cast<float>(c * 1000000 + (y - 5) * 1000 + (x - 5)) : mean)
            << c << " " << y << " " << x;
      }
  }
  // Wholly off the map: an error naming the tile.
  const std::string message = ErrorOf([&] { map.CropPadded(-20, 40, d); });
  EXPECT_NE(message.find("lies wholly outside the 100 x 70 px map"), std::string::npos) << message;
}

TEST(SatelliteMapCrop, FromImageIsGeoreferencedWithIdentitySource) {
  const GeoTransform gt = GeoTransform::NorthUp(500123.0, 4700456.0, 1.83);
  const SatelliteMap map = SatelliteMap::FromImage(Image(3, 40, 50, 0.5f), 1.83, gt, "EPSG:32633");
  EXPECT_TRUE(map.georeferenced());
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.width(), 50);
  EXPECT_EQ(map.height(), 40);
  const PixelXY s = map.PixelToSource({12.25, 7.5});
  EXPECT_DOUBLE_EQ(s.x, 12.25);
  EXPECT_DOUBLE_EQ(s.y, 7.5);
  const PixelXY t = map.SourceToPixel({3.5, 9.0});
  EXPECT_DOUBLE_EQ(t.x, 3.5);
  EXPECT_DOUBLE_EQ(t.y, 9.0);
  // Lat/lon against an independent transform; round trip within 1 cm.
  TransformPtr to_wgs84 = MakeTransform(fixtures::Srs("EPSG:32633"), Wgs84(), "test");
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 40.0);
  for (int i = 0; i < 200; ++i) {
    const PixelXY p{u(rng), u(rng)};
    const EastNorth en = map.PixelToCrs(p);
    EXPECT_NEAR(en.easting, 500123.0 + 1.83 * p.x, 1e-8);
    EXPECT_NEAR(en.northing, 4700456.0 - 1.83 * p.y, 1e-8);
    double lon = en.easting, lat = en.northing;
    ASSERT_TRUE(to_wgs84->Transform(1, &lon, &lat));
    const LatLon ll = map.PixelToLatLon(p);
    EXPECT_NEAR(ll.lat, lat, 1e-10);
    EXPECT_NEAR(ll.lon, lon, 1e-10);
    EXPECT_NEAR(ll.lon, 15.0, 0.01);  // near zone 33's central meridian
    const PixelXY back = map.LatLonToPixel(ll);
    EXPECT_LT(std::hypot(back.x - p.x, back.y - p.y) * map.mpp(), 0.01);
  }
}

TEST(SatelliteMapCrop, CopiesAndMovesKeepWorking) {
  SatelliteMap map = SatelliteMap::FromImage(Indexed(30, 30), 1.0, GeoTransform::NorthUp(500000, 4700000, 1.0),
                                             "EPSG:32633");
  const SatelliteMap copy = map;
  SatelliteMap moved = std::move(map);
  const LatLon a = copy.PixelToLatLon({5, 5}), b = moved.PixelToLatLon({5, 5});
  EXPECT_DOUBLE_EQ(a.lat, b.lat);
  EXPECT_DOUBLE_EQ(a.lon, b.lon);
  EXPECT_EQ(copy.Crop(15, 15, 8).data, moved.Crop(15, 15, 8).data);
}

TEST(SatelliteMapCrop, ConversionsFromSeveralThreadsAgreeWithSerial) {
  const SatelliteMap map = SatelliteMap::FromImage(Image(3, 50, 50), 1.0, GeoTransform::NorthUp(500000, 4700000, 1.0),
                                                   "EPSG:32633");
  std::vector<PixelXY> points;
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 50.0);
  for (int i = 0; i < 2000; ++i) points.push_back({u(rng), u(rng)});
  std::vector<LatLon> serial;
  for (const PixelXY& p : points) serial.push_back(map.PixelToLatLon(p));
  std::vector<LatLon> a(points.size()), b(points.size());
  std::thread ta([&] { for (std::size_t i = 0; i < points.size(); ++i) a[i] = map.PixelToLatLon(points[i]); });
  std::thread tb([&] { for (std::size_t i = 0; i < points.size(); ++i) b[i] = map.PixelToLatLon(points[i]); });
  ta.join();
  tb.join();
  for (std::size_t i = 0; i < points.size(); ++i) {
    ASSERT_EQ(a[i].lat, serial[i].lat);
    ASSERT_EQ(b[i].lon, serial[i].lon);
  }
}

TEST(SatelliteMapCrop, FromImageErrors) {
  EXPECT_NE(ErrorOf([] { SatelliteMap::FromImage(Image(1, 4, 4), 1.0, {}, ""); }).find("must be 3 x H x W"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { SatelliteMap::FromImage(Image(3, 4, 4), 0.0, {}, ""); }).find("positive"), std::string::npos);
  EXPECT_NE(ErrorOf([] { SatelliteMap::FromImage(Image(3, 4, 4), 1.0, {}, "EPSG:nonsense"); })
                .find("coordinate reference system not understood"),
            std::string::npos);
  const SatelliteMap pixels = SatelliteMap::FromImage(Image(3, 4, 4), 1.0, GeoTransform::NorthUp(0, 0, 1.0), "");
  EXPECT_FALSE(pixels.georeferenced());
  EXPECT_NE(ErrorOf([&] { pixels.PixelToLatLon({1, 1}); }).find("pixel-only map"), std::string::npos);
  const SatelliteMap empty;
  EXPECT_NE(ErrorOf([&] { empty.LatLonToPixel({1, 1}); }).find("pixel-only map"), std::string::npos);
}

}  // namespace
}  // namespace ecml::geo
