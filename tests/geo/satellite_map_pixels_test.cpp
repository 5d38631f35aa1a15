// How SatelliteMap::Load turns raster values into RGB: averaging, bands, palettes, alpha, depth.
#include <cpl_string.h>

#include <random>

#include "ecml/geo/geotiff_writer.h"
#include "ecml/geo/satellite_map.h"
#include "map_test_util.h"
#include "raster_fixtures.h"

namespace ecml::geo {
namespace {

using fixtures::Options;
constexpr double kE0 = 500000.0, kN0 = 4700000.0;

TEST(SatelliteMapPixels, CheckerboardAveragesToGrey) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(1, 40, 40);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) bytes.at(0, y, x) = (x + y) % 2 ? 255 : 0;
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 0.5);
  const std::string path = dir.file("checker.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0));
  ASSERT_EQ(map.width(), 20);
  ASSERT_EQ(map.height(), 20);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 20; ++y)
      for (int x = 0; x < 20; ++x) EXPECT_NEAR(map.rgb().at(c, y, x), 0.5f, 1e-4) << c << " " << y << " " << x;
}

TEST(SatelliteMapPixels, NearestNeighbourOverviewsAreNotUsed) {
  EnsureGdalRegistered();
  if (!GDALGetDriverByName("COG")) GTEST_SKIP() << "GDAL has no COG driver here";
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(1, 512, 512);
  for (int y = 0; y < 512; ++y)
    for (int x = 0; x < 512; ++x) bytes.at(0, y, x) = (x + y) % 2 ? 255 : 0;
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 0.25);
  const std::string path = dir.file("checker_cog.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "COG",
                   {"BLOCKSIZE=128", "OVERVIEWS=AUTO", "OVERVIEW_RESAMPLING=NEAREST"});
  {
    // Nearest-neighbour overviews of a 1-px checkerboard are flat black: using them would show.
    DatasetPtr check(GDALOpen(path.c_str(), GA_ReadOnly));
    ASSERT_GT(GDALGetOverviewCount(GDALGetRasterBand(check.get(), 1)), 0) << "no overviews were built";
  }
  const SatelliteMap map = SatelliteMap::Load(path, Options(2.0));
  ASSERT_EQ(map.width(), 64);
  for (float v : map.rgb().data) ASSERT_NEAR(v, 0.5f, 1e-4);
}

TEST(SatelliteMapPixels, ShrinkingIsAreaAveragingAtFractionalRatios) {
  ecml::testing::TempDir dir;
  const int w = 50, h = 40;
  const double s = 1.0, mpp = 2.5;
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> value(0, 255);
  fixtures::Bytes bytes(1, h, w);
  for (auto& v : bytes.data) v = static_cast<std::uint8_t>(value(rng));
  const std::string path = dir.file("random.png");
  fixtures::CopyTo(fixtures::MemDataset(bytes, nullptr, "").get(), path, "PNG");
  const SatelliteMap map = SatelliteMap::Load(path, Options(mpp, s));
  ASSERT_EQ(map.width(), 20);
  ASSERT_EQ(map.height(), 16);
  // Brute force: each output pixel is the overlap-weighted mean of the source pixels it covers.
  const double r = mpp / s;
  auto overlap = [](double a0, double a1, double b0, double b1) { return std::max(0.0, std::min(a1, b1) - std::max(a0, b0)); };
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x) {
      double sum = 0, weight = 0;
      for (int sy = 0; sy < h; ++sy)
        for (int sx = 0; sx < w; ++sx) {
          const double a = overlap(x * r, (x + 1) * r, sx, sx + 1) * overlap(y * r, (y + 1) * r, sy, sy + 1);
          sum += a * bytes.at(0, sy, sx) / 255.0;
          weight += a;
        }
      EXPECT_NEAR(map.rgb().at(1, y, x), sum / weight, 1e-5) << y << " " << x;
    }
}

TEST(SatelliteMapPixels, EnlargingIsBilinear) {
  ecml::testing::TempDir dir;
  // A ramp along x at 2 m/px read at 0.5 m/px: bilinear keeps it a ramp; nearest or
  // averaging would give steps of 4 px.
  fixtures::Bytes bytes(1, 20, 60);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 60; ++x) bytes.at(0, y, x) = static_cast<std::uint8_t>(4 * x);
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 2.0);
  const std::string path = dir.file("ramp.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(0.5));
  ASSERT_EQ(map.width(), 240);
  for (int y = 8; y < map.height() - 8; y += 5)
    for (int x = 8; x < map.width() - 8; ++x) {
      const double source_x = (x + 0.5) * 0.25 - 0.5;  // in source pixel-centre units
      EXPECT_NEAR(map.rgb().at(0, y, x), 4.0 * source_x / 255.0, 1.5e-3) << x;
    }
}

TEST(SatelliteMapPixels, GreyIsReplicatedToRgb) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(1, 16, 16);
  for (int i = 0; i < 256; ++i) bytes.data[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(i);
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 1.0);
  const std::string path = dir.file("grey.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0));
  ASSERT_EQ(map.rgb().channels, 3);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 16; ++y)
      for (int x = 0; x < 16; ++x) EXPECT_NEAR(map.rgb().at(c, y, x), (16 * y + x) / 255.0, 1e-5);
}

