#include <random>

#include "ecml/geo/geotiff_writer.h"
#include "ecml/geo/satellite_map.h"
#include "map_test_util.h"
#include "raster_fixtures.h"

namespace ecml::geo {
namespace {

using fixtures::Options;

// Southern Italy / Adriatic, on UTM 33N's central meridian (15 E) and off it.
constexpr double kUtmEast0 = 500000.0, kUtmNorth0 = 4700000.0;

/// Geotransform (in `crs`) of a north-up raster whose top-left corner is at (lat, lon).
GeoTransform CornerAt(const std::string& crs, LatLon corner, double pixel) {
  double x = corner.lon, y = corner.lat;
  fixtures::Transform(Wgs84(), fixtures::Srs(crs), x, y);
  return GeoTransform::NorthUp(x, y, pixel);
}

/// Checks pixel -> CRS -> lat/lon -> pixel at random points, within 1 cm, and that the
/// lat/lon agrees with an independent OGR transform of the CRS position.
void ExpectRoundTrips(const SatelliteMap& map) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> ux(0.0, map.width()), uy(0.0, map.height());
  TransformPtr to_wgs84 = MakeTransform(fixtures::Srs(map.crs_wkt()), Wgs84(), "test");
  for (int i = 0; i < 1000; ++i) {
    const PixelXY p{ux(rng), uy(rng)};
    const EastNorth en = map.PixelToCrs(p);
    const PixelXY from_crs = map.CrsToPixel(en);
    EXPECT_NEAR(from_crs.x, p.x, 1e-9);
    EXPECT_NEAR(from_crs.y, p.y, 1e-9);
    const LatLon ll = map.PixelToLatLon(p);
    double lon = en.easting, lat = en.northing;
    ASSERT_TRUE(to_wgs84->Transform(1, &lon, &lat));
    EXPECT_NEAR(ll.lat, lat, 1e-10);
    EXPECT_NEAR(ll.lon, lon, 1e-10);
    const PixelXY back = map.LatLonToPixel(ll);
    EXPECT_LT(std::hypot(back.x - p.x, back.y - p.y) * map.mpp(), 0.01);
    const PixelXY source = map.PixelToSource(p);
    const PixelXY again = map.SourceToPixel(source);
    EXPECT_LT(std::hypot(again.x - p.x, again.y - p.y) * map.mpp(), 0.01);
  }
}

TEST(SatelliteMapLoad, UtmGeoTiffStaysInItsOwnCrs) {
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(kUtmEast0, kUtmNorth0, 0.5);
  const auto bytes = fixtures::PatternRaster(400, 300, gt, "EPSG:32633");
  const std::string path = dir.file("ortho.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff", {"COMPRESS=DEFLATE"});

  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_TRUE(map.georeferenced());
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.source_path(), path);
  EXPECT_EQ(map.width(), 109);   // 200 m / 1.83
  EXPECT_EQ(map.height(), 82);   // 150 m / 1.83
  EXPECT_DOUBLE_EQ(map.mpp(), 1.83);
  const EastNorth corner = map.PixelToCrs({0, 0});
  EXPECT_NEAR(corner.easting, kUtmEast0, 1e-6);
  EXPECT_NEAR(corner.northing, kUtmNorth0, 1e-6);
  const PixelXY s = map.PixelToSource({10, 20});
  EXPECT_NEAR(s.x, 10 * 1.83 / 0.5, 1e-6);
  EXPECT_NEAR(s.y, 20 * 1.83 / 0.5, 1e-6);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, GeographicRasterGoesToTheUtmZoneOfItsCentre) {
  ecml::testing::TempDir dir;
  const double lat0 = 48.21, lon0 = 16.37;  // Vienna: UTM 33N
  const double dlat = 0.5 / 111200.0, dlon = 0.5 / (111320.0 * std::cos(DegToRad(lat0)));
  const GeoTransform gt{{lon0, dlon, 0, lat0, 0, -dlat}};
  const auto bytes = fixtures::PatternRaster(360, 320, gt, "EPSG:4326");
  const std::string path = dir.file("geographic.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:4326").get(), path, "GTiff");

  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_NEAR(map.width(), 180 / 1.83, 3);
  EXPECT_NEAR(map.height(), 160 / 1.83, 3);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  ExpectRoundTrips(map);
  // The working pixel of the source's top-left corner maps back to source pixel (0, 0).
  double e = lon0, n = lat0;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:32633"), e, n);
  const PixelXY src = map.PixelToSource(map.CrsToPixel({e, n}));
  EXPECT_NEAR(src.x, 0.0, 1e-6);
  EXPECT_NEAR(src.y, 0.0, 1e-6);
  // A position given in the file's own CRS (degrees here) lands on the same working position.
  const EastNorth working = map.SourceCrsToCrs({lon0 + 100 * dlon, lat0 - 80 * dlat});
  double e2 = lon0 + 100 * dlon, n2 = lat0 - 80 * dlat;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:32633"), e2, n2);
  EXPECT_NEAR(working.easting, e2, 1e-3);
  EXPECT_NEAR(working.northing, n2, 1e-3);
}

