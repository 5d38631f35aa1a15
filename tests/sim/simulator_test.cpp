#include "ecml/sim/simulator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "ecml/geo/satellite_map.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/sim/geodesy.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "testing.h"

namespace ecml::sim {
namespace {

namespace fs = std::filesystem;

World SmallTown(std::uint64_t seed) {
  ProceduralOptions o;
  o.kind = WorldKind::kTown;
  o.seed = seed;
  o.size_m = 300;
  return GenerateProceduralWorld(o);
}

SimulationOptions Fast(int frames, std::uint64_t seed) {
  SimulationOptions o;
  o.frames = frames;
  o.seed = seed;
  o.progress = false;
  o.route.min_leg_m = 60;
  o.lidar.beams = 16;
  o.lidar.azimuth_step_deg = 1.0;
  return o;
}

std::string Bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Simulator, DriveReadsBackFrameByFrameWithTheSamePose) {
  const World world = SmallTown(3);
  ecml::testing::TempDir tmp;
  const SimulationOptions options = Fast(6, 42);
  const auto drives = Simulator(options).Run(world, tmp.path().string());
  ASSERT_EQ(drives.size(), 1u);
  const io::KittiDrive drive = io::ReadKittiDrive(drives[0].dir);
  ASSERT_EQ(drive.frames.size(), 6u);

  // The same route, sensor poses and scans, recomputed.
  const auto route = RoutePlanner(options.route).Plan(world, options.frames, SubSeed(options.seed, 0));
  const CrsToLatLon geodesy(world.crs_wkt);
  const LidarRaycaster lidar(options.lidar);
  for (std::size_t f = 0; f < drive.frames.size(); ++f) {
    const io::KittiFrame& frame = drive.frames[f];
    const EastNorth en = geodesy.ToCrs({frame.oxts.lat, frame.oxts.lon});
    EXPECT_NEAR(en.easting, route[f].position.easting, 1e-4);
    EXPECT_NEAR(en.northing, route[f].position.northing, 1e-4);
    EXPECT_NEAR(std::remainder(frame.oxts.yaw - route[f].heading_rad, 2 * kPi), 0.0, 1e-9);
    const SensorPose sensor = SensorOnGround(world, route[f].position, route[f].heading_rad, 1.73);
    EXPECT_NEAR(frame.oxts.alt, sensor.up_m, 1e-6);
    EXPECT_NEAR(frame.oxts.vf, options.route.speed_mps, 0.5);
    const PointCloud read = io::ReadPointCloud(frame.scan_path);
    const PointCloud want = lidar.Scan(world, sensor, SubSeed(SubSeed(options.seed, 0), 1000003ULL + f));
    ASSERT_EQ(read.size(), want.size());
    for (std::size_t i = 0; i < read.size(); i += 97) {
      EXPECT_EQ(read.points[i].x, want.points[i].x);
      EXPECT_EQ(read.points[i].z, want.points[i].z);
      EXPECT_EQ(read.points[i].intensity, want.points[i].intensity);
    }
    if (f > 0) {
      // heading = direction of travel; frames 2 m apart at 10 m/s
      const EastNorth& a = route[f - 1].position;
      const EastNorth& b = route[f].position;
      EXPECT_NEAR(std::hypot(b.easting - a.easting, b.northing - a.northing), 2.0, 0.05);
      const double travel = std::atan2(b.northing - a.northing, b.easting - a.easting);
      EXPECT_LT(std::abs(std::remainder(travel - route[f].heading_rad, 2 * kPi)), DegToRad(10));
      EXPECT_EQ(frame.timestamp_ns - drive.frames[f - 1].timestamp_ns, 200000000);
    }
    // The vehicle drives on drivable ground.
    const PixelXY cell = world.ToCell(route[f].position);
    EXPECT_TRUE(world.drivable[world.Index(static_cast<int>(cell.x), static_cast<int>(cell.y))]);
  }
}

TEST(Simulator, SameSeedSameBytesOtherSeedOtherBytes) {
  ecml::testing::TempDir a, b, c;
  Simulator(Fast(3, 9)).Run(SmallTown(5), a.path().string());
  Simulator(Fast(3, 9)).Run(SmallTown(5), b.path().string());
  Simulator(Fast(3, 10)).Run(SmallTown(5), c.path().string());
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a.path())) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a.path());
    ASSERT_TRUE(fs::exists(b.path() / rel)) << rel;
    EXPECT_EQ(Bytes(entry.path()), Bytes(b.path() / rel)) << rel;
    ++files;
  }
  EXPECT_EQ(files, 3 + 3 + 2);  // scans, oxts records, two timestamps files
  EXPECT_NE(Bytes(a.path() / "drive_0000/oxts/data/0000000000.txt"),
            Bytes(c.path() / "drive_0000/oxts/data/0000000000.txt"));
}

