#pragma once
/// Raster worlds: a folder of co-registered GeoTIFFs on one north-up metric grid
///   ortho.tif (or map.tif)  RGB image, 8-bit (black = no data)
///   dsm.tif, dtm.tif        float32 metres
///   intensity.tif           optional, float32 lidar intensity (0-255 scale; 0-1 also accepted)
///   density.tif             optional, returns per cell (0 = no return: water, gaps)
/// e.g. ../shared/data/autzen-west, or what `ecml simulate --from-las` and every simulation
/// output folder write.
#include <array>
#include <optional>
#include <string>

#include "ecml/core/defaults.h"
#include "ecml/sim/world.h"

namespace ecml::sim {

struct RasterWorldOptions {
  std::optional<std::array<double, 4>> roi;  ///< xmin, ymin, xmax, ymax: CRS metres (or pixels)
  bool roi_in_pixels = false;                ///< roi is col0, row0, col1, row1 of the files' grid
  DrivableOptions drivable;                  ///< how drivable ground is recognised
};

/// Loads the folder `dir`; throws ecml::Error naming the missing or mismatched file.
World LoadRasterWorld(const std::string& dir, const RasterWorldOptions& options = {});

/// The world's above-ground occupancy (kOccupancyFile, core/defaults.h): 1 x H x W: 1 where dsm - dtm > min_height_m, else 0.
Image AboveGroundOccupancy(const World& world, double min_height_m = kOccupancyHeightM);

/// Writes the world's rasters into `dir`: `image_name` (RGB), dsm.tif, dtm.tif, occupancy.tif
/// (AboveGroundOccupancy), and intensity.tif / density.tif when the world has them: a folder
/// LoadRasterWorld reads back.
void WriteWorldRasters(const World& world, const std::string& dir, const std::string& image_name = "map.tif");

}  // namespace ecml::sim
