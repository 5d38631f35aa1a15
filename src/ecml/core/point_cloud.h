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

/// The points are its own (`points`), or a view of points in memory the caller keeps alive and
/// unchanged while the cloud is used (View: a numpy array of Python's, say, with no copy). Code
/// that reads a cloud iterates it (begin, end) or uses data() and size(), never `points` itself.
struct PointCloud {
  std::vector<Point> points;
  bool has_intensity = false;     ///< the file carried an intensity/reflectance field
  std::size_t dropped_nonfinite = 0;  ///< points removed because a coordinate was NaN/Inf
  std::string crs_wkt;            ///< CRS of the coordinates, when the file states one (LAS)
  const Point* view = nullptr;    ///< View's points (then `points` is empty)
  std::size_t view_size = 0;

  /// A cloud over `n` points at `data`, not copied.
  static PointCloud View(const Point* data, std::size_t n, bool has_intensity) {
    PointCloud c;
    c.view = data;
    c.view_size = n;
    c.has_intensity = has_intensity;
    return c;
  }
  const Point* data() const { return view ? view : points.data(); }
  std::size_t size() const { return view ? view_size : points.size(); }
  bool empty() const { return size() == 0; }
  const Point* begin() const { return data(); }
  const Point* end() const { return data() + size(); }
};

}  // namespace ecml
