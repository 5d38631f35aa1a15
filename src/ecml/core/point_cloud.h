#pragma once
/// A lidar scan in the sensor frame: x forward, y left, z up, metres; intensity in the file's
/// own scale (KITTI reflectance 0..1, most others 0..255).
#include <cstddef>
#include <string>
#include <vector>

namespace ecml {

struct Point {
  float x = 0, y = 0, z = 0;
  float intensity = 0;
};

struct PointCloud {
  std::vector<Point> points;
  bool has_intensity = false;     ///< the file carried an intensity/reflectance field
  std::size_t dropped_nonfinite = 0;  ///< points removed because a coordinate was NaN/Inf
  std::string crs_wkt;            ///< CRS of the coordinates, when the file states one (LAS)

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
};

}  // namespace ecml
