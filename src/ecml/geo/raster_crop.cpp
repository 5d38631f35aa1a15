#include "ecml/geo/raster_crop.h"

#include <cpl_string.h>
#include <gdal_utils.h>

#include <memory>

#include "ecml/core/error.h"
#include "ecml/geo/gdal_handles.h"

namespace ecml::geo {
namespace {

struct TranslateOptionsFree {
  void operator()(GDALTranslateOptions* o) const { GDALTranslateOptionsFree(o); }
};

DatasetPtr Open(const std::string& path) {
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  DatasetPtr ds(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!ds) Fail("raster ", path, ": cannot be opened (", LastGdalError(), ")");
  return ds;
}

}  // namespace

RasterExtent ReadRasterExtent(const std::string& path) {
  const DatasetPtr ds = Open(path);
  double gt[6];
  if (GDALGetGeoTransform(ds.get(), gt) != CE_None) Fail("raster ", path, ": has no geotransform");
  if (gt[2] != 0 || gt[4] != 0 || !(gt[1] > 0) || !(gt[5] < 0)) Fail("raster ", path, ": not a north-up grid");
  RasterExtent e;
  e.width = GDALGetRasterXSize(ds.get());
  e.height = GDALGetRasterYSize(ds.get());
  e.west = gt[0];
  e.north = gt[3];
  e.east = gt[0] + e.width * gt[1];
  e.south = gt[3] + e.height * gt[5];
  return e;
}

void CropRaster(const std::string& src, const std::string& dst, const std::array<double, 4>& window) {
  const DatasetPtr in = Open(src);
  CPLStringList args;
  args.AddString("-q");
  args.AddString("-projwin");
  for (double v : window) args.AddString(CPLSPrintf("%.17g", v));
  for (const char* co : {"COMPRESS=DEFLATE", "TILED=YES"}) {
    args.AddString("-co");
    args.AddString(co);
  }
  std::unique_ptr<GDALTranslateOptions, TranslateOptionsFree> options(GDALTranslateOptionsNew(args.List(), nullptr));
  if (!options) Fail("raster ", src, ": cannot crop (", LastGdalError(), ")");
  QuietGdalErrors quiet;
  int usage_error = 0;
  DatasetPtr out(GDALTranslate(dst.c_str(), in.get(), options.get(), &usage_error));
  if (!out) Fail("raster ", src, ": cannot crop into ", dst, " (", LastGdalError(), ")");
}

}  // namespace ecml::geo
