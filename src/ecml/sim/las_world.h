#pragma once
/// A raster world from an airborne survey: LAS points reprojected onto an orthophoto's grid
/// and CRS and rasterized (DSM = highest return per cell, DTM = morphological opening of the
/// per-cell minima, mean intensity, return count), written as a folder LoadRasterWorld reads.
#include <string>

#include "ecml/sim/world.h"

namespace ecml::sim {

struct LasRasterOptions {
  double dtm_window_m = 40.0;   ///< opening window for the ground (wider than the largest building)
  double density_window_m = 1.0;  ///< returns per cell are averaged over this window
  double margin_m = 0.0;        ///< grid kept beyond the points' extent (within the orthophoto)
  bool verbose = true;          ///< notes on stderr (CRS assumptions, unit conversion)
};

/// Rasterizes `las_path` onto the grid of `ortho_path` (cropped to the points' extent).
/// Throws ecml::Error naming the file when CRSs are missing/incompatible or nothing overlaps.
World BuildWorldFromLas(const std::string& las_path, const std::string& ortho_path,
                        const LasRasterOptions& options = {});

}  // namespace ecml::sim
