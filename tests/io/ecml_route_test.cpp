/// Routes in the ECML authors' layout: the real sample route reads with every scan paired to its
/// GPS, odometry and pixel label; malformed routes are refused with the file named.
#include "ecml/io/ecml_route.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml::io {
namespace {
namespace fs = std::filesystem;
using ::ecml::testing::ErrorOf;

TEST(EcmlRoute, TheSampleRoutePairsEveryScanWithItsRecords) {
  ECML_REQUIRE_SHARED(shared);
  const std::string dir = shared + "/fixtures/ecml-sample/2_2024-02-15-14-03-43_0";
  ASSERT_TRUE(IsEcmlRoute(dir));
  const EcmlRoute r = ReadEcmlRoute(dir);
  ASSERT_EQ(r.frames.size(), 5u);
  EXPECT_EQ(fs::path(r.map_path).filename(), "map_79178_96864.png");
  EXPECT_EQ(fs::path(r.frames[0].scan_path).filename(), "1708023823809435000.npy");
  EXPECT_DOUBLE_EQ(r.frames[0].lat, 42.455524725698886);
  EXPECT_DOUBLE_EQ(r.frames[0].lon, -71.26531635005034);
  EXPECT_DOUBLE_EQ(r.frames[0].utm_e, 313731.4728125349);
  EXPECT_DOUBLE_EQ(r.frames[0].label_x, 1082);
  EXPECT_DOUBLE_EQ(r.frames[0].label_y, 1121);
  // 2 atan2(qz, qw) of the first odometry record: -0.4539703529412846, 0.8910167892079057.
  EXPECT_NEAR(r.frames[0].heading_grid_rad, 2 * std::atan2(-0.4539703529412846, 0.8910167892079057), 1e-15);
  EXPECT_NEAR(r.frames[0].heading_grid_rad, -0.9425, 1e-3);
}

class BadRouteTest : public ::testing::Test {
 protected:
  void SetUp() override {
    fs::create_directories(dir_.path() / "lidar_data");
    fs::create_directories(dir_.path() / "sat_images/processed_maps64");
    std::ofstream(dir_.file("lidar_data/1.npy")) << "x";
    std::ofstream(dir_.file("lidar_data/2.npy")) << "x";
    std::ofstream(dir_.file("sat_images/processed_maps64/map_1_2.png")) << "x";
    std::ofstream(dir_.file("r_gps_synced.txt")) << "[1, 42.0, -71.0]\n[2, 42.0, -71.0]\n";
    std::ofstream(dir_.file("r_odom_synced.txt")) << "[1, 3e5, 4.7e6, 0, 1]\n[2, 3e5, 4.7e6, 0, 1]\n";
    std::ofstream(dir_.file("sat_images/pixel_gps.txt")) << "[10, 20]\n[11, 21]\n";
  }
  testing::TempDir dir_;
};

TEST_F(BadRouteTest, ReadsAWellFormedRouteAndNamesTheFileOfEachProblem) {
  EXPECT_EQ(ReadEcmlRoute(dir_.path().string()).frames.size(), 2u);
  std::ofstream(dir_.file("sat_images/pixel_gps.txt")) << "[10, 20]\n";
  EXPECT_EQ(ErrorOf([&] { ReadEcmlRoute(dir_.path().string()); }),
            "ECML route " + dir_.path().string() + ": sat_images/pixel_gps.txt has 1 records for 2 scans in lidar_data/");
  std::ofstream(dir_.file("sat_images/pixel_gps.txt")) << "[10, 20]\n[11, nan]\n";
  EXPECT_EQ(ErrorOf([&] { ReadEcmlRoute(dir_.path().string()); }),
            dir_.file("sat_images/pixel_gps.txt") + " line 2: 'nan' is not a finite number");
  std::ofstream(dir_.file("sat_images/pixel_gps.txt")) << "[10, 20]\n[11, 21]\n";
  std::ofstream(dir_.file("r_odom_synced.txt")) << "[1, 3e5, 4.7e6, 0]\n[2, 3e5, 4.7e6, 0, 1]\n";
  EXPECT_EQ(ErrorOf([&] { ReadEcmlRoute(dir_.path().string()); }),
            dir_.file("r_odom_synced.txt") + " line 1: expected 5 numbers, got 4");
  std::ofstream(dir_.file("r_odom_synced.txt")) << "[1, 3e5, 4.7e6, 0, 0]\n[2, 3e5, 4.7e6, 0, 1]\n";
  EXPECT_EQ(ErrorOf([&] { ReadEcmlRoute(dir_.path().string()); }),
            "ECML route " + dir_.path().string() + ": odometry record 1 has no rotation (qz = qw = 0)");
  std::ofstream(dir_.file("s_gps_synced.txt")) << "\n";
  EXPECT_EQ(ErrorOf([&] { ReadEcmlRoute(dir_.path().string()); }),
            "ECML route " + dir_.path().string() + ": expected one *_gps_synced.txt file, found 2");
  fs::remove(dir_.file("sat_images/pixel_gps.txt"));
  EXPECT_FALSE(IsEcmlRoute(dir_.path().string()));
}

}  // namespace
}  // namespace ecml::io
