#include "ecml/sim/raster_world.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "ecml/geo/geotiff_writer.h"
#include "ecml/sim/lidar_raycaster.h"
#include "ecml/sim/raster_io.h"
#include "ecml/sim/route_planner.h"
#include "ecml/sim/simulator.h"
#include "sim_worlds.h"
#include "testing.h"

namespace ecml::sim {
namespace {

namespace fs = std::filesystem;

/// A 120 x 80 cell folder: a 6 m building, a black no-data strip, a pond without returns.
World WriteFolder(const std::string& dir) {
  World w = testing::FlatWorld(120, 80);
  const EastNorth o = w.ToCrs({0, 80});  // south-west corner
  testing::AddBox(w, o.easting + 20, o.northing + 10, o.easting + 30, o.northing + 20, 6.0);
  w.density = Image(1, 80, 120, 4.0f);
  for (int r = 0; r < 80; ++r) {
    for (int c = 0; c < 5; ++c)
      for (int k = 0; k < 3; ++k) w.rgb.at(k, r, c) = 0;
    for (int c = 100; c < 110; ++c) w.density.at(0, r, c) = 0;
  }
  WriteWorldRasters(w, dir, "ortho.tif");
  return w;
}

TEST(RasterWorld, LoadsAFolderAndFindsDrivableGround) {
  ecml::testing::TempDir tmp;
  const World src = WriteFolder(tmp.path().string());
  const World w = LoadRasterWorld(tmp.path().string());
  ASSERT_EQ(w.width(), 120);
  ASSERT_EQ(w.height(), 80);
  EXPECT_DOUBLE_EQ(w.mpp, 0.5);
  EXPECT_EQ(w.transform.gt, src.transform.gt);
  EXPECT_FALSE(w.crs_wkt.empty());
  for (std::size_t i = 0; i < src.dsm.data.size(); ++i) ASSERT_FLOAT_EQ(w.dsm.data[i], src.dsm.data[i]);
  EXPECT_NEAR(w.rgb.at(0, 40, 60), 0.4f, 1.0f / 255);
  EXPECT_NEAR(w.intensity.at(0, 40, 60), 0.2f, 1e-5);
  // building, image no-data and water are not drivable; the open ground is
  const PixelXY roof = w.ToCell({src.ToCrs({0, 80}).easting + 25, src.ToCrs({0, 80}).northing + 15});
  EXPECT_FALSE(w.drivable[w.Index(static_cast<int>(roof.x), static_cast<int>(roof.y))]);
  EXPECT_FALSE(w.drivable[w.Index(2, 40)]);
  EXPECT_FALSE(w.drivable[w.Index(105, 40)]);
  EXPECT_TRUE(w.drivable[w.Index(70, 40)]);
  EXPECT_GT(w.road[w.Index(70, 40)], 0.9f);  // grey and smooth
  // the lidar gets no return from the pond
  const PointCloud cloud = LidarRaycaster().Scan(w, SensorOnGround(w, w.ToCrs({90, 40}), 0.0), 1);
  ASSERT_GT(cloud.size(), 1000u);
  for (const Point& p : cloud.points) EXPECT_FALSE(p.x > 5.1 && p.x < 9.9 && std::abs(p.y) < 3) << p.x;
}

TEST(RasterWorld, WrittenBesideEveryWorldIsWhatStandsMoreThanTwoMetresAboveTheGround) {
  ecml::testing::TempDir tmp;
  World w = testing::FlatWorld(40, 30);
  testing::AddBox(w, 490002, 4879990, 490008, 4879995, 6.0);   // a house
  testing::AddBox(w, 490012, 4879990, 490016, 4879995, 1.0);   // a hedge: below the threshold
  WriteWorldRasters(w, tmp.path().string());
  const Raster occupancy = ReadRaster(tmp.file(kOccupancyFile));
  ASSERT_EQ(occupancy.image.width, 40);
  ASSERT_EQ(occupancy.image.height, 30);
  EXPECT_EQ(occupancy.transform.gt, w.transform.gt);
  int tall = 0;
  for (int r = 0; r < 30; ++r)
    for (int c = 0; c < 40; ++c) {
      const bool house = w.dsm.at(0, r, c) - w.dtm.at(0, r, c) > 5;
      EXPECT_EQ(occupancy.image.at(0, r, c), house ? 255.0f : 0.0f) << r << " " << c;
      tall += house;
    }
  EXPECT_GT(tall, 50);
}

TEST(RasterWorld, RegionOfInterestInMetresAndPixels) {
  ecml::testing::TempDir tmp;
  const World src = WriteFolder(tmp.path().string());
  RasterWorldOptions o;
  o.roi = std::array<double, 4>{10, 20, 60, 70};
  o.roi_in_pixels = true;
  const World px = LoadRasterWorld(tmp.path().string(), o);
  EXPECT_EQ(px.width(), 50);
  EXPECT_EQ(px.height(), 50);
  EXPECT_DOUBLE_EQ(px.transform.gt[0], src.transform.gt[0] + 10 * 0.5);
  EXPECT_DOUBLE_EQ(px.transform.gt[3], src.transform.gt[3] - 20 * 0.5);
  EXPECT_FLOAT_EQ(px.dsm.at(0, 0, 0), src.dsm.at(0, 20, 10));
  const EastNorth a = src.ToCrs({10, 70}), b = src.ToCrs({60, 20});
  o.roi = std::array<double, 4>{a.easting, a.northing, b.easting, b.northing};
  o.roi_in_pixels = false;
  const World m = LoadRasterWorld(tmp.path().string(), o);
  EXPECT_EQ(m.transform.gt, px.transform.gt);
  EXPECT_EQ(m.width(), 50);
  o.roi = std::array<double, 4>{0, 0, 5, 5};
  o.roi_in_pixels = true;
  try {
    LoadRasterWorld(tmp.path().string(), o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("leaves less than 16 x 16 cells"), std::string::npos) << e.what();
  }
}

TEST(RasterWorld, ExcludedRegionKeepsRoutesOut) {
  ecml::testing::TempDir tmp;
  WriteFolder(tmp.path().string());
  World w = LoadRasterWorld(tmp.path().string());
  const EastNorth west = w.ToCrs({0, 80}), mid = w.ToCrs({60, 0});
  ExcludeRegion(w, west.easting, west.northing, mid.easting, mid.northing, 0);
  RouteOptions ro;
  ro.min_leg_m = 10;
  ro.grid_m = 1;
  ro.smoothing_m = 2;
  ro.spacing_m = 1;
  const auto route = RoutePlanner(ro).Plan(w, 20, 3);
  ASSERT_GE(route.size(), 20u) << "no route: the test proves nothing";
  for (const auto& p : route) EXPECT_GT(p.position.easting, mid.easting);
  // The same world without the exclusion has routes west of it: the exclusion is what kept them out.
  const World open = LoadRasterWorld(tmp.path().string());
  bool west_of_mid = false;
  for (std::uint64_t seed = 1; seed <= 8 && !west_of_mid; ++seed)
    for (const auto& p : RoutePlanner(ro).Plan(open, 20, seed)) west_of_mid |= p.position.easting < mid.easting;
  EXPECT_TRUE(west_of_mid);
}

TEST(RasterWorld, ScatteredCellsWithoutReturnsStayDrivableWaterDoesNot) {
  World w = testing::FlatWorld(120, 80);
  w.density = Image(1, 80, 120, 4.0f);
  // Airborne lidar leaves single empty cells (every third one here, west half); a pond leaves
  // a whole area (10 x 20 cells, east).
  for (int r = 0; r < 80; ++r)
    for (int c = 0; c < 60; ++c)
      if (r % 3 == 0 && c % 3 == 0) w.density.at(0, r, c) = 0;
  for (int r = 30; r < 50; ++r)
    for (int c = 90; c < 100; ++c) w.density.at(0, r, c) = 0;
  DeriveDrivable(w);
  EXPECT_TRUE(w.drivable[w.Index(30, 30)]);  // an empty cell among returns
  EXPECT_TRUE(w.drivable[w.Index(31, 31)]);
  EXPECT_FALSE(w.drivable[w.Index(95, 40)]);  // the pond
  EXPECT_TRUE(w.drivable[w.Index(110, 40)]);
}

TEST(RasterWorld, DrivesSpreadOverSeparateDrivablePieces) {
  // Two 40 x 60 m yards with a wall between them: a single piece per route, but the drives
  // of different seeds use both (the planner used to keep only the largest piece).
  World w = testing::FlatWorld(200, 120);
  const EastNorth sw = w.ToCrs({0, 120});
  testing::AddBox(w, sw.easting + 48, sw.northing, sw.easting + 52, sw.northing + 60, 3.0);
  RouteOptions ro;
  ro.min_leg_m = 20;
  ro.spacing_m = 2;
  const DrivablePieces pieces = RoutePlanner(ro).Pieces(w);
  EXPECT_EQ(pieces.pieces, 2);
  EXPECT_EQ(pieces.route_pieces, 2);
  EXPECT_GT(pieces.drivable_share, 0.8);
  EXPECT_LT(pieces.largest_m2, 0.5 * 100 * 60);
  int west = 0, east = 0;
  for (std::uint64_t seed = 0; seed < 12; ++seed) {
    const auto route = RoutePlanner(ro).Plan(w, 10, seed);
    ASSERT_EQ(route.size(), 10u);
    const bool is_west = route.front().position.easting < sw.easting + 50;
    for (const auto& p : route) EXPECT_EQ(p.position.easting < sw.easting + 50, is_west) << "a route crossed the wall";
    (is_west ? west : east) += 1;
  }
  EXPECT_GT(west, 0);
  EXPECT_GT(east, 0);
}

TEST(RasterWorld, MissingOrMismatchedFilesAreNamed) {
  ecml::testing::TempDir tmp;
  WriteFolder(tmp.path().string());
  const World other = testing::FlatWorld(60, 80);
  geo::WriteGeoTiff(tmp.file("dtm.tif"), other.dtm, other.transform, other.crs_wkt, geo::GeoTiffType::kFloat32);
  try {
    LoadRasterWorld(tmp.path().string());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dtm.tif: is 60 x 80 cells, but the DSM is 120 x 80"), std::string::npos) << e.what();
  }
  fs::remove(tmp.file("dtm.tif"));
  try {
    LoadRasterWorld(tmp.path().string());
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dtm.tif is missing"), std::string::npos) << e.what();
  }
}

TEST(RasterWorld, AutzenWestGivesPlausibleScans) {
  ECML_REQUIRE_SHARED(shared);
  const std::string dir = shared + "/data/autzen-west";
  if (!fs::exists(dir + "/dsm.tif")) GTEST_SKIP() << dir << " not found";
  RasterWorldOptions o;
  o.roi = std::array<double, 4>{200, 900, 1200, 1900};  // a 500 m x 500 m block, pixels
  o.roi_in_pixels = true;
  const World w = LoadRasterWorld(dir, o);
  EXPECT_EQ(w.crs_wkt.find("UTM zone 10N") != std::string::npos, true);
  RouteOptions ro;
  ro.spacing_m = 30;
  const auto route = RoutePlanner(ro).Plan(w, 4, 7);
  const LidarRaycaster lidar;
  for (const auto& pose : route) {
    const SensorPose s = SensorOnGround(w, pose.position, pose.heading_rad);
    const PointCloud cloud = lidar.Scan(w, s, 1);
    int above = 0;
    for (const Point& p : cloud.points) above += p.z > 0;
    std::printf("autzen frame at E %.1f N %.1f: %zu points, %d above the sensor\n", pose.position.easting,
                pose.position.northing, cloud.size(), above);
    // A real HDL-64E gives ~120k points; most beams point down and hit the ground.
    EXPECT_GT(cloud.size(), 40000u);
    EXPECT_LT(cloud.size(), static_cast<std::size_t>(lidar.RaysPerScan()));
    const PixelXY c = w.ToCell(pose.position);
    EXPECT_LT(w.dsm.at(0, static_cast<int>(c.y), static_cast<int>(c.x)) - w.dtm.at(0, static_cast<int>(c.y), static_cast<int>(c.x)), 0.5);
  }
}

TEST(RasterWorld, WindingRoutesAreLongEnoughAfterSmoothing) {
  ECML_REQUIRE_SHARED(shared);
  const std::string dir = shared + "/data/autzen-west";
  if (!fs::exists(dir + "/dsm.tif")) GTEST_SKIP() << dir << " not found";
  // The land-use protocol's river band (986-1,366 m from the north edge), where the paths between
  // the river and the tree belts wind: smoothing shortened drive 3 of seed 31 to 30 of 31 poses.
  RasterWorldOptions o;
  o.roi = std::array<double, 4>{0, 1972, 1260, 2732};
  o.roi_in_pixels = true;
  const World w = LoadRasterWorld(dir, o);
  RouteOptions ro;
  ro.spacing_m = 5;
  for (int drive : {3, 0, 1}) {
    const auto route = RoutePlanner(ro).Plan(w, 30, SubSeed(31, static_cast<std::uint64_t>(drive)));
    ASSERT_EQ(route.size(), 30u) << "drive " << drive;
    for (std::size_t i = 1; i < route.size(); ++i)  // frames 5 m apart along the path: chords no longer
      EXPECT_LE(std::hypot(route[i].position.easting - route[i - 1].position.easting,
                           route[i].position.northing - route[i - 1].position.northing),
                5.0 + 1e-6);
  }
}

}  // namespace
}  // namespace ecml::sim
