#pragma once
/// LidarRaycaster: a spinning multi-beam lidar (default HDL-64E-like) ray cast against the
/// world's DSM as a 2.5D height field of flat-topped cell columns, with occlusion: a grid march
/// (DDA) along each ray stops at the first column whose wall or top it meets, so near-horizontal
/// beams hit walls and upward beams hit canopies. Range noise, dropout, no return from water
/// (density 0) or past the maximum range; intensity from the world's intensity raster.
#include <cstdint>

#include "ecml/core/point_cloud.h"
#include "ecml/sim/world.h"

namespace ecml::sim {

struct LidarOptions {
  int beams = 64;                     ///< lasers, evenly spread in elevation
  double max_elevation_deg = 2.0;     ///< top beam, degrees above the horizon
  double min_elevation_deg = -24.8;   ///< bottom beam
  double azimuth_step_deg = 0.17;     ///< firing step around the spin axis
  double max_range_m = 120.0;         ///< no return beyond
  double min_range_m = 2.0;           ///< returns nearer than this (the ego vehicle) are dropped
  double range_noise_m = 0.02;        ///< Gaussian range noise, standard deviation
  double dropout = 0.02;              ///< probability that a return is lost
  double default_intensity = 0.3;     ///< reflectance when the world has no intensity raster
};

/// The sensor's pose in the world: position in CRS metres (up = the DSM's vertical datum) and
/// attitude as KITTI OXTS angles (roll: left side up, pitch: front down, yaw: CCW from east).
struct SensorPose {
  EastNorth position;
  double up_m = 0;
  double roll_rad = 0, pitch_rad = 0, yaw_rad = 0;
};

/// The pose of a sensor `height_m` above the DTM at `position`, facing `heading_rad`, with roll
/// and pitch following the ground's slope over a car-sized footprint.
SensorPose SensorOnGround(const World& world, EastNorth position, double heading_rad, double height_m = 1.73);

class LidarRaycaster {
 public:
  explicit LidarRaycaster(LidarOptions options = {});
  const LidarOptions& options() const { return options_; }
  /// Rays per scan (beams x azimuth steps).
  int RaysPerScan() const;

  /// One full revolution; points in the vehicle frame (x forward, y left, z up, sensor at the
  /// origin), intensity in [0, 1]. Deterministic for a given `seed`.
  PointCloud Scan(const World& world, const SensorPose& pose, std::uint64_t seed) const;

 private:
  const LidarOptions options_;
};

}  // namespace ecml::sim
