#include "ecml/sim/raster_io.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <filesystem>
#include <memory>

#include "ecml/core/error.h"

namespace ecml::sim {
namespace {

struct DatasetCloser {
  void operator()(GDALDataset* ds) const { GDALClose(ds); }
};
using DatasetPtr = std::unique_ptr<GDALDataset, DatasetCloser>;

DatasetPtr Open(const std::string& path) {
  GDALAllRegister();
  if (!std::filesystem::exists(path)) Fail("file ", path, ": not found");
  CPLPushErrorHandler(CPLQuietErrorHandler);
  DatasetPtr ds(static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly)));
  CPLPopErrorHandler();
  if (!ds) Fail("file ", path, ": not a raster GDAL can open (", CPLGetLastErrorMsg(), ")");
  if (ds->GetRasterCount() < 1) Fail("file ", path, ": has no raster bands");
  return ds;
}

Raster Info(GDALDataset& ds, const std::string& path) {
  Raster r;
  r.source_width = ds.GetRasterXSize();
  r.source_height = ds.GetRasterYSize();
  if (ds.GetGeoTransform(r.transform.gt.data()) != CE_None)
    Fail("file ", path, ": has no geotransform (the simulator needs georeferenced rasters)");
  if (const OGRSpatialReference* srs = ds.GetSpatialRef()) {
    char* wkt = nullptr;
    srs->exportToWkt(&wkt);
    r.crs_wkt = wkt ? wkt : "";
    CPLFree(wkt);
  }
  return r;
}

}  // namespace

Raster ReadRasterInfo(const std::string& path) {
  DatasetPtr ds = Open(path);
  return Info(*ds, path);
}

Raster ReadRaster(const std::string& path, const RasterWindow& window) {
  DatasetPtr ds = Open(path);
  Raster r = Info(*ds, path);
  RasterWindow w = window;
  if (w.cols == 0 || w.rows == 0) w = {0, 0, r.source_width, r.source_height};
  if (w.col0 < 0 || w.row0 < 0 || w.cols <= 0 || w.rows <= 0 || w.col0 + w.cols > r.source_width ||
      w.row0 + w.rows > r.source_height)
    Fail("file ", path, ": window ", w.col0, ",", w.row0, " ", w.cols, "x", w.rows, " outside its ",
         r.source_width, "x", r.source_height, " cells");
  const int bands = ds->GetRasterCount();
  r.image = Image(bands, w.rows, w.cols);
  for (int b = 0; b < bands; ++b) {
    const CPLErr err = ds->GetRasterBand(b + 1)->RasterIO(GF_Read, w.col0, w.row0, w.cols, w.rows, r.image.plane(b),
                                                          w.cols, w.rows, GDT_Float32, 0, 0);
    if (err != CE_None) Fail("file ", path, ": cannot read band ", b + 1, " (", CPLGetLastErrorMsg(), ")");
  }
  auto& gt = r.transform.gt;
  gt[0] += w.col0 * gt[1] + w.row0 * gt[2];
  gt[3] += w.col0 * gt[4] + w.row0 * gt[5];
  return r;
}

}  // namespace ecml::sim