TEST(SatelliteMapLoad, SouthernHemisphereUsesUtmSouth) {
  ecml::testing::TempDir dir;
  const GeoTransform gt{{151.2, 1e-5, 0, -33.86, 0, -1e-5}};  // Sydney: UTM 56S
  const std::string path = dir.file("sydney.tif");
  fixtures::Bytes bytes(3, 64, 64);
  std::fill(bytes.data.begin(), bytes.data.end(), 128);
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:4326").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(0.5));
  EXPECT_EQ(map.crs_name(), "EPSG:32756");
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, WebMercatorNominalMetresAreScaledToGround) {
  ecml::testing::TempDir dir;
  const LatLon corner{42.455, 14.9};
  const double nominal = 0.5;  // EPSG:3857 metres per pixel; ground: 0.5 * cos(42.455) = 0.369 m
  const GeoTransform gt = CornerAt("EPSG:3857", corner, nominal);
  const auto bytes = fixtures::PatternRaster(600, 600, gt, "EPSG:3857");
  const std::string path = dir.file("mercator.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:3857").get(), path, "GTiff");

  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  const double ground = 600 * nominal * std::cos(DegToRad(42.45));
  EXPECT_NEAR(map.width(), ground / 1.83, 3);
  EXPECT_NEAR(map.height(), ground / 1.83, 3);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, WebMercatorHundredMetresMeasureHundredMetres) {
  ecml::testing::TempDir dir;
  const LatLon corner{42.46, 14.995};
  const GeoTransform gt = CornerAt("EPSG:3857", corner, 0.5);
  // Two bright 5 x 5 px squares whose centres lie 100 m apart along the parallel at lat 42.4595.
  const LatLon a{42.4595, 14.9965};
  const double dlon = 100.0 / fixtures::ParallelMetres(a.lat, 1.0);
  const LatLon b{a.lat, a.lon + dlon};
  fixtures::Bytes bytes(3, 200, 800);
  for (const LatLon ll : {a, b}) {
    double x = ll.lon, y = ll.lat;
    fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:3857"), x, y);
    const PixelXY p = gt.CrsToPixel({x, y});
    ASSERT_TRUE(p.x > 3 && p.x < bytes.width - 3 && p.y > 3 && p.y < bytes.height - 3);
    for (int yy = static_cast<int>(p.y) - 2; yy <= static_cast<int>(p.y) + 2; ++yy)
      for (int xx = static_cast<int>(p.x) - 2; xx <= static_cast<int>(p.x) + 2; ++xx)
        for (int c = 0; c < 3; ++c) bytes.at(c, yy, xx) = 255;
  }
  const std::string path = dir.file("dots.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:3857").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0));

  // Brightness centroids of the two squares (left and right half of the map).
  auto centroid = [&](int x0, int x1) {
    double sx = 0, sy = 0, sw = 0;
    for (int y = 0; y < map.height(); ++y)
      for (int x = x0; x < x1; ++x) {
        const double w = map.rgb().at(0, y, x);
        sx += w * (x + 0.5);
        sy += w * (y + 0.5);
        sw += w;
      }
    return PixelXY{sx / sw, sy / sw};
  };
  const PixelXY ca = centroid(0, map.width() / 2), cb = centroid(map.width() / 2, map.width());
  // Drawn centres are the centres of source pixels (int(p) + 0.5): compute their exact ground distance.
  auto drawn = [&](LatLon ll) {
    double x = ll.lon, y = ll.lat;
    fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:3857"), x, y);
    const PixelXY p = gt.CrsToPixel({x, y});
    const EastNorth c = gt.PixelToCrs({std::floor(p.x) + 0.5, std::floor(p.y) + 0.5});
    double lon = c.easting, lat = c.northing;
    fixtures::Transform(fixtures::Srs("EPSG:3857"), Wgs84(), lon, lat);
    return map.LatLonToPixel({lat, lon});
  };
  const PixelXY da = drawn(a), db = drawn(b);
  EXPECT_NEAR(ca.x, da.x, 0.2);
  EXPECT_NEAR(ca.y, da.y, 0.2);
  EXPECT_NEAR(cb.x, db.x, 0.2);
  EXPECT_NEAR(cb.y, db.y, 0.2);
  // 100 m of ground measure 100 m on the map (UTM's 0.9996 scale on its central meridian
  // leaves 4 cm); nominal Web Mercator metres would give 100 / cos(42.46) = 135 m.
  const PixelXY pa = map.LatLonToPixel(a), pb = map.LatLonToPixel(b);
  EXPECT_NEAR(std::hypot(pb.x - pa.x, pb.y - pa.y) * map.mpp(), 100.0, 0.1);
  EXPECT_NEAR(std::hypot(cb.x - ca.x, cb.y - ca.y) * map.mpp(), std::hypot(db.x - da.x, db.y - da.y), 0.3);
  EXPECT_NEAR(std::hypot(cb.x - ca.x, cb.y - ca.y) * map.mpp(), 100.0, 0.6);
}