TEST(Simulator, OxtsFieldsFollowTheMotion) {
  const World world = SmallTown(8);
  RouteOptions ro;
  ro.min_leg_m = 60;
  const auto route = RoutePlanner(ro).Plan(world, 40, 1);
  std::vector<SensorPose> sensors;
  for (const auto& p : route) sensors.push_back(SensorOnGround(world, p.position, p.heading_rad));
  const auto oxts = RouteToOxts(world, route, sensors);
  ASSERT_EQ(oxts.size(), 40u);
  for (std::size_t i = 0; i < oxts.size(); ++i) {
    const auto& r = oxts[i];
    EXPECT_NEAR(std::hypot(r.ve, r.vn), 10.0, 0.6);
    EXPECT_NEAR(r.vf, std::hypot(r.ve, r.vn), 0.3);
    EXPECT_NEAR(r.az, 9.81, 1e-9);
    EXPECT_EQ(r.numsats, 11);
    EXPECT_GT(r.lat, 44.0);  // UTM 10N, around Eugene, Oregon
    EXPECT_LT(r.lat, 44.5);
    EXPECT_GT(r.lon, -123.5);
    EXPECT_LT(r.lon, -122.5);
  }
}

TEST(Simulator, WrittenMapAndDriveLineUp) {
  const World world = SmallTown(4);
  ecml::testing::TempDir tmp;
  WriteWorldRasters(world, tmp.path().string(), "map.tif");
  const auto drives = Simulator(Fast(4, 1)).Run(world, tmp.path().string());
  // The output folder is itself a raster world.
  const World back = LoadRasterWorld(tmp.path().string());
  EXPECT_EQ(back.dsm.data, world.dsm.data);
  EXPECT_EQ(back.transform.gt, world.transform.gt);
  for (std::size_t i = 0; i < world.rgb.data.size(); i += 101) ASSERT_NEAR(back.rgb.data[i], world.rgb.data[i], 0.5f / 255 + 1e-6f);
  // The satellite map as the localizer loads it: each OXTS lat/lon lands on the pose's pixel.
  geo::MapLoadOptions mo;
  mo.mpp = 0.5;
  const geo::SatelliteMap map = geo::SatelliteMap::Load(tmp.file("map.tif"), mo);
  EXPECT_EQ(map.crs_name(), "EPSG:32610");
  const io::KittiDrive drive = io::ReadKittiDrive(drives[0].dir);
  const auto route = RoutePlanner(Fast(4, 1).route).Plan(world, 4, SubSeed(1, 0));
  for (std::size_t f = 0; f < drive.frames.size(); ++f) {
    const PixelXY from_oxts = map.LatLonToPixel({drive.frames[f].oxts.lat, drive.frames[f].oxts.lon});
    const PixelXY want = world.ToCell(route[f].position);
    EXPECT_NEAR(from_oxts.x, want.x, 0.02);
    EXPECT_NEAR(from_oxts.y, want.y, 0.02);
  }
}

