#pragma once
/// Slippy-map (Web Mercator, EPSG:3857) tile arithmetic, 256-px tiles.
#include "ecml/core/pose.h"

namespace ecml::geo {

struct TileXY {
  int zoom = 0;
  double x = 0;  ///< fractional tile column
  double y = 0;  ///< fractional tile row
};

TileXY LatLonToTile(LatLon ll, int zoom);
LatLon TileToLatLon(TileXY tile);
/// Ground metres per pixel of a 256-px tile at `zoom` and latitude `lat_deg`.
double GroundMetresPerPixel(int zoom, double lat_deg);

}  // namespace ecml::geo
