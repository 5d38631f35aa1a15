#pragma once
/// Physical crops of GeoTIFFs: the pixels of a CRS window copied into a new file on the source's
/// own grid (as `gdal_translate -projwin W N E S -co COMPRESS=DEFLATE -co TILED=YES` writes it),
/// so that what lies outside the window is not in the file at all.
#include <array>
#include <string>

namespace ecml::geo {

/// The extent of a raster file in its CRS: west, north, east, south (north-up grids).
struct RasterExtent {
  double west = 0, north = 0, east = 0, south = 0;
  int width = 0, height = 0;
};

/// Reads the extent of `path`; throws ecml::Error when it cannot be opened or is not north-up.
RasterExtent ReadRasterExtent(const std::string& path);

/// Writes the window (west, north, east, south in the file's CRS units) of `src` into `dst`
/// (a deflate-compressed tiled GeoTIFF). Throws ecml::Error naming the file and the problem.
void CropRaster(const std::string& src, const std::string& dst, const std::array<double, 4>& window);

}  // namespace ecml::geo
