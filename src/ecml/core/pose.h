#pragma once
/// Small typed poses. Headings are counter-clockwise from east (the KITTI OXTS yaw convention):
/// the direction of the vehicle's +x axis. Map pixels follow GDAL: (0, 0) is the top-left
/// corner of the top-left pixel, x grows east (columns), y grows south (rows).
#include <cmath>

namespace ecml {

constexpr double kPi = 3.14159265358979323846;
inline double DegToRad(double deg) { return deg * kPi / 180.0; }
inline double RadToDeg(double rad) { return rad * 180.0 / kPi; }
/// Wraps an angle in degrees to (-180, 180].
inline double WrapDeg(double deg) {
  double w = std::fmod(deg + 180.0, 360.0);
  if (w <= 0) w += 360.0;
  return w - 180.0;
}

/// A vehicle pose on a map's pixel grid (continuous pixel coordinates, GDAL convention).
struct MapPose {
  double x_px = 0;
  double y_px = 0;
  double heading_rad = 0;
};

/// A position in a projected, metric CRS.
struct EastNorth {
  double easting = 0;
  double northing = 0;
};

/// WGS84 geographic position in degrees.
struct LatLon {
  double lat = 0;
  double lon = 0;
};

}  // namespace ecml

namespace ecml {
/// A continuous position on a pixel grid (GDAL convention).
struct PixelXY {
  double x = 0;
  double y = 0;
};
}  // namespace ecml
