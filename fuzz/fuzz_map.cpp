// libFuzzer target: geo::SatelliteMap::Load (GDAL: GeoTIFF and every raster format GDAL sniffs)
// on arbitrary bytes, resampled to the default 1.83 m/px.
#include <gdal.h>

#include "ecml/geo/satellite_map.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool quiet = [] {
    CPLSetErrorHandler(CPLQuietErrorHandler);  // GDAL's own warnings are not findings
    return true;
  }();
  (void)quiet;
  return ecml::fuzz::Read(data, size, ".tif", [](const std::string& path) {
    ecml::geo::MapLoadOptions options;
    options.progress = false;
    ecml::geo::SatelliteMap::Load(path, options);
  });
}
