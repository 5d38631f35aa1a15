#pragma once
/// World: one scene on a metric north-up grid at fine resolution (default 0.5 m/cell) that the
/// simulator drives through and scans: the satellite image, the surface model (DSM: top of
/// everything, DTM: bare ground), lidar intensity and return density, and where a vehicle may
/// drive. Every raster shares the grid of `transform` (GDAL convention, row 0 = north).
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/core/image.h"
#include "ecml/core/pose.h"
#include "ecml/geo/geo_transform.h"

namespace ecml::sim {

struct World {
  std::string name;                ///< "raster:DIR" or "procedural:KIND"
  double mpp = 0.5;                ///< metres per cell
  geo::GeoTransform transform;     ///< cell -> CRS metres (north-up, square cells)
  std::string crs_wkt;             ///< projected, metric CRS (WKT or "EPSG:NNNN")
  Image rgb;                       ///< 3 x H x W satellite image, [0, 1]
  Image dsm;                       ///< 1 x H x W, metres: highest surface
  Image dtm;                       ///< 1 x H x W, metres: bare ground
  Image intensity;                 ///< 1 x H x W lidar reflectance in [0, 1]; empty if unknown
  Image density;                   ///< 1 x H x W returns per cell; 0 = no return (water); may be empty
  std::vector<std::uint8_t> drivable;  ///< H * W: 1 where a vehicle may drive
  std::vector<float> road;         ///< H * W in [0, 1]: how road-like a cell is (routes prefer 1)
  bool off_road = false;           ///< routes may leave the roads freely (desert)

  int width() const { return dsm.width; }
  int height() const { return dsm.height; }
  bool Contains(int col, int row) const { return col >= 0 && row >= 0 && col < width() && row < height(); }
  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(width()) + static_cast<std::size_t>(col);
  }
  /// CRS metres -> continuous cell coordinates (x east, y south) and back.
  PixelXY ToCell(EastNorth en) const;
  EastNorth ToCrs(PixelXY p) const;
  /// Bilinear DTM height at a CRS position (clamped to the grid).
  double GroundHeight(EastNorth en) const;
  /// Checks sizes and the north-up grid; throws ecml::Error naming `source` otherwise.
  void Validate(const std::string& source) const;
};

/// Marks cells whose CRS position lies in [xmin, xmax] x [ymin, ymax] (plus margin) as not
/// drivable: routes never enter them (to keep a region out of training).
void ExcludeRegion(World& world, double xmin, double ymin, double xmax, double ymax, double margin_m);

/// Derives `drivable` and `road` from the rasters (what a raster world has): low height above
/// ground, low slope, a valid image (not black no-data), returns present around it (no water). Road-like
/// cells are grey, smooth and flat.
struct DrivableOptions {
  // On autzen-west outside the development region (airborne lidar, 0.5 m cells), `ecml simulate
  // --frames 0` prints: with 0.3 m, 0.15 m and every cell without returns taken as water (the
  // old rule), 3.7% drivable in 1,827 pieces, the largest 2,364 m2; with these defaults 20.4%
  // in 602 pieces, the largest 33,044 m2.
  double max_above_ground_m = 0.5;  ///< dsm - dtm above this is an obstacle
  double max_slope = 0.15;          ///< dtm rise per metre
  double max_roughness_m = 0.3;     ///< dsm step to a 4-neighbour
  double max_saturation = 0.18;     ///< road-like: chroma (max - min of RGB) below this
  double no_return_window_m = 5.0;  ///< a cell without returns is water only if most of this window has none
};
void DeriveDrivable(World& world, const DrivableOptions& options = {});

}  // namespace ecml::sim
