#include "ecml/geo/map_raster.h"

#include <cpl_string.h>
#include <gdal_alg.h>
#include <gdal_utils.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/core/progress.h"

namespace ecml::geo {
namespace {

struct WarpOptionsFree {
  void operator()(GDALWarpAppOptions* o) const { GDALWarpAppOptionsFree(o); }
};
struct TransformerFree {
  void operator()(void* t) const { GDALDestroyGenImgProjTransformer(t); }
};

/// GDAL's progress callback feeding a ProgressBar in percent.
struct WarpProgress {
  ProgressBar bar;
  int shown = 0;
  static int CPL_STDCALL Report(double done, const char* /*message*/, void* data) {
    auto* self = static_cast<WarpProgress*>(data);
    const int percent = static_cast<int>(std::clamp(done, 0.0, 1.0) * 100.0);
    if (percent > self->shown) {
      self->bar.Advance(static_cast<std::size_t>(percent - self->shown));
      self->shown = percent;
    }
    return TRUE;
  }
};

/// Maps colour values onto [0, 1]: divide by the type's full scale, or (floats, wide
/// integers) stretch from the 0.1st to the 99.9th percentile of valid values unless those
/// already lie in [0, 1].
void Normalise(Image& rgb, const std::vector<std::uint8_t>& valid, const ColourScale& scale) {
  const std::size_t n = valid.size();
  double lo = 0.0, hi = scale.divisor;
  if (scale.stretch) {
    std::vector<float> values;
    const std::size_t stride = std::max<std::size_t>(1, 3 * n / 1000000);
    float min = INFINITY, max = -INFINITY;
    for (int c = 0; c < 3; ++c)
      for (std::size_t i = 0; i < n; ++i)
        if (valid[i] && std::isfinite(rgb.plane(c)[i])) {
          min = std::min(min, rgb.plane(c)[i]);
          max = std::max(max, rgb.plane(c)[i]);
          if (i % stride == 0) values.push_back(rgb.plane(c)[i]);
        }
    if (values.empty() || (min >= 0.0f && max <= 1.0f)) {
      hi = 1.0;
    } else {
      auto at = [&](double q) {
        auto it = values.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
        std::nth_element(values.begin(), it, values.end());
        return static_cast<double>(*it);
      };
      lo = at(0.001);
      hi = at(0.999);
      if (!(hi > lo)) hi = lo + 1.0;
    }
  }
  const double inv = 1.0 / (hi - lo);
  for (int c = 0; c < 3; ++c) {
    float* p = rgb.plane(c);
    for (std::size_t i = 0; i < n; ++i) {
      const double v = (static_cast<double>(p[i]) - lo) * inv;
      p[i] = valid[i] && std::isfinite(v) ? static_cast<float>(std::clamp(v, 0.0, 1.0)) : 0.0f;
    }
  }
}

}  // namespace

WorkingGrid PlanGrid(GDALDatasetH rgb, const std::string& dst_wkt, double mpp, double max_pixels,
                     const std::string& path, double* source_ground_mpp) {
  CPLStringList options;
  if (!dst_wkt.empty()) options.SetNameValue("DST_SRS", dst_wkt.c_str());
  std::unique_ptr<void, TransformerFree> transformer(
      GDALCreateGenImgProjTransformer2(rgb, nullptr, options.List()));
  if (!transformer) Fail("map ", path, ": cannot set up the reprojection (", LastGdalError(), ")");
  std::array<double, 6> gt{};
  std::array<double, 4> extent{};  // min x, min y, max x, max y
  int pixels = 0, lines = 0;
  if (GDALSuggestedWarpOutput2(rgb, GDALGenImgProjTransform, transformer.get(), gt.data(), &pixels, &lines,
                               extent.data(), 0) != CE_None)
    Fail("map ", path, ": cannot compute its extent in the working CRS (", LastGdalError(), ")");
  *source_ground_mpp = gt[1];
  const double width_m = extent[2] - extent[0], height_m = extent[3] - extent[1];
  const double width = std::round(width_m / mpp), height = std::round(height_m / mpp);
  if (!(width >= 1 && height >= 1))
    Fail("map ", path, ": covers only ", width_m, " m x ", height_m, " m, less than one pixel at ", mpp, " m/px");
  if (width * height > max_pixels || width > 1e6 || height > 1e6)
    Fail("map ", path, ": would be ", width, " x ", height, " px at ", mpp, " m/px (", width_m / 1000.0, " km x ",
         height_m / 1000.0, " km), more than the limit of ", static_cast<long long>(std::min(max_pixels, 1e12)),
         " px (`max_pixels`): crop the raster, use a coarser resolution or raise the limit");
  WorkingGrid grid;
  grid.east0 = extent[0];
  grid.north0 = extent[3];
  grid.mpp = mpp;
  grid.width = static_cast<int>(width);
  grid.height = static_cast<int>(height);
  return grid;
}

Image WarpToGrid(const RgbRaster& rgb, const std::string& dst_wkt, const WorkingGrid& grid, bool average,
                 bool progress, const std::string& path) {
  // GDAL warps straight into the image's planes and an alpha plane: a MEM dataset whose bands
  // point at them, so the map is held once while it is made (16 bytes a pixel, not 33).
  Image image(3, grid.height, grid.width);
  std::vector<float> alpha(static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height), 0.0f);
  GDALDriverH mem = GDALGetDriverByName("MEM");
  if (!mem) Fail("map ", path, ": GDAL has no MEM driver");
  DatasetPtr dst(GDALCreate(mem, "", grid.width, grid.height, 0, GDT_Float32, nullptr));
  if (!dst) Fail("map ", path, ": cannot make the working grid (", LastGdalError(), ")");
  for (int b = 0; b < 4; ++b) {
    float* data = b < 3 ? image.plane(b) : alpha.data();
    CPLStringList band;
    band.SetNameValue("DATAPOINTER", CPLSPrintf("%p", static_cast<void*>(data)));
    band.SetNameValue("PIXELOFFSET", "4");
    band.SetNameValue("LINEOFFSET", std::to_string(4LL * grid.width).c_str());
    if (GDALAddBand(dst.get(), GDT_Float32, band.List()) != CE_None)
      Fail("map ", path, ": cannot make the working grid's band ", b + 1, " (", LastGdalError(), ")");
  }
  std::array<double, 6> gt{grid.east0, grid.mpp, 0.0, grid.north0, 0.0, -grid.mpp};
  GDALSetGeoTransform(dst.get(), gt.data());
  // No reprojection: the working grid is in the source's own (metric) CRS.
  const char* source_wkt = GDALGetProjectionRef(rgb.vrt.get());
  const std::string wkt = !dst_wkt.empty() ? dst_wkt : source_wkt ? source_wkt : "";
  if (!wkt.empty()) GDALSetProjection(dst.get(), wkt.c_str());
  CPLStringList args;
  for (const std::string& a : {std::string("-r"), std::string(average ? "average" : "bilinear"), std::string("-dstalpha"),
                               std::string("-et"), std::string("0.01"), std::string("-wm"), std::string("64"),
                               std::string("-wo"), std::string("INIT_DEST=0"),
                               // Full resolution: overviews are often built by nearest neighbour (gdaladdo default).
                               std::string("-ovr"), std::string("NONE")})
    args.AddString(a.c_str());
  if (rgb.has_alpha) args.AddString("-srcalpha");
  std::unique_ptr<GDALWarpAppOptions, WarpOptionsFree> options(GDALWarpAppOptionsNew(args.List(), nullptr));
  if (!options) Fail("map ", path, ": bad warp options (", LastGdalError(), ")");
  const double source_pixels = static_cast<double>(GDALGetRasterXSize(rgb.vrt.get())) *
                               static_cast<double>(GDALGetRasterYSize(rgb.vrt.get()));
  WarpProgress report{ProgressBar("warp map", 100, "%", progress && source_pixels > 16e6)};
  GDALWarpAppOptionsSetProgress(options.get(), WarpProgress::Report, &report);
  GDALDatasetH sources[] = {rgb.vrt.get()};
  int usage_error = 0;
  if (!GDALWarp(nullptr, dst.get(), 1, sources, options.get(), &usage_error))
    Fail("map ", path, ": warping to the working grid failed (", LastGdalError(), ")");
  GDALFlushCache(dst.get());
  dst.reset();  // the bands point at image and alpha: gone before they are read
  report.bar.Finish();

  std::vector<std::uint8_t> valid(alpha.size());
  for (std::size_t i = 0; i < alpha.size(); ++i) valid[i] = alpha[i] > 0.0f;
  alpha = {};
  Normalise(image, valid, rgb.scale);
  return image;
}

}  // namespace ecml::geo
