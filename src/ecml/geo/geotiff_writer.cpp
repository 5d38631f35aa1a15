#include "ecml/geo/geotiff_writer.h"

#include <cpl_string.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
#include <vector>

#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/geo/gdal_handles.h"

namespace ecml::geo {
namespace {

GDALDataType ToGdal(GeoTiffType type) {
  switch (type) {
    case GeoTiffType::kByte: return GDT_Byte;
    case GeoTiffType::kUInt16:
    case GeoTiffType::kUInt16Raw: return GDT_UInt16;
    case GeoTiffType::kFloat32: return GDT_Float32;
  }
  return GDT_Float32;
}

/// One band converted to the output type's unit: [0, 1] -> [0, max] for integer types.
std::vector<float> ConvertPlane(const Image& image, int c, GeoTiffType type) {
  const float* src = image.plane(c);
  const std::size_t n = static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height);
  std::vector<float> out(src, src + n);
  if (type == GeoTiffType::kFloat32) return out;
  if (type == GeoTiffType::kUInt16Raw) {
    for (float& v : out) v = std::isfinite(v) ? std::round(std::clamp(v, 0.0f, 65535.0f)) : 0.0f;
    return out;
  }
  const float max = type == GeoTiffType::kByte ? 255.0f : 65535.0f;
  for (float& v : out) v = std::isfinite(v) ? std::round(std::clamp(v, 0.0f, 1.0f) * max) : 0.0f;
  return out;
}

void WriteBands(GDALDatasetH ds, const Image& image, GeoTiffType type, const std::string& path) {
  for (int c = 0; c < image.channels; ++c) {
    std::vector<float> plane = ConvertPlane(image, c, type);
    GDALRasterBandH band = GDALGetRasterBand(ds, c + 1);
    if (type == GeoTiffType::kByte && image.channels >= 3 && c < 4) {
      static const GDALColorInterp kRgba[] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand, GCI_AlphaBand};
      GDALSetRasterColorInterpretation(band, kRgba[c]);
    }
    if (GDALRasterIO(band, GF_Write, 0, 0, image.width, image.height, plane.data(), image.width,
                     image.height, GDT_Float32, 0, 0) != CE_None)
      Fail("GeoTIFF ", path, ": writing band ", c + 1, " failed: ", LastGdalError());
  }
}

/// Creates `file` (the temporary) and writes everything; messages name the final `path`.
void WriteDataset(const std::string& file, const std::string& path, const Image& image,
                  const GeoTransform& transform, const std::string& crs, GeoTiffType type) {
  GDALDriverH driver = GDALGetDriverByName("GTiff");
  if (!driver) Fail("GeoTIFF ", path, ": GDAL has no GTiff driver");
  CPLStringList create_options;
  create_options.SetNameValue("COMPRESS", "DEFLATE");
  create_options.SetNameValue("PREDICTOR", type == GeoTiffType::kFloat32 ? "3" : "2");
  create_options.SetNameValue("TILED", "YES");
  create_options.SetNameValue("BIGTIFF", "IF_SAFER");
  if (type == GeoTiffType::kByte && (image.channels == 3 || image.channels == 4))
    create_options.SetNameValue("PHOTOMETRIC", "RGB");
  if (type == GeoTiffType::kByte && image.channels >= 4) create_options.SetNameValue("ALPHA", "UNASSOCIATED");
  DatasetPtr ds(GDALCreate(driver, file.c_str(), image.width, image.height, image.channels,
                           ToGdal(type), create_options.List()));
  if (!ds) Fail("GeoTIFF ", path, ": cannot create (", LastGdalError(), ")");
  std::array<double, 6> gt = transform.gt;
  if (GDALSetGeoTransform(ds.get(), gt.data()) != CE_None)
    Fail("GeoTIFF ", path, ": cannot store the geotransform (", LastGdalError(), ")");
  if (!crs.empty()) {
    OGRSpatialReference srs = ParseSrs(crs, "GeoTIFF " + path);
    if (GDALSetSpatialRef(ds.get(), OGRSpatialReference::ToHandle(&srs)) != CE_None)
      Fail("GeoTIFF ", path, ": cannot store the CRS (", LastGdalError(), ")");
  }
  WriteBands(ds.get(), image, type, path);
  CPLErrorReset();
  ds.reset();  // flushes and closes
  if (CPLGetLastErrorType() >= CE_Failure) Fail("GeoTIFF ", path, ": writing failed: ", LastGdalError());
}

}  // namespace

void WriteGeoTiff(const std::string& path, const Image& image, const GeoTransform& transform,
                  const std::string& crs_wkt_or_epsg, GeoTiffType type) {
  if (image.channels < 1 || image.width < 1 || image.height < 1)
    Fail("GeoTIFF ", path, ": cannot write an empty image (", image.channels, " x ", image.height,
         " x ", image.width, ")");
  EnsureGdalRegistered();
  QuietGdalErrors quiet;
  // What GeoTIFF tags cannot hold (some CRSs) GDAL keeps in a .aux.xml beside the file: it moves
  // with the file (first, so the finished file never lacks it).
  const std::string aux = path + ".aux.xml";
  std::error_code ec;
  std::filesystem::remove(aux, ec);
  WriteAtomically(path, [&](const std::string& tmp) {
    try {
      WriteDataset(tmp, path, image, transform, crs_wkt_or_epsg, type);
    } catch (...) {
      std::filesystem::remove(tmp + ".aux.xml", ec);
      throw;
    }
    if (std::filesystem::exists(tmp + ".aux.xml", ec)) std::filesystem::rename(tmp + ".aux.xml", aux, ec);
  });
}

}  // namespace ecml::geo
