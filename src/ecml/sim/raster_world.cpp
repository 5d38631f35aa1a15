#include "ecml/sim/raster_world.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "ecml/core/error.h"
#include "ecml/geo/geotiff_writer.h"
#include "ecml/sim/raster_io.h"

namespace ecml::sim {
namespace {

namespace fs = std::filesystem;

std::string FindImage(const fs::path& dir) {
  for (const char* name : {"ortho.tif", "map.tif"})
    if (fs::exists(dir / name)) return (dir / name).string();
  Fail("world folder ", dir.string(), ": has neither ortho.tif nor map.tif (the RGB image)");
}

RasterWindow WindowFor(const Raster& info, const RasterWorldOptions& options, const std::string& dir) {
  RasterWindow all{0, 0, info.source_width, info.source_height};
  if (!options.roi) return all;
  const auto& roi = *options.roi;
  double c0 = roi[0], r0 = roi[1], c1 = roi[2], r1 = roi[3];
  if (!options.roi_in_pixels) {
    const auto& gt = info.transform.gt;
    c0 = (roi[0] - gt[0]) / gt[1];
    c1 = (roi[2] - gt[0]) / gt[1];
    r0 = (roi[3] - gt[3]) / gt[5];
    r1 = (roi[1] - gt[3]) / gt[5];
  }
  const int col0 = std::max(0, static_cast<int>(std::floor(std::min(c0, c1))));
  const int row0 = std::max(0, static_cast<int>(std::floor(std::min(r0, r1))));
  const int col1 = std::min(info.source_width, static_cast<int>(std::ceil(std::max(c0, c1))));
  const int row1 = std::min(info.source_height, static_cast<int>(std::ceil(std::max(r0, r1))));
  if (col1 - col0 < 16 || row1 - row0 < 16)
    Fail("world folder ", dir, ": region of interest ", roi[0], ",", roi[1], ",", roi[2], ",", roi[3],
         " leaves less than 16 x 16 cells of the ", info.source_width, " x ", info.source_height, " grid");
  return {col0, row0, col1 - col0, row1 - row0};
}

Image ReadBand(const std::string& path, const Raster& reference, const RasterWindow& window) {
  const Raster info = ReadRasterInfo(path);
  if (info.source_width != reference.source_width || info.source_height != reference.source_height)
    Fail("file ", path, ": is ", info.source_width, " x ", info.source_height, " cells, but the DSM is ",
         reference.source_width, " x ", reference.source_height, " (rasters must share one grid)");
  for (int k = 0; k < 6; ++k)
    if (std::abs(info.transform.gt[k] - reference.transform.gt[k]) > 1e-6 * std::max(1.0, std::abs(reference.transform.gt[k])))
      Fail("file ", path, ": its geotransform differs from the DSM's (rasters must share one grid)");
  Raster r = ReadRaster(path, window);
  return r.image;
}

float MaxFinite(const Image& im) {
  float m = 0;
  for (float v : im.data)
    if (std::isfinite(v)) m = std::max(m, v);
  return m;
}

}  // namespace

World LoadRasterWorld(const std::string& dir, const RasterWorldOptions& options) {
  const fs::path root(dir);
  if (!fs::is_directory(root)) Fail("world folder ", dir, ": not a directory");
  const std::string dsm_path = (root / "dsm.tif").string(), dtm_path = (root / "dtm.tif").string();
  if (!fs::exists(dsm_path)) Fail("world folder ", dir, ": dsm.tif is missing");
  if (!fs::exists(dtm_path)) Fail("world folder ", dir, ": dtm.tif is missing");
  const Raster info = ReadRasterInfo(dsm_path);
  if (info.crs_wkt.empty()) Fail("file ", dsm_path, ": has no CRS");
  const RasterWindow window = WindowFor(info, options, dir);

  World world;
  world.name = "raster:" + dir;
  Raster dsm = ReadRaster(dsm_path, window);
  world.transform = dsm.transform;
  world.crs_wkt = dsm.crs_wkt;
  world.mpp = dsm.transform.gt[1];
  world.dsm = std::move(dsm.image);
  if (world.dsm.channels != 1) Fail("file ", dsm_path, ": expected one band, found ", world.dsm.channels);
  world.dtm = ReadBand(dtm_path, info, window);

  const std::string image_path = FindImage(root);
  Image image = ReadBand(image_path, info, window);
  const float top = MaxFinite(image);
  const float scale = top > 255.5f ? 1.0f / 65535.0f : top > 1.5f ? 1.0f / 255.0f : 1.0f;
  world.rgb = Image(3, image.height, image.width);
  for (int c = 0; c < 3; ++c) {
    const float* src = image.plane(std::min(c, image.channels - 1));
    float* dst = world.rgb.plane(c);
    for (std::size_t i = 0; i < static_cast<std::size_t>(image.width) * image.height; ++i)
      dst[i] = std::clamp(src[i] * scale, 0.0f, 1.0f);
  }
  if (fs::exists(root / "intensity.tif")) {
    world.intensity = ReadBand((root / "intensity.tif").string(), info, window);
    const float iscale = MaxFinite(world.intensity) > 1.5f ? 1.0f / 255.0f : 1.0f;
    for (float& v : world.intensity.data) v = std::isfinite(v) ? std::clamp(v * iscale, 0.0f, 1.0f) : 0.0f;
  }
  if (fs::exists(root / "density.tif")) world.density = ReadBand((root / "density.tif").string(), info, window);
  for (Image* im : {&world.dsm, &world.dtm}) {
    for (float& v : im->data)
      if (!std::isfinite(v) || v < -1e4f) Fail("file ", dsm_path, " or ", dtm_path, ": non-finite or no-data heights (fill them first)");
  }
  DeriveDrivable(world, options.drivable);
  world.Validate(dir);
  return world;
}

Image AboveGroundOccupancy(const World& world, double min_height_m) {
  Image out(1, world.height(), world.width());
  for (std::size_t i = 0; i < out.data.size(); ++i)
    out.data[i] = world.dsm.data[i] - world.dtm.data[i] > min_height_m ? 1.0f : 0.0f;
  return out;
}

void WriteWorldRasters(const World& world, const std::string& dir, const std::string& image_name) {
  fs::create_directories(dir);
  const fs::path root(dir);
  using geo::GeoTiffType;
  geo::WriteGeoTiff((root / image_name).string(), world.rgb, world.transform, world.crs_wkt, GeoTiffType::kByte);
  geo::WriteGeoTiff((root / "dsm.tif").string(), world.dsm, world.transform, world.crs_wkt, GeoTiffType::kFloat32);
  geo::WriteGeoTiff((root / "dtm.tif").string(), world.dtm, world.transform, world.crs_wkt, GeoTiffType::kFloat32);
  geo::WriteGeoTiff((root / kOccupancyFile).string(), AboveGroundOccupancy(world), world.transform, world.crs_wkt,
                    GeoTiffType::kByte);
  if (!world.intensity.empty()) {
    Image scaled = world.intensity;  // files hold the 0-255 scale of airborne lidar intensity
    for (float& v : scaled.data) v *= 255.0f;
    geo::WriteGeoTiff((root / "intensity.tif").string(), scaled, world.transform, world.crs_wkt, GeoTiffType::kFloat32);
  }
  // Density is a count per cell (uint16 as it is, not scaled from [0, 1]).
  if (!world.density.empty())
    geo::WriteGeoTiff((root / "density.tif").string(), world.density, world.transform, world.crs_wkt,
                      GeoTiffType::kUInt16Raw);
}

}  // namespace ecml::sim