TEST(SatelliteMapLoad, PngWithWorldFileAndPrj) {
  ecml::testing::TempDir dir;
  const double lat0 = 42.3, lon0 = 15.4;
  const double dlat = 0.6 / 111100.0, dlon = 0.6 / (111320.0 * std::cos(DegToRad(lat0)));
  const GeoTransform gt{{lon0, dlon, 0, lat0, 0, -dlat}};
  const auto bytes = fixtures::PatternRaster(300, 280, gt, "EPSG:4326");
  const std::string path = dir.file("scene.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  std::filesystem::remove(path + ".aux.xml");
  fixtures::WriteWorldFile(dir.file("scene.pgw"), gt);
  OGRSpatialReference esri = fixtures::Srs("EPSG:4326");
  esri.morphToESRI();
  fixtures::WriteText(dir.file("scene.prj"), ToWkt(esri));

  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, PngWithWorldFileAndAuxXml) {
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(kUtmEast0 + 1234.5, kUtmNorth0 - 321.0, 0.75);
  const auto bytes = fixtures::PatternRaster(240, 200, gt, "EPSG:32633");
  const std::string path = dir.file("scene.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  fixtures::WriteWorldFile(dir.file("scene.pgw"), gt);
  fixtures::WriteText(path + ".aux.xml", "<PAMDataset>\n  <SRS dataAxisToSRSAxisMapping=\"1,2\">" +
                                            ToWkt(fixtures::Srs("EPSG:32633")) + "</SRS>\n</PAMDataset>\n");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.5));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.width(), 120);  // 180 m / 1.5
  EXPECT_EQ(map.height(), 100);
  // The world file names the centre of the top-left pixel; the map's corner is half a pixel out.
  const EastNorth corner = map.PixelToCrs({0, 0});
  EXPECT_NEAR(corner.easting, kUtmEast0 + 1234.5, 1e-6);
  EXPECT_NEAR(corner.northing, kUtmNorth0 - 321.0, 1e-6);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
}

