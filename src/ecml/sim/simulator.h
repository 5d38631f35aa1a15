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

/// Sensor randomization: every frame draws its own sensor, uniformly within these
/// ranges: beams, vertical field of view (top and bottom beam), azimuth step, mounting height,
/// range noise and dropout; and 0..max_occluders sectors of the scan hidden behind a near object
/// (another vehicle: every return of the sector beyond the object's range is lost).
struct SensorRandomization {
  bool enabled = false;
  int min_beams = 16, max_beams = 128;
  double min_top_deg = 2.0, max_top_deg = 15.0;         ///< top beam, degrees above the horizon
  double min_bottom_deg = -30.0, max_bottom_deg = -15.0;  ///< bottom beam
  double min_azimuth_step_deg = 0.1, max_azimuth_step_deg = 0.4;
  double min_height_m = 1.4, max_height_m = 2.4;
  double max_range_noise_m = 0.05;
  double max_dropout = 0.3;
  int max_occluders = 3;
  double min_occluder_width_deg = 5, max_occluder_width_deg = 40;
  double min_occluder_range_m = 3, max_occluder_range_m = 15;
};

/// One frame's sensor under `r` (deterministic for `seed`): the lidar (`base` with the drawn
/// fields replaced), the mounting height and the occluded sectors (centre, half width in
/// radians, range in metres).
struct FrameSensor {
  LidarOptions lidar;
  double height_m = 1.73;
  struct Occluder {
    double azimuth_rad = 0, half_width_rad = 0, range_m = 0;
  };
  std::vector<Occluder> occluders;
};
FrameSensor DrawFrameSensor(const SensorRandomization& r, const LidarOptions& base, std::uint64_t seed);

/// `cloud` without the returns hidden by `occluders` (azimuth within a sector, farther than it).
PointCloud Occlude(const PointCloud& cloud, const std::vector<FrameSensor::Occluder>& occluders);

struct SimulationOptions {
  int frames = 100;               ///< frames per drive
  int drives = 1;                 ///< routes (drive folders) to write
  std::uint64_t seed = 0;         ///< routes, noise and timestamps derive from it
  double sensor_height_m = 1.73;  ///< lidar above the ground model
  RouteOptions route;             ///< where and how the vehicle moves
  LidarOptions lidar;             ///< the sensor
  SensorRandomization randomize;  ///< when enabled, each frame draws its own sensor around `lidar`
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
