#pragma once
/// GeoTIFF output of planar images (maps, surface models, test rasters): DEFLATE-compressed,
/// tiled, written to a temporary file beside `path` and renamed into place (atomic).
#include <string>

#include "ecml/core/image.h"
#include "ecml/geo/geo_transform.h"

namespace ecml::geo {

enum class GeoTiffType {
  kByte,     ///< values in [0, 1] scaled to 0..255 (clamped, rounded)
  kUInt16,   ///< values in [0, 1] scaled to 0..65535 (clamped, rounded)
  kUInt16Raw,  ///< counts written as they are (rounded, clamped to 0..65535), e.g. a point density
  kFloat32,  ///< values written as they are
};

/// Writes `image` (C bands, C >= 1; 3 bands of kByte are tagged RGB) with its geotransform and
/// CRS (WKT, "EPSG:NNNN" or anything GDAL's SetFromUserInput takes; "" = no CRS).
/// Throws ecml::Error naming the file on failure.
void WriteGeoTiff(const std::string& path, const Image& image, const GeoTransform& transform,
                  const std::string& crs_wkt_or_epsg, GeoTiffType type = GeoTiffType::kFloat32);

}  // namespace ecml::geo
