#pragma once
/// GDAL's affine geotransform: Xgeo = gt[0] + x*gt[1] + y*gt[2]; Ygeo = gt[3] + x*gt[4] + y*gt[5],
/// with (x, y) continuous pixel coordinates, (0, 0) the top-left corner of the top-left pixel.
#include <array>

#include "ecml/core/pose.h"

namespace ecml::geo {

struct GeoTransform {
  std::array<double, 6> gt{0, 1, 0, 0, 0, -1};

  EastNorth PixelToCrs(PixelXY p) const;
  PixelXY CrsToPixel(EastNorth en) const;  ///< throws ecml::Error if the transform is singular
  /// North-up transform with square pixels of `mpp` metres, top-left corner at (east0, north0).
  static GeoTransform NorthUp(double east0, double north0, double mpp);
};

}  // namespace ecml::geo
