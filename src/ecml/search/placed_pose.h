#pragma once
/// A pose of the search (a tile centre on the map's working grid) in every frame a user may
/// want: the source raster's own pixel grid (GDAL convention), the map's metric CRS and WGS84.
#include <optional>

#include "ecml/core/pose.h"
#include "ecml/geo/satellite_map.h"

namespace ecml::search {

struct PlacedPose {
  PixelXY source_px;              ///< in the source raster's own pixel grid (0, 0 = top-left corner)
  PixelXY working_px;             ///< on the map's working (metric, north-up) grid
  double heading_deg = 0;         ///< counter-clockwise from east, wrapped to (-180, 180]
  std::optional<EastNorth> crs;   ///< in the map's CRS (SatelliteMap::crs_name), when georeferenced
  std::optional<LatLon> lat_lon;  ///< WGS84, when georeferenced
};

/// Places the working-grid pose (x_px, y_px, heading_deg) of `map`.
PlacedPose PlacePose(const geo::SatelliteMap& map, double x_px, double y_px, double heading_deg);

/// Distance in metres between a working-grid position and a point of the map's CRS (for a map
/// without georeference: metres east / north of the top-left corner, y north = -row * mpp).
double PositionErrorM(const geo::SatelliteMap& map, PixelXY working_px, EastNorth truth);

}  // namespace ecml::search
