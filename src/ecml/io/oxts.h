#pragma once
/// KITTI OXTS records: one text line of 30 space-separated values per frame (KITTI raw devkit,
/// dataformat.txt). Angles in radians; yaw 0 = east, counter-clockwise positive.
#include <string>

namespace ecml::io {

struct OxtsRecord {
  double lat = 0, lon = 0, alt = 0;        ///< degrees, degrees, metres
  double roll = 0, pitch = 0, yaw = 0;     ///< rad; yaw 0 = east, counter-clockwise
  double vn = 0, ve = 0;                   ///< velocity north/east, m/s
  double vf = 0, vl = 0, vu = 0;           ///< velocity forward/left/up, m/s
  double ax = 0, ay = 0, az = 0;           ///< acceleration in vehicle frame, m/s^2
  double af = 0, al = 0, au = 0;           ///< acceleration forward/left/up, m/s^2
  double wx = 0, wy = 0, wz = 0;           ///< angular rate in vehicle frame, rad/s
  double wf = 0, wl = 0, wu = 0;           ///< angular rate forward/left/up, rad/s
  double pos_accuracy = 0, vel_accuracy = 0;  ///< m, m/s
  int navstat = 0, numsats = 0, posmode = 0, velmode = 0, orimode = 0;
};

/// Parses one OXTS line; throws ecml::Error naming `source` when it is not 30 numbers.
OxtsRecord ParseOxts(const std::string& line, const std::string& source);
/// Reads an oxts/data/NNNNNNNNNN.txt file.
OxtsRecord ReadOxts(const std::string& path);
/// Formats a record as one KITTI line (full double precision, no trailing newline).
std::string FormatOxts(const OxtsRecord& record);
/// Writes a record file atomically.
void WriteOxts(const std::string& path, const OxtsRecord& record);

}  // namespace ecml::io
