#pragma once
/// The raster stages of SatelliteMap::Load (internal to geo; map_source.cpp, map_warp.cpp):
/// open the file, select its colour bands, read its georeference, warp it onto the working
/// grid, read the result as RGB.
#include <array>
#include <optional>
#include <string>

#include "ecml/core/image.h"
#include "ecml/geo/gdal_handles.h"
#include "ecml/geo/geo_transform.h"

namespace ecml::geo {

/// Opens `path` as a raster; throws ecml::Error "... not found" / "... not a raster ...".
DatasetPtr OpenRaster(const std::string& path);

/// How the colour bands of a raster are scaled onto [0, 1].
struct ColourScale {
  double divisor = 255.0;  ///< value / divisor, when !stretch
  bool stretch = false;    ///< float and wide integer rasters: percentile stretch
};

/// A virtual copy of `src` with exactly 3 colour bands (R, G, B; grey replicated, palettes
/// expanded) plus, when the source has one, an alpha band as band 4.
struct RgbRaster {
  DatasetPtr vrt;
  bool has_alpha = false;
  ColourScale scale;
};
RgbRaster SelectRgbBands(GDALDatasetH src, const std::string& path);

/// The source raster's georeference: geotransform and CRS (WKT) when both are known (a sidecar
/// .prj is read when the raster itself has no CRS).
struct Georeference {
  std::optional<GeoTransform> transform;
  std::string crs_wkt;  ///< "" when unknown
  bool has_gcps_only = false;
};
Georeference ReadGeoreference(GDALDatasetH src, const std::string& path);

/// A north-up working grid: top-left corner, size and metres per pixel.
struct WorkingGrid {
  double east0 = 0, north0 = 0, mpp = 1;
  int width = 0, height = 0;
  GeoTransform transform() const { return GeoTransform::NorthUp(east0, north0, mpp); }
};

/// The grid at `mpp` covering `rgb` reprojected to `dst_wkt` ("" = no reprojection: `rgb`'s
/// geotransform is already metric). Also returns the source's ground metres per pixel at its
/// centre. Throws ecml::Error naming the file when the grid has more than `max_pixels` pixels
/// or a side over 10^6.
WorkingGrid PlanGrid(GDALDatasetH rgb, const std::string& dst_wkt, double mpp, double max_pixels,
                     const std::string& path, double* source_ground_mpp);

/// Warps `rgb` onto `grid` (area average when shrinking, bilinear when enlarging) and returns
/// the 3 x H x W image on [0, 1]; pixels with no source data are 0.
Image WarpToGrid(const RgbRaster& rgb, const std::string& dst_wkt, const WorkingGrid& grid,
                 bool average, bool progress, const std::string& path);

}  // namespace ecml::geo
