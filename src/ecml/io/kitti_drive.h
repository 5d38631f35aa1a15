#pragma once
/// A KITTI raw drive folder: velodyne_points/{data/NNNNNNNNNN.bin,timestamps.txt} and
/// oxts/{data/NNNNNNNNNN.txt,timestamps.txt}. Frames pair scans and OXTS records by index.
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/core/point_cloud.h"
#include "ecml/io/oxts.h"

namespace ecml::io {

struct KittiFrame {
  std::string scan_path;        ///< velodyne_points/data/NNNNNNNNNN.bin
  OxtsRecord oxts;              ///< the frame's OXTS record
  std::int64_t timestamp_ns = 0;  ///< velodyne timestamp, nanoseconds since the Unix epoch (UTC)
};

struct KittiDrive {
  std::string root;
  std::vector<KittiFrame> frames;
};

/// Reads the drive at `dir`; throws ecml::Error naming the missing/bad file.
KittiDrive ReadKittiDrive(const std::string& dir);

/// "2011-09-26 13:02:25.964389445" -> nanoseconds since the Unix epoch (UTC).
std::int64_t ParseKittiTimestamp(const std::string& text, const std::string& source);
/// Inverse of ParseKittiTimestamp (nine fractional digits).
std::string FormatKittiTimestamp(std::int64_t ns);

/// Writes a drive (scans, OXTS records and both timestamps files) in the KITTI raw layout.
/// Scans are given by the caller one at a time so large drives stream to disk.
class KittiDriveWriter {
 public:
  explicit KittiDriveWriter(std::string dir);
  void Add(const PointCloud& cloud, const OxtsRecord& oxts, std::int64_t timestamp_ns);
  /// Writes the timestamps files; call once after the last frame.
  void Finish();

 private:
  std::string dir_;
  std::vector<std::int64_t> stamps_;
};

}  // namespace ecml::io
