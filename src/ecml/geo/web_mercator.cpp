#include "ecml/geo/web_mercator.h"

#include <cmath>

#include "ecml/core/error.h"

namespace ecml::geo {
namespace {
/// Ground metres per pixel at the equator, zoom 0: 2*pi*6378137 / 256.
constexpr double kEquatorMppZoom0 = 156543.03392804097;
/// Web Mercator's latitude limit: atan(sinh(pi)).
constexpr double kMaxLatDeg = 85.05112877980659;

void CheckZoom(int zoom) {
  if (zoom < 0 || zoom > 30) Fail("web mercator zoom ", zoom, " is outside 0..30");
}
}  // namespace

TileXY LatLonToTile(LatLon ll, int zoom) {
  CheckZoom(zoom);
  if (!(std::abs(ll.lat) <= kMaxLatDeg))
    Fail("latitude ", ll.lat, " is outside Web Mercator's range (|lat| <= ", kMaxLatDeg, ")");
  const double n = std::ldexp(1.0, zoom);
  const double lat = DegToRad(ll.lat);
  const double x = (ll.lon + 180.0) / 360.0 * n;
  const double y = (1.0 - std::asinh(std::tan(lat)) / kPi) / 2.0 * n;
  return {zoom, x, y};
}

LatLon TileToLatLon(TileXY tile) {
  CheckZoom(tile.zoom);
  const double n = std::ldexp(1.0, tile.zoom);
  const double lon = tile.x / n * 360.0 - 180.0;
  const double lat = RadToDeg(std::atan(std::sinh(kPi * (1.0 - 2.0 * tile.y / n))));
  return {lat, lon};
}

double GroundMetresPerPixel(int zoom, double lat_deg) {
  CheckZoom(zoom);
  return kEquatorMppZoom0 * std::cos(DegToRad(lat_deg)) / std::ldexp(1.0, zoom);
}

}  // namespace ecml::geo
