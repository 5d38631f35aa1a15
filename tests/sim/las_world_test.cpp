#include "ecml/sim/las_world.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <vector>

#include "ecml/geo/geotiff_writer.h"
#include "ecml/sim/raster_io.h"
#include "ecml/sim/raster_world.h"
#include "sim_worlds.h"
#include "testing.h"

namespace ecml::sim {
namespace {

struct LasPoint {
  double x, y, z;
  std::uint16_t intensity;
};

template <typename T>
void Put(std::vector<char>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

/// A LAS 1.2 file, point format 0, with a GeoKeyDirectory naming `epsg` (0 = no CRS record).
void WriteLas(const std::string& path, const std::vector<LasPoint>& pts, int epsg) {
  const std::size_t header = 227, vlr = epsg ? 54 + 24 : 0;
  std::vector<char> b(header + vlr + pts.size() * 20, 0);
  std::memcpy(b.data(), "LASF", 4);
  b[24] = 1, b[25] = 2;
  Put<std::uint16_t>(b, 94, header);
  Put<std::uint32_t>(b, 96, static_cast<std::uint32_t>(header + vlr));
  Put<std::uint32_t>(b, 100, epsg ? 1 : 0);
  b[104] = 0;
  Put<std::uint16_t>(b, 105, 20);
  Put<std::uint32_t>(b, 107, static_cast<std::uint32_t>(pts.size()));
  Put<std::uint32_t>(b, 111, static_cast<std::uint32_t>(pts.size()));
  const double scale = 0.001, off[3] = {490000, 4879000, 0};
  for (int k = 0; k < 3; ++k) Put<double>(b, 131 + 8 * k, scale), Put<double>(b, 155 + 8 * k, off[k]);
  double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
  for (const auto& p : pts) {
    const double v[3] = {p.x, p.y, p.z};
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], v[k]), hi[k] = std::max(hi[k], v[k]);
  }
  for (int k = 0; k < 3; ++k) Put<double>(b, 179 + 16 * k, hi[k]), Put<double>(b, 187 + 16 * k, lo[k]);
  if (epsg) {
    std::memcpy(b.data() + header + 2, "LASF_Projection", 15);
    Put<std::uint16_t>(b, header + 18, 34735);
    Put<std::uint16_t>(b, header + 20, 24);
    const std::uint16_t keys[12] = {1, 1, 0, 2, 1024, 0, 1, 1, 3072, 0, 1, static_cast<std::uint16_t>(epsg)};
    std::memcpy(b.data() + header + 54, keys, sizeof keys);
  }
  std::size_t at = header + vlr;
  for (const auto& p : pts) {
    Put<std::int32_t>(b, at, static_cast<std::int32_t>(std::lround((p.x - off[0]) / scale)));
    Put<std::int32_t>(b, at + 4, static_cast<std::int32_t>(std::lround((p.y - off[1]) / scale)));
    Put<std::int32_t>(b, at + 8, static_cast<std::int32_t>(std::lround((p.z - off[2]) / scale)));
    Put<std::uint16_t>(b, at + 12, p.intensity);
    at += 20;
  }
  std::ofstream(path, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
}

TEST(LasWorld, RasterizesASurveyOntoTheOrthophotoGrid) {
  ecml::testing::TempDir tmp;
  // Orthophoto: 200 x 200 cells at 0.5 m, EPSG:32610, north-west corner (490000, 4879100).
  World ortho = testing::FlatWorld(200, 200);
  ortho.transform = geo::GeoTransform{{490000.0, 0.5, 0, 4879100.0, 0, -0.5}};
  geo::WriteGeoTiff(tmp.file("ortho.tif"), ortho.rgb, ortho.transform, "EPSG:32610", geo::GeoTiffType::kByte);
  // Survey: ground at 100 m every 0.25 m over 60 x 60 m, a 10 x 10 m roof at 108 m.
  std::vector<LasPoint> pts;
  for (double y = 4879020.125; y < 4879080; y += 0.25)
    for (double x = 490010.125; x < 490070; x += 0.25) {
      const bool roof = x > 490030 && x < 490040 && y > 4879050 && y < 4879060;
      pts.push_back({x, y, roof ? 108.0 : 100.0 + 0.01 * (x - 490010), static_cast<std::uint16_t>(roof ? 200 : 50)});
    }
  WriteLas(tmp.file("survey.las"), pts, 32610);
  LasRasterOptions o;
  o.verbose = false;
  o.dtm_window_m = 20;
  const World w = BuildWorldFromLas(tmp.file("survey.las"), tmp.file("ortho.tif"), o);
  // cropped to the points: 60 m / 0.5 m = 120 cells, origin on the ortho's grid
  EXPECT_EQ(w.width(), 120);
  EXPECT_EQ(w.height(), 120);
  EXPECT_DOUBLE_EQ(w.transform.gt[0], 490010.0);
  EXPECT_DOUBLE_EQ(w.transform.gt[3], 4879080.0);
  const PixelXY roof = w.ToCell({490035.1, 4879055.1});
  const int rc = static_cast<int>(roof.x), rr = static_cast<int>(roof.y);
  EXPECT_NEAR(w.dsm.at(0, rr, rc), 108.0, 1e-3);
  EXPECT_NEAR(w.dtm.at(0, rr, rc), 100.25, 0.2);  // the opening removes the building
  EXPECT_NEAR(w.density.at(0, rr, rc), 4.0, 1e-6);  // 0.25 m spacing: 2 x 2 points per cell
  EXPECT_NEAR(w.intensity.at(0, rr, rc), 200.0 / 255, 1e-4);
  const PixelXY open = w.ToCell({490015.1, 4879025.1});
  EXPECT_NEAR(w.dsm.at(0, static_cast<int>(open.y), static_cast<int>(open.x)), 100.05, 0.01);
  EXPECT_NEAR(w.dtm.at(0, static_cast<int>(open.y), static_cast<int>(open.x)), 100.05, 0.06);
  EXPECT_FALSE(w.drivable[w.Index(rc, rr)]);
  EXPECT_TRUE(w.drivable[w.Index(static_cast<int>(open.x), static_cast<int>(open.y))]);
  // and the folder written from it loads back as a raster world
  WriteWorldRasters(w, tmp.file("world"), "ortho.tif");
  const World back = LoadRasterWorld(tmp.file("world"));
  EXPECT_FLOAT_EQ(back.dsm.at(0, rr, rc), w.dsm.at(0, rr, rc));
  EXPECT_FLOAT_EQ(back.density.at(0, rr, rc), 4.0f);
}

TEST(LasWorld, NoOverlapIsAnError) {
  ecml::testing::TempDir tmp;
  World ortho = testing::FlatWorld(50, 50);
  geo::WriteGeoTiff(tmp.file("ortho.tif"), ortho.rgb, ortho.transform, "EPSG:32610", geo::GeoTiffType::kByte);
  WriteLas(tmp.file("far.las"), {{500000, 4800000, 1, 1}, {500010, 4800010, 2, 1}}, 32610);
  LasRasterOptions o;
  o.verbose = false;
  try {
    BuildWorldFromLas(tmp.file("far.las"), tmp.file("ortho.tif"), o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("overlap less than 16 x 16 pixels"), std::string::npos) << e.what();
  }
}

TEST(LasWorld, AutzenTrimInFeetMatchesTheSharedSurfaceModel) {
  ECML_REQUIRE_SHARED(shared);
  const std::string las = shared + "/fixtures/las/autzen_trim.las", dir = shared + "/data/autzen-west";
  if (!std::filesystem::exists(las) || !std::filesystem::exists(dir + "/ortho.tif")) GTEST_SKIP() << "files not found";
  LasRasterOptions o;
  o.verbose = false;
  const World w = BuildWorldFromLas(las, dir + "/ortho.tif", o);
  // The shared DSM was rasterized from the full survey (EPSG:2994 feet -> EPSG:26910 metres) on
  // the same grid: cells the trimmed survey measured should agree closely.
  const Raster ref_info = ReadRasterInfo(dir + "/dsm.tif");
  const int col0 = static_cast<int>(std::lround((w.transform.gt[0] - ref_info.transform.gt[0]) / 0.5));
  const int row0 = static_cast<int>(std::lround((ref_info.transform.gt[3] - w.transform.gt[3]) / 0.5));
  const Raster ref = ReadRaster(dir + "/dsm.tif", {col0, row0, w.width(), w.height()});
  std::vector<float> err;
  for (int r = 0; r < w.height(); ++r)
    for (int c = 0; c < w.width(); ++c)
      if (w.density.at(0, r, c) > 0) err.push_back(std::abs(w.dsm.at(0, r, c) - ref.image.at(0, r, c)));
  ASSERT_GT(err.size(), 20000u);
  std::nth_element(err.begin(), err.begin() + err.size() / 2, err.end());
  const float median = err[err.size() / 2];
  std::printf("autzen_trim: %d x %d cells, %zu measured, median |dsm - shared dsm| = %.3f m\n", w.width(), w.height(),
              err.size(), median);
  EXPECT_LT(median, 0.3f);
  // A sparse survey (about 2 points per m^2) still leaves most open ground drivable: empty
  // single cells are not mistaken for water.
  std::size_t drivable = 0;
  for (auto d : w.drivable) drivable += d;
  std::printf("autzen_trim: %.1f %% drivable\n", 100.0 * drivable / w.drivable.size());
  EXPECT_GT(drivable, w.drivable.size() / 5);
}

}  // namespace
}  // namespace ecml::sim
