#include "ecml/search/placed_pose.h"

#include <cmath>

namespace ecml::search {

PlacedPose PlacePose(const geo::SatelliteMap& map, double x_px, double y_px, double heading_deg) {
  PlacedPose placed;
  placed.working_px = PixelXY{x_px, y_px};
  placed.source_px = map.PixelToSource(placed.working_px);
  placed.heading_deg = WrapDeg(heading_deg);
  if (map.georeferenced()) {
    placed.crs = map.PixelToCrs(placed.working_px);
    placed.lat_lon = map.PixelToLatLon(placed.working_px);
  }
  return placed;
}

double PositionErrorM(const geo::SatelliteMap& map, PixelXY working_px, EastNorth truth) {
  const EastNorth at = map.PixelToCrs(working_px);
  return std::hypot(at.easting - truth.easting, at.northing - truth.northing);
}

}  // namespace ecml::search
