#include "ecml/sim/raster_io.h"

#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <vector>

#include "ecml/core/atomic_file.h"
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

GDALDataType ToGdal(RasterType type) {
  switch (type) {
    case RasterType::kByte: return GDT_Byte;
    case RasterType::kUInt16: return GDT_UInt16;
    case RasterType::kFloat32: return GDT_Float32;
  }
  return GDT_Float32;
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

void WriteRaster(const std::string& path, const Image& image, const geo::GeoTransform& transform,
                 const std::string& crs_wkt, RasterType type) {
  GDALAllRegister();
  ECML_CHECK(!image.empty(), "empty raster for ", path);
  GDALDriver* driver = GetGDALDriverManager()->GetDriverByName("GTiff");
  ECML_CHECK(driver != nullptr, "GDAL has no GTiff driver");
  WriteAtomically(path, [&](const std::string& tmp) {
    char** opts = nullptr;
    opts = CSLSetNameValue(opts, "COMPRESS", "DEFLATE");
    opts = CSLSetNameValue(opts, "TILED", "YES");
    if (image.channels == 3 && type == RasterType::kByte) opts = CSLSetNameValue(opts, "PHOTOMETRIC", "RGB");
    DatasetPtr ds(driver->Create(tmp.c_str(), image.width, image.height, image.channels, ToGdal(type), opts));
    CSLDestroy(opts);
    if (!ds) Fail("file ", path, ": cannot create (", CPLGetLastErrorMsg(), ")");
    std::array<double, 6> gt = transform.gt;
    ds->SetGeoTransform(gt.data());
    if (!crs_wkt.empty()) {
      OGRSpatialReference srs;
      if (srs.SetFromUserInput(crs_wkt.c_str()) != OGRERR_NONE) Fail("file ", path, ": bad CRS '", crs_wkt, "'");
      ds->SetSpatialRef(&srs);
    }
    const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
    std::vector<float> buf(n);
    for (int b = 0; b < image.channels; ++b) {
      const float* src = image.plane(b);
      for (std::size_t i = 0; i < n; ++i) {
        float v = src[i];
        if (type == RasterType::kByte) v = std::clamp(std::round(v * 255.0f), 0.0f, 255.0f);
        if (type == RasterType::kUInt16) v = std::clamp(std::round(v), 0.0f, 65535.0f);
        buf[i] = v;
      }
      if (ds->GetRasterBand(b + 1)->RasterIO(GF_Write, 0, 0, image.width, image.height, buf.data(), image.width,
                                             image.height, GDT_Float32, 0, 0) != CE_None)
        Fail("file ", path, ": cannot write band ", b + 1, " (", CPLGetLastErrorMsg(), ")");
    }
    ds.reset();
  });
}

}  // namespace ecml::sim