TEST(SensorRandomization, EveryFrameDrawsItsOwnSensorWithinTheRanges) {
  SensorRandomization r;
  r.enabled = true;
  std::set<int> beams;
  for (std::uint64_t seed = 0; seed < 200; ++seed) {
    const FrameSensor s = DrawFrameSensor(r, LidarOptions{}, seed);
    EXPECT_GE(s.lidar.beams, r.min_beams);
    EXPECT_LE(s.lidar.beams, r.max_beams);
    EXPECT_GE(s.height_m, r.min_height_m);
    EXPECT_LE(s.height_m, r.max_height_m);
    EXPECT_GE(s.lidar.azimuth_step_deg, r.min_azimuth_step_deg);
    EXPECT_LE(s.lidar.azimuth_step_deg, r.max_azimuth_step_deg);
    EXPECT_LT(s.lidar.min_elevation_deg, s.lidar.max_elevation_deg);
    EXPECT_LE(static_cast<int>(s.occluders.size()), r.max_occluders);
    EXPECT_EQ(s.lidar.max_range_m, LidarOptions{}.max_range_m);  // not randomized
    beams.insert(s.lidar.beams);
    const FrameSensor again = DrawFrameSensor(r, LidarOptions{}, seed);
    EXPECT_EQ(again.lidar.beams, s.lidar.beams);
    EXPECT_EQ(again.height_m, s.height_m);
  }
  EXPECT_GT(beams.size(), 50u);
}

TEST(SensorRandomization, OccluderHidesOnlyItsSectorBeyondItsRange) {
  PointCloud cloud;
  cloud.has_intensity = true;
  for (double az = -170; az <= 180; az += 10)
    for (double range : {2.0, 8.0, 20.0})
      cloud.points.push_back({static_cast<float>(range * std::cos(az * kPi / 180)),
                              static_cast<float>(range * std::sin(az * kPi / 180)), 0.5f, 0.3f});
  // A sector 20 deg wide around +90 deg (left), from 5 m on: hides the 8 and 20 m points at
  // 80, 90 and 100 deg.
  const PointCloud out = Occlude(cloud, {{kPi / 2, 10.5 * kPi / 180, 5.0}});
  EXPECT_EQ(out.size(), cloud.size() - 6);
  EXPECT_TRUE(out.has_intensity);
  for (const auto& p : out.points) {
    const double az = std::atan2(p.y, p.x) * 180 / kPi, range = std::hypot(p.x, p.y);
    EXPECT_FALSE(range > 5 && az > 79 && az < 101) << az << " deg, " << range << " m";
  }
}

TEST(Simulator, RandomizedSensorLogsEachFramesSensorAndChangesTheScans) {
  const World world = SmallTown(5);
  testing::TempDir fixed_dir, random_dir;
  SimulationOptions o = Fast(4, 9);
  Simulator(o).Run(world, fixed_dir.path().string());
  o.randomize.enabled = true;
  o.randomize.min_azimuth_step_deg = 0.8;  // keep the test fast
  o.randomize.max_azimuth_step_deg = 1.5;
  o.randomize.max_beams = 48;
  Simulator(o).Run(world, random_dir.path().string());
  std::ifstream log(random_dir.path() / "drive_0000" / "sensors.csv");
  ASSERT_TRUE(log) << "no sensors.csv";
  std::string line;
  std::getline(log, line);
  EXPECT_EQ(line.rfind("frame,beams,", 0), 0u) << line;
  int rows = 0;
  std::set<std::string> beams;
  while (std::getline(log, line)) {
    ++rows;
    beams.insert(line.substr(line.find(',') + 1, line.find(',', line.find(',') + 1) - line.find(',') - 1));
  }
  EXPECT_EQ(rows, 4);
  EXPECT_GT(beams.size(), 1u);
  EXPECT_FALSE(fs::exists(fixed_dir.path() / "drive_0000" / "sensors.csv"));
  // Same routes (the route seed is unchanged), other scans.
  const auto fixed = io::ReadKittiDrive((fixed_dir.path() / "drive_0000").string());
  const auto randomized = io::ReadKittiDrive((random_dir.path() / "drive_0000").string());
  ASSERT_EQ(fixed.frames.size(), randomized.frames.size());
  EXPECT_DOUBLE_EQ(fixed.frames[0].oxts.lat, randomized.frames[0].oxts.lat);
  EXPECT_NE(io::ReadPointCloud(fixed.frames[0].scan_path).size(), io::ReadPointCloud(randomized.frames[0].scan_path).size());
}

TEST(Simulator, RejectsBadOptions) {
  SimulationOptions o;
  o.frames = 0;
  try {
    Simulator{o};
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("frames must be at least 1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::sim
