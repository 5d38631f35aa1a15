// Bad inputs to SatelliteMap::Load: every error names the file and the problem.
#include <gdal.h>

#include "ecml/geo/satellite_map.h"
#include "map_test_util.h"
#include "raster_fixtures.h"

namespace ecml::geo {
namespace {

using fixtures::ErrorOf;
using fixtures::Options;

/// Asserts that loading `path` fails with a message naming it and containing `problem`.
void ExpectLoadError(const std::string& path, const MapLoadOptions& options, const std::string& problem) {
  const std::string message = ErrorOf([&] { SatelliteMap::Load(path, options); });
  ASSERT_FALSE(message.empty()) << "expected an error loading " << path;
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find(problem), std::string::npos) << message;
}

/// A side x side px GeoTIFF in UTM 33N at `mpp` metres per pixel, its top-left at (500000, 4700000).
std::string WriteUtmTiff(const ecml::testing::TempDir& dir, const std::string& name, int side, double mpp) {
  fixtures::Bytes bytes(3, side, side);
  const GeoTransform gt = GeoTransform::NorthUp(500000, 4700000, mpp);
  const std::string path = dir.file(name);
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  return path;
}

TEST(SatelliteMapErrors, MissingFile) {
  ecml::testing::TempDir dir;
  ExpectLoadError(dir.file("nope.tif"), Options(), "file not found");
  ExpectLoadError(dir.path().string(), Options(), "is a folder, not a raster file");
}

TEST(SatelliteMapErrors, NotARaster) {
  ecml::testing::TempDir dir;
  fixtures::WriteText(dir.file("notes.tif"), "this is not an image\n");
  ExpectLoadError(dir.file("notes.tif"), Options(), "not a raster GDAL can read");
}

TEST(SatelliteMapErrors, TwoBandsWithoutAlpha) {
  ecml::testing::TempDir dir;
  const GeoTransform gt = GeoTransform::NorthUp(500000, 4700000, 1.0);
  EnsureGdalRegistered();
  DatasetPtr mem(GDALCreate(GDALGetDriverByName("MEM"), "", 8, 8, 2, GDT_Byte, nullptr));
  std::array<double, 6> g = gt.gt;
  GDALSetGeoTransform(mem.get(), g.data());
  fixtures::CopyTo(mem.get(), dir.file("two.tif"), "GTiff");
  ExpectLoadError(dir.file("two.tif"), Options(), "has 2 bands");
}

TEST(SatelliteMapErrors, BadResolutions) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(3, 8, 8);
  const std::string path = dir.file("plain.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  ExpectLoadError(path, Options(0.0), "working resolution must be a positive number of metres per pixel");
  ExpectLoadError(path, Options(1.83, -2.0), "`source_mpp` must be a positive number of metres per pixel");
}

TEST(SatelliteMapErrors, UnsupportedCrs) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(3, 8, 8);
  const std::string path = dir.file("local.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  std::filesystem::remove(path + ".aux.xml");
  fixtures::WriteWorldFile(dir.file("local.pgw"), GeoTransform::NorthUp(0, 0, 1.0));
  fixtures::WriteText(dir.file("local.prj"), "LOCAL_CS[\"site grid\",UNIT[\"metre\",1]]");
  ExpectLoadError(path, Options(), "unsupported coordinate reference system");
}

TEST(SatelliteMapErrors, OutsideUtmLatitudes) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(3, 8, 8);
  const GeoTransform gt{{10.0, 1e-4, 0, 86.0, 0, -1e-4}};
  const std::string path = dir.file("arctic.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:4326").get(), path, "GTiff");
  ExpectLoadError(path, Options(), "outside the UTM band");
}

TEST(SatelliteMapErrors, AbsurdSize) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(3, 10, 10);
  const GeoTransform gt = GeoTransform::NorthUp(200000, 4700000, 10000.0);  // 100 km x 100 km
  const std::string path = dir.file("huge.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  ExpectLoadError(path, Options(1.83), "would be 54645 x 54645 px at 1.83 m/px");
  ExpectLoadError(path, Options(1.83), "more than the limit of 134217728 px (`max_pixels`)");
}

TEST(SatelliteMapErrors, ThePixelCeilingIsAnOption) {
  // A 1 km x 1 km GeoTIFF: 546 x 546 px at 1.83 m/px, loaded under the default ceiling, refused
  // under a lower one (before the warp allocates anything), loaded again at a coarser resolution.
  ecml::testing::TempDir dir;
  const std::string path = WriteUtmTiff(dir, "km.tif", 100, 10.0);
  MapLoadOptions o = Options(1.83);
  EXPECT_EQ(SatelliteMap::Load(path, o).width(), 546);
  o.max_pixels = 546.0 * 546.0 - 1;
  ExpectLoadError(path, o, "would be 546 x 546 px at 1.83 m/px");
  ExpectLoadError(path, o, "more than the limit of 298115 px (`max_pixels`)");
  o.mpp = 2.0;
  EXPECT_EQ(SatelliteMap::Load(path, o).width(), 500);
  o.max_pixels = 0;
  ExpectLoadError(path, o, "`max_pixels` must be at least 1, got 0");
}

TEST(SatelliteMapErrors, GroundControlPointsOnly) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(3, 8, 8);
  DatasetPtr mem = fixtures::MemDataset(bytes, nullptr, "");
  GDAL_GCP gcps[3];
  GDALInitGCPs(3, gcps);
  const double px[3][4] = {{0, 0, 500000, 4700000}, {8, 0, 500008, 4700000}, {0, 8, 500000, 4699992}};
  for (int i = 0; i < 3; ++i) {
    gcps[i].dfGCPPixel = px[i][0];
    gcps[i].dfGCPLine = px[i][1];
    gcps[i].dfGCPX = px[i][2];
    gcps[i].dfGCPY = px[i][3];
  }
  OGRSpatialReference utm = fixtures::Srs("EPSG:32633");
  GDALSetGCPs2(mem.get(), 3, gcps, OGRSpatialReference::ToHandle(&utm));
  GDALDeinitGCPs(3, gcps);
  const std::string path = dir.file("gcps.tif");
  fixtures::CopyTo(mem.get(), path, "GTiff");
  ExpectLoadError(path, Options(), "ground control points only");
}

TEST(SatelliteMapErrors, MapSmallerThanOneTile) {
  ecml::testing::TempDir dir;
  const std::string path = WriteUtmTiff(dir, "small.tif", 100, 1.0);
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.83));
  ASSERT_EQ(map.width(), 55);
  EXPECT_FALSE(map.TileFits(27, 27, 64));
  const std::string message = ErrorOf([&] { map.Crop(27, 27, 64); });
  EXPECT_NE(message.find(path), std::string::npos) << message;
  EXPECT_NE(message.find("is 55 x 55 px"), std::string::npos) << message;
  EXPECT_NE(message.find("smaller than one 64 x 64 px tile"), std::string::npos) << message;
  EXPECT_EQ(ErrorOf([&] { map.RequireTile(64); }), message);
  EXPECT_EQ(ErrorOf([&] { map.RequireTile(55); }), "");
}

}  // namespace
}  // namespace ecml::geo