TEST(SatelliteMapPixels, PaletteIsExpandedAndTransparentEntriesAreEmpty) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(1, 12, 12);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) bytes.at(0, y, x) = static_cast<std::uint8_t>((x / 3 + y / 3) % 4);
  DatasetPtr mem = fixtures::MemDataset(bytes, nullptr, "");
  const GDALColorEntry entries[] = {{10, 20, 30, 255}, {200, 100, 0, 255}, {0, 255, 128, 255}, {90, 90, 90, 0}};
  GDALColorTableH table = GDALCreateColorTable(GPI_RGB);
  for (int i = 0; i < 4; ++i) GDALSetColorEntry(table, i, &entries[i]);
  GDALRasterBandH band = GDALGetRasterBand(mem.get(), 1);
  GDALSetRasterColorTable(band, table);
  GDALSetRasterColorInterpretation(band, GCI_PaletteIndex);
  GDALDestroyColorTable(table);
  // PNG keeps palette transparency (tRNS); TIFF colour maps have no alpha.
  const std::string path = dir.file("palette.png");
  fixtures::CopyTo(mem.get(), path, "PNG");
  std::filesystem::remove(path + ".aux.xml");
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0, 1.0));
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) {
      const GDALColorEntry& e = entries[(x / 3 + y / 3) % 4];
      const bool transparent = e.c4 == 0;
      EXPECT_NEAR(map.rgb().at(0, y, x), transparent ? 0.0 : e.c1 / 255.0, 1e-5);
      EXPECT_NEAR(map.rgb().at(1, y, x), transparent ? 0.0 : e.c2 / 255.0, 1e-5);
      EXPECT_NEAR(map.rgb().at(2, y, x), transparent ? 0.0 : e.c3 / 255.0, 1e-5);
    }
}

TEST(SatelliteMapPixels, AlphaZeroIsEmpty) {
  ecml::testing::TempDir dir;
  fixtures::Bytes bytes(4, 10, 20);
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 20; ++x) {
      bytes.at(0, y, x) = 200;
      bytes.at(1, y, x) = 150;
      bytes.at(2, y, x) = 100;
      bytes.at(3, y, x) = x < 10 ? 0 : 255;
    }
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 1.0);
  const std::string path = dir.file("rgba.tif");
  fixtures::CopyTo(fixtures::MemDataset(bytes, &gt, "EPSG:32633").get(), path, "GTiff", {"ALPHA=YES"});
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0));
  for (int y = 0; y < 10; ++y)
    for (int x = 0; x < 20; ++x) {
      EXPECT_NEAR(map.rgb().at(0, y, x), x < 10 ? 0.0 : 200 / 255.0, 1e-5) << x;
      EXPECT_NEAR(map.rgb().at(2, y, x), x < 10 ? 0.0 : 100 / 255.0, 1e-5) << x;
    }
}

TEST(SatelliteMapPixels, SixteenBitIsScaledByItsFullRange) {
  ecml::testing::TempDir dir;
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Image image(3, 8, 9);
  for (float& v : image.data) v = u(rng);
  const std::string path = dir.file("uint16.tif");
  WriteGeoTiff(path, image, GeoTransform::NorthUp(kE0, kN0, 1.0), "EPSG:32633", GeoTiffType::kUInt16);
  const SatelliteMap map = SatelliteMap::Load(path, Options(1.0));
  for (std::size_t i = 0; i < image.data.size(); ++i) EXPECT_NEAR(map.rgb().data[i], image.data[i], 2e-5);
}

TEST(SatelliteMapPixels, FloatInUnitRangeIsKeptWideFloatIsStretched) {
  ecml::testing::TempDir dir;
  Image unit(3, 10, 10), wide(3, 10, 10);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 10; ++y)
      for (int x = 0; x < 10; ++x) {
        unit.at(c, y, x) = static_cast<float>(10 * y + x) / 99.0f * 0.8f + 0.1f * static_cast<float>(c);
        wide.at(c, y, x) = 500.0f + 10.0f * static_cast<float>(10 * y + x);  // 500 .. 1490
      }
  const GeoTransform gt = GeoTransform::NorthUp(kE0, kN0, 1.0);
  WriteGeoTiff(dir.file("unit.tif"), unit, gt, "EPSG:32633", GeoTiffType::kFloat32);
  WriteGeoTiff(dir.file("wide.tif"), wide, gt, "EPSG:32633", GeoTiffType::kFloat32);
  const SatelliteMap u = SatelliteMap::Load(dir.file("unit.tif"), Options(1.0));
  for (std::size_t i = 0; i < unit.data.size(); ++i) EXPECT_NEAR(u.rgb().data[i], unit.data[i], 1e-6);
  // 0.1st and 99.9th percentiles of the 300 values (index floor(q * 299) of the sorted list).
  const SatelliteMap w = SatelliteMap::Load(dir.file("wide.tif"), Options(1.0));
  const double lo = 500.0, hi = 500.0 + 10.0 * 99;  // index 0 and index 298 -> values 500 and 1490
  for (std::size_t i = 0; i < wide.data.size(); ++i)
    EXPECT_NEAR(w.rgb().data[i], std::clamp((wide.data[i] - lo) / (hi - lo), 0.0, 1.0), 1e-5);
}

}  // namespace
}  // namespace ecml::geo