TEST(SatelliteMapLoad, RotatedGeoTransformIsWarpedNorthUp) {
  ecml::testing::TempDir dir;
  const double a = DegToRad(20.0), px = 0.6;  // pixel axes rotated 20 degrees from east/south
  const GeoTransform gt{{kUtmEast0, px * std::cos(a), px * std::sin(a), kUtmNorth0, px * std::sin(a), -px * std::cos(a)}};
  const auto bytes = fixtures::PatternRaster(300, 300, gt, "EPSG:32633");
  const std::string path = dir.file("rotated.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_DOUBLE_EQ(map.transform().gt[2], 0.0);
  EXPECT_DOUBLE_EQ(map.transform().gt[4], 0.0);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  // Source pixel (0, 0) is the corner of the rotated grid.
  const PixelXY corner = map.PixelToSource(map.CrsToPixel({kUtmEast0, kUtmNorth0}));
  EXPECT_NEAR(corner.x, 0.0, 1e-6);
  EXPECT_NEAR(corner.y, 0.0, 1e-6);
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, JpegWithWorldFileAndPrj) {
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(kUtmEast0 - 5000.0, kUtmNorth0 + 700.0, 0.5);
  const auto bytes = fixtures::PatternRaster(320, 240, gt, "EPSG:32633");
  const std::string path = dir.file("aerial.jpg");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "JPEG", {"QUALITY=95"});
  std::filesystem::remove(path + ".aux.xml");
  fixtures::WriteWorldFile(dir.file("aerial.jgw"), gt);
  fixtures::WriteText(dir.file("aerial.prj"), ToWkt(fixtures::Srs("EPSG:32633")));
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.width(), 87);  // 160 m / 1.83
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.01, 0.05);  // JPEG's own loss on top
}

TEST(SatelliteMapLoad, VrtOverAGeoTiff) {
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(kUtmEast0, kUtmNorth0, 0.5);
  const auto bytes = fixtures::PatternRaster(200, 200, gt, "EPSG:32633");
  const std::string tif = dir.file("tile.tif"), vrt = dir.file("mosaic.vrt");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), tif, "GTiff");
  {
    DatasetPtr source(GDALOpen(tif.c_str(), GA_ReadOnly));
    fixtures::CopyTo(source.get(), vrt, "VRT");
  }
  const SatelliteMap map = SatelliteMap::Load(vrt, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.width(), 55);
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
}

TEST(SatelliteMapLoad, CloudOptimizedGeoTiff) {
  EnsureGdalRegistered();
  if (!GDALGetDriverByName("COG")) GTEST_SKIP() << "GDAL has no COG driver here";
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(kUtmEast0, kUtmNorth0, 0.3);
  const auto bytes = fixtures::PatternRaster(700, 600, gt, "EPSG:32633");
  const std::string path = dir.file("cog.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "COG",
                   {"COMPRESS=DEFLATE", "BLOCKSIZE=256", "OVERVIEWS=AUTO"});
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_EQ(map.width(), 115);  // 210 m / 1.83
  EXPECT_EQ(map.height(), 98);  // 180 m / 1.83
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
}

