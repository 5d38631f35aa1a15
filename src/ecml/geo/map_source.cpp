#include "ecml/geo/map_raster.h"

#include <cpl_string.h>
#include <gdal_utils.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "ecml/core/error.h"

namespace ecml::geo {
namespace {

struct TranslateOptionsFree {
  void operator()(GDALTranslateOptions* o) const { GDALTranslateOptionsFree(o); }
};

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

}  // namespace ecml::geo
