#pragma once
/// One entry point for every point-cloud format ecml reads. The format is chosen by the file's
/// magic bytes first, then by its extension. Every reader drops non-finite points (counted in
/// PointCloud::dropped_nonfinite) and throws ecml::Error naming the file and the problem for an
/// empty, truncated or malformed file; a cloud is never returned partially.
#include <cstdint>
#include <string>

#include "ecml/core/point_cloud.h"

namespace ecml::io {

enum class CloudFormat { kKittiBin, kPcd, kNpy, kLas };

/// Ceilings checked before memory is allocated: a header that claims more is refused as corrupt,
/// with a message naming the file and the limit.
struct ReadLimits {
  /// The most points any reader supports: its size arithmetic is bounded by it, so a larger
  /// max_points counts as this one.
  static constexpr std::uint64_t kMostPoints = std::uint64_t{1} << 31;
  std::uint64_t max_points = kMostPoints;  ///< points per cloud (a lidar scan: ~10^5)
  /// The ceiling in effect: max_points, at most kMostPoints.
  std::uint64_t points() const { return max_points < kMostPoints ? max_points : kMostPoints; }
};

/// Detects the format of `path` (magic, then extension); throws for unknown/LAZ files.
CloudFormat DetectCloudFormat(const std::string& path);

/// Reads any supported point cloud.
PointCloud ReadPointCloud(const std::string& path, const ReadLimits& limits = {});

PointCloud ReadKittiBin(const std::string& path, const ReadLimits& limits = {});  ///< float32 x, y, z, reflectance
PointCloud ReadPcd(const std::string& path, const ReadLimits& limits = {});  ///< PCD v0.7 ascii/binary/compressed
PointCloud ReadNpy(const std::string& path, const ReadLimits& limits = {});  ///< NumPy v1/v2, plain or structured
PointCloud ReadLas(const std::string& path, const ReadLimits& limits = {});  ///< LAS 1.2-1.4, formats 0-10

/// Writes a KITTI Velodyne .bin (float32 x, y, z, intensity); atomically (temp + rename).
void WriteKittiBin(const std::string& path, const PointCloud& cloud);

}  // namespace ecml::io