TEST(SatelliteMapLoad, MbTiles) {
  EnsureGdalRegistered();
  if (!GDALGetDriverByName("MBTiles")) GTEST_SKIP() << "GDAL has no MBTiles driver here";
  ecml::testing::TempDir dir;
  const GeoTransform gt = CornerAt("EPSG:3857", {42.455, 15.1}, 0.6);
  const auto bytes = fixtures::PatternRaster(512, 512, gt, "EPSG:3857");
  const std::string path = dir.file("tiles.mbtiles");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:3857").get(), path, "MBTiles", {"TILE_FORMAT=PNG"});
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  EXPECT_EQ(map.crs_name(), "EPSG:32633");
  EXPECT_PATTERN(map, fixtures::ViaUtm33(map), 0.003, 0.015);
  ExpectRoundTrips(map);
}

TEST(SatelliteMapLoad, PlainImageNeedsItsResolution) {
  ecml::testing::TempDir dir;
  const double s = 0.5;
  // The pattern over a local frame: source pixel (x, y) centre at (x s, -y s) metres.
  const GeoTransform local = GeoTransform::NorthUp(0, 0, s);
  fixtures::Bytes bytes(3, 220, 300);
  for (int y = 0; y < 220; ++y)
    for (int x = 0; x < 300; ++x) {
      const EastNorth en = local.PixelToCrs({x + 0.5, y + 0.5});
      const auto rgb = fixtures::Pattern(en.easting, en.northing);
      for (int c = 0; c < 3; ++c) bytes.at(c, y, x) = static_cast<std::uint8_t>(std::lround(rgb[static_cast<std::size_t>(c)] * 255));
    }
  const std::string path = dir.file("photo.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  std::filesystem::remove(path + ".aux.xml");

  EXPECT_EQ(fixtures::ErrorOf([&] { SatelliteMap::Load(path, Options(1.83)); }),
            path + " has no georeference; pass its resolution (`source_mpp`, metres per pixel)");

  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83, s));
  EXPECT_FALSE(map.georeferenced());
  EXPECT_EQ(map.crs_name(), "");
  EXPECT_EQ(map.width(), 82);   // 150 m / 1.83
  EXPECT_EQ(map.height(), 60);  // 110 m / 1.83
  EXPECT_PATTERN(map, [&](PixelXY p) { return map.PixelToCrs(p); }, 0.003, 0.015);
  const PixelXY src = map.PixelToSource({10, 4});
  EXPECT_NEAR(src.x, 10 * 1.83 / s, 1e-9);
  EXPECT_NEAR(src.y, 4 * 1.83 / s, 1e-9);
  const PixelXY back = map.SourceToPixel(src);
  EXPECT_NEAR(back.x, 10, 1e-9);
  EXPECT_NEAR(back.y, 4, 1e-9);
  const std::string no_latlon = fixtures::ErrorOf([&] { map.PixelToLatLon({1, 1}); });
  EXPECT_NE(no_latlon.find("has no georeference (pixel-only map)"), std::string::npos) << no_latlon;
  EXPECT_NE(no_latlon.find(path), std::string::npos) << no_latlon;
  EXPECT_NE(fixtures::ErrorOf([&] { map.LatLonToPixel({42, 15}); }), "");
}

TEST(SatelliteMapLoad, WorldFileWithoutCrsAsksForTheResolution) {
  ecml::testing::TempDir dir;
  const std::string path = dir.file("nocrs.png");
  fixtures::Bytes bytes(3, 40, 40);
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  std::filesystem::remove(path + ".aux.xml");
  fixtures::WriteWorldFile(dir.file("nocrs.pgw"), GeoTransform::NorthUp(1000, 2000, 1.0));
  const std::string message = fixtures::ErrorOf([&] { SatelliteMap::Load(path, Options()); });
  EXPECT_NE(message.find(path + " has no georeference"), std::string::npos) << message;
  EXPECT_NE(message.find("pass its resolution (`source_mpp`, metres per pixel)"), std::string::npos) << message;
  EXPECT_EQ(SatelliteMap::Load(path, Options(1.0, 2.0)).width(), 80);
}

}  // namespace
}  // namespace ecml::geo
