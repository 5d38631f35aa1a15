#include "ecml/geo/geo_transform.h"

#include <cmath>

#include "ecml/core/error.h"

namespace ecml::geo {

EastNorth GeoTransform::PixelToCrs(PixelXY p) const {
  return {gt[0] + p.x * gt[1] + p.y * gt[2], gt[3] + p.x * gt[4] + p.y * gt[5]};
}

PixelXY GeoTransform::CrsToPixel(EastNorth en) const {
  // Inverse of the 2x2 linear part (what GDALInvGeoTransform does), applied to (E - e0, N - n0).
  const double det = gt[1] * gt[5] - gt[2] * gt[4];
  const double scale = std::abs(gt[1] * gt[5]) + std::abs(gt[2] * gt[4]);
  if (!(std::abs(det) > 1e-15 * scale) || !std::isfinite(det))
    Fail("geotransform [", gt[0], ", ", gt[1], ", ", gt[2], ", ", gt[3], ", ", gt[4], ", ", gt[5],
         "] is singular: cannot map coordinates back to pixels");
  const double de = en.easting - gt[0];
  const double dn = en.northing - gt[3];
  return {(gt[5] * de - gt[2] * dn) / det, (-gt[4] * de + gt[1] * dn) / det};
}

GeoTransform GeoTransform::NorthUp(double east0, double north0, double mpp) {
  ECML_CHECK(mpp > 0, "metres per pixel must be positive, got ", mpp);
  return GeoTransform{{east0, mpp, 0.0, north0, 0.0, -mpp}};
}

}  // namespace ecml::geo
