#include "ecml/geo/map_raster.h"

#include <cpl_string.h>
#include <gdal_alg.h>
#include <gdal_utils.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/core/progress.h"

namespace ecml::geo {
namespace {

/// Working maps larger than this many pixels are refused (about 21 km x 21 km at 1.83 m/px).
constexpr double kMaxWorkingPixels = double{1 << 27};

struct TranslateOptionsFree {
  void operator()(GDALTranslateOptions* o) const { GDALTranslateOptionsFree(o); }
};
struct WarpOptionsFree {
  void operator()(GDALWarpAppOptions* o) const { GDALWarpAppOptionsFree(o); }
};
struct TransformerFree {
  void operator()(void* t) const { GDALDestroyGenImgProjTransformer(t); }
};

std::string Num(double v) { return CPLSPrintf("%.17g", v); }

GDALColorInterp Interp(GDALDatasetH ds, int band) {
  return GDALGetRasterColorInterpretation(GDALGetRasterBand(ds, band));
}

ColourScale ScaleFor(GDALRasterBandH band) {
  switch (GDALGetRasterDataType(band)) {
    case GDT_Byte: return {255.0, false};
    case GDT_UInt16: {
      const char* nbits = GDALGetMetadataItem(band, "NBITS", "IMAGE_STRUCTURE");
      const int bits = nbits ? std::clamp(std::atoi(nbits), 1, 16) : 16;
      return {std::ldexp(1.0, bits) - 1.0, false};
    }
    default: return {1.0, true};
  }
}

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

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

DatasetPtr OpenRaster(const std::string& path) {
  EnsureGdalRegistered();
  const bool gdal_syntax = path.rfind("/vsi", 0) == 0 || path.find(':') != std::string::npos;
  std::error_code ec;
  if (!gdal_syntax && !std::filesystem::exists(path, ec)) Fail("map ", path, ": file not found");
  if (std::filesystem::is_directory(path, ec)) Fail("map ", path, ": is a folder, not a raster file");
  QuietGdalErrors quiet;
  DatasetPtr ds(GDALOpenEx(path.c_str(), GDAL_OF_RASTER | GDAL_OF_READONLY | GDAL_OF_VERBOSE_ERROR, nullptr, nullptr, nullptr));
  if (!ds) Fail("map ", path, ": not a raster GDAL can read (", LastGdalError(), ")");
  if (GDALGetRasterCount(ds.get()) < 1) Fail("map ", path, ": has no raster bands");
  if (GDALGetRasterXSize(ds.get()) < 1 || GDALGetRasterYSize(ds.get()) < 1)
    Fail("map ", path, ": empty raster (", GDALGetRasterXSize(ds.get()), " x ", GDALGetRasterYSize(ds.get()), ")");
  return ds;
}

RgbRaster SelectRgbBands(GDALDatasetH src, const std::string& path) {
  const int n = GDALGetRasterCount(src);
  GDALRasterBandH first = GDALGetRasterBand(src, 1);
  if (GDALDataTypeIsComplex(GDALGetRasterDataType(first)))
    Fail("map ", path, ": complex-valued rasters (", GDALGetDataTypeName(GDALGetRasterDataType(first)),
         ") are not images");
  RgbRaster out;
  out.scale = ScaleFor(first);
  CPLStringList args;
  args.AddString("-of");
  args.AddString("VRT");
  if (Interp(src, 1) == GCI_PaletteIndex && GDALGetRasterColorTable(first)) {
    if (GDALGetPaletteInterpretation(GDALGetRasterColorTable(first)) != GPI_RGB)
      Fail("map ", path, ": only RGB colour palettes are supported");
    for (const char* a : {"-b", "1", "-expand", "rgba"}) args.AddString(a);
    out.has_alpha = true;
    out.scale = {255.0, false};
  } else {
    int r = 0, g = 0, b = 0, alpha = 0;
    for (int i = 1; i <= n; ++i) {
      const GDALColorInterp ci = Interp(src, i);
      if (ci == GCI_RedBand && !r) r = i;
      if (ci == GCI_GreenBand && !g) g = i;
      if (ci == GCI_BlueBand && !b) b = i;
      if (ci == GCI_AlphaBand && !alpha) alpha = i;
    }
    std::array<int, 3> colour{};
    if (r && g && b) {
      colour = {r, g, b};
    } else if (n >= 3) {
      colour = {1, 2, 3};
    } else if (n == 1 || (n == 2 && alpha == 2)) {
      colour = {1, 1, 1};
    } else {
      Fail("map ", path, ": has ", n, " bands and no colour interpretation; expected 1 (grey), 2 (grey + alpha), "
           "3 (RGB) or 4 (RGBA)");
    }
    if (alpha == colour[0] || alpha == colour[1] || alpha == colour[2]) alpha = 0;
    for (int c : colour) {
      args.AddString("-b");
      args.AddString(std::to_string(c).c_str());
    }
    const int mask_flags = GDALGetMaskFlags(first);
    if (alpha) {
      args.AddString("-b");
      args.AddString(std::to_string(alpha).c_str());
      out.has_alpha = true;
    } else if ((mask_flags & GMF_PER_DATASET) && !(mask_flags & (GMF_ALL_VALID | GMF_NODATA | GMF_ALPHA))) {
      args.AddString("-b");
      args.AddString("mask");
      out.has_alpha = true;
    }
    args.AddString("-colorinterp");
    args.AddString(out.has_alpha ? "red,green,blue,alpha" : "red,green,blue");
  }
  std::unique_ptr<GDALTranslateOptions, TranslateOptionsFree> options(GDALTranslateOptionsNew(args.List(), nullptr));
  if (!options) Fail("map ", path, ": cannot select colour bands (", LastGdalError(), ")");
  int usage_error = 0;
  out.vrt.reset(GDALTranslate("", src, options.get(), &usage_error));
  if (!out.vrt) Fail("map ", path, ": cannot select colour bands (", LastGdalError(), ")");
  return out;
}

Georeference ReadGeoreference(GDALDatasetH src, const std::string& path) {
  Georeference g;
  std::array<double, 6> gt{};
  if (GDALGetGeoTransform(src, gt.data()) == CE_None) g.transform = GeoTransform{gt};
  if (OGRSpatialReferenceH h = GDALGetSpatialRef(src)) {
    OGRSpatialReference srs(*OGRSpatialReference::FromHandle(h));
    if (srs.IsCompound()) srs.StripVertical();
    g.crs_wkt = ToWkt(srs);
  } else if (g.transform) {
    const std::filesystem::path p(path);
    for (const auto& prj : {std::filesystem::path(p).replace_extension(".prj"), std::filesystem::path(path + ".prj")}) {
      std::error_code ec;
      if (!std::filesystem::is_regular_file(prj, ec)) continue;
      g.crs_wkt = ToWkt(ParseSrs(ReadText(prj.string()), "map " + path + " (" + prj.string() + ")"));
      break;
    }
  }
  g.has_gcps_only = !g.transform && GDALGetGCPCount(src) > 0;
  return g;
}

WorkingGrid PlanGrid(GDALDatasetH rgb, const std::string& dst_wkt, double mpp, const std::string& path,
                     double* source_ground_mpp) {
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
  if (width * height > kMaxWorkingPixels || width > 1e6 || height > 1e6)
    Fail("map ", path, ": would be ", width, " x ", height, " px at ", mpp, " m/px (", width_m / 1000.0, " km x ",
         height_m / 1000.0, " km), more than ", static_cast<long long>(kMaxWorkingPixels), " px: crop the raster or use a coarser resolution");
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
  const double east1 = grid.east0 + grid.width * grid.mpp, south = grid.north0 - grid.height * grid.mpp;
  CPLStringList args;
  for (const std::string& a :
       {std::string("-of"), std::string("MEM"), std::string("-ot"), std::string("Float32"), std::string("-te"),
        Num(grid.east0), Num(south), Num(east1), Num(grid.north0), std::string("-ts"), std::to_string(grid.width),
        std::to_string(grid.height), std::string("-r"), std::string(average ? "average" : "bilinear"),
        std::string("-dstalpha"), std::string("-et"), std::string("0.01"), std::string("-wm"), std::string("256")})
    args.AddString(a.c_str());
  if (rgb.has_alpha) args.AddString("-srcalpha");
  if (!dst_wkt.empty()) {
    args.AddString("-t_srs");
    args.AddString(dst_wkt.c_str());
  }
  std::unique_ptr<GDALWarpAppOptions, WarpOptionsFree> options(GDALWarpAppOptionsNew(args.List(), nullptr));
  if (!options) Fail("map ", path, ": bad warp options (", LastGdalError(), ")");
  const double source_pixels = static_cast<double>(GDALGetRasterXSize(rgb.vrt.get())) *
                               static_cast<double>(GDALGetRasterYSize(rgb.vrt.get()));
  WarpProgress report{ProgressBar("warp map", 100, "%", progress && source_pixels > 16e6)};
  GDALWarpAppOptionsSetProgress(options.get(), WarpProgress::Report, &report);
  GDALDatasetH sources[] = {rgb.vrt.get()};
  int usage_error = 0;
  DatasetPtr out(GDALWarp("", nullptr, 1, sources, options.get(), &usage_error));
  if (!out) Fail("map ", path, ": warping to the working grid failed (", LastGdalError(), ")");
  report.bar.Finish();

  Image image(3, grid.height, grid.width);
  std::vector<float> alpha(static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height));
  for (int b = 1; b <= 4; ++b) {
    float* dst = b <= 3 ? image.plane(b - 1) : alpha.data();
    if (GDALRasterIO(GDALGetRasterBand(out.get(), b), GF_Read, 0, 0, grid.width, grid.height, dst, grid.width,
                     grid.height, GDT_Float32, 0, 0) != CE_None)
      Fail("map ", path, ": reading the warped band ", b, " failed (", LastGdalError(), ")");
  }
  std::vector<std::uint8_t> valid(alpha.size());
  for (std::size_t i = 0; i < alpha.size(); ++i) valid[i] = alpha[i] > 0.0f;
  Normalise(image, valid, rgb.scale);
  return image;
}

}  // namespace ecml::geo
