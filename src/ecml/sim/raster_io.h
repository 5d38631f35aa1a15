#pragma once
/// GeoTIFF input of the simulator's rasters through GDAL (float32 surfaces, uint16 density,
/// 8-bit RGB images), always on the same north-up grid; geo::WriteGeoTiff writes them.
#include <string>

#include "ecml/core/image.h"
#include "ecml/geo/geo_transform.h"

namespace ecml::sim {

/// A raster read from disk: its bands as an Image (raw values, bytes not rescaled), its grid and CRS.
struct Raster {
  Image image;
  geo::GeoTransform transform;
  std::string crs_wkt;
  int source_width = 0, source_height = 0;  ///< size of the whole file
};

/// A pixel window [col0, col0 + cols) x [row0, row0 + rows); cols = 0 means the whole file.
struct RasterWindow {
  int col0 = 0, row0 = 0, cols = 0, rows = 0;
};

/// Reads `path` (all bands, or the window); throws ecml::Error naming the file and the problem.
Raster ReadRaster(const std::string& path, const RasterWindow& window = {});
/// Size, grid and CRS of `path` without reading pixels.
Raster ReadRasterInfo(const std::string& path);

}  // namespace ecml::sim
