#pragma once
/// Simulator: plans routes on a world, ray casts one scan per frame and writes each route as a
/// KITTI raw drive folder (OUT/drive_NNNN/{velodyne_points,oxts}), next to the world's rasters.
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/io/oxts.h"
#include "ecml/sim/lidar_raycaster.h"
#include "ecml/sim/route_planner.h"
#include "ecml/sim/world.h"

namespace ecml::sim {

struct SimulationOptions {
  int frames = 100;               ///< frames per drive
  int drives = 1;                 ///< routes (drive folders) to write
  std::uint64_t seed = 0;         ///< routes, noise and timestamps derive from it
  double sensor_height_m = 1.73;  ///< lidar above the ground model
  RouteOptions route;             ///< where and how the vehicle moves
  LidarOptions lidar;             ///< the sensor
  bool progress = true;           ///< a ProgressBar over frames on stderr
};

struct DriveSummary {
  std::string dir;
  int frames = 0;
  std::size_t points = 0;      ///< all points written
  double scan_seconds = 0;     ///< time spent ray casting
};

/// A route's OXTS records: lat/lon/alt from the sensor pose, yaw = heading (0 = east, CCW),
/// velocities, accelerations and rates from the motion (gravity in az/au, as KITTI does).
std::vector<io::OxtsRecord> RouteToOxts(const World& world, const std::vector<RoutePose>& route,
                                        const std::vector<SensorPose>& sensors);

/// Nanosecond UTC timestamp of `time_s` into drive `drive`: a fixed epoch plus an offset from the seed.
std::int64_t DriveTimestampNs(std::uint64_t seed, int drive, double time_s);

/// Derives an independent seed for a sub-task (drive, frame) from a parent seed (SplitMix64).
std::uint64_t SubSeed(std::uint64_t seed, std::uint64_t index);

class Simulator {
 public:
  explicit Simulator(SimulationOptions options);
  /// Writes OUT/drive_0000 ... for `world`; returns what each drive holds.
  std::vector<DriveSummary> Run(const World& world, const std::string& out_dir) const;

 private:
  const SimulationOptions options_;
};

}  // namespace ecml::sim
