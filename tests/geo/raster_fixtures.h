#pragma once
/// Test rasters for the geo tests: real files in real formats (GeoTIFF, PNG + world file,
/// MBTiles), written through GDAL, filled with a ground-anchored pattern so that a loaded map
/// can be checked pixel by pixel against the pattern at its pixels' ground positions.
#include <cpl_string.h>
#include <gdal.h>
#include <gdal_utils.h>
#include <ogr_spatialref.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/geo/gdal_handles.h"
#include "ecml/geo/geo_transform.h"
#include "testing.h"

namespace ecml::geo::fixtures {

/// Channel-major 8-bit pixels (C x H x W).
struct Bytes {
  int channels = 0, height = 0, width = 0;
  std::vector<std::uint8_t> data;
  Bytes(int c, int h, int w) : channels(c), height(h), width(w),
      data(static_cast<std::size_t>(c * h * w), 0) {}
  std::uint8_t& at(int c, int y, int x) { return data[static_cast<std::size_t>((c * height + y) * width + x)]; }
};

/// A colour pattern anchored to UTM 33N ground coordinates (period tens of metres).
inline std::array<double, 3> Pattern(double east, double north) {
  constexpr double k2Pi = 2.0 * kPi;
  return {0.5 + 0.4 * std::sin(k2Pi * east / 61.0),
          0.5 + 0.4 * std::sin(k2Pi * north / 47.0),
          0.5 + 0.4 * std::sin(k2Pi * (east + north) / 83.0)};
}

inline OGRSpatialReference Srs(const std::string& def) { return ParseSrs(def, "test"); }

/// Transforms (x, y) in place from `from` to `to` (traditional GIS order).
inline void Transform(const OGRSpatialReference& from, const OGRSpatialReference& to, double& x, double& y) {
  TransformPtr t = MakeTransform(from, to, "test");
  ASSERT_TRUE(t->Transform(1, &x, &y));
}

/// Samples Pattern at every pixel centre of a raster with geotransform `gt` in `crs`.
inline Bytes PatternRaster(int width, int height, const GeoTransform& gt, const std::string& crs) {
  const OGRSpatialReference source = Srs(crs), utm = Srs("EPSG:32633");
  TransformPtr to_utm = MakeTransform(source, utm, "test");
  Bytes out(3, height, width);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const EastNorth en = gt.PixelToCrs({x + 0.5, y + 0.5});
      double e = en.easting, n = en.northing;
      EXPECT_TRUE(to_utm->Transform(1, &e, &n));
      const auto rgb = Pattern(e, n);
      for (int c = 0; c < 3; ++c) out.at(c, y, x) = static_cast<std::uint8_t>(std::lround(rgb[static_cast<std::size_t>(c)] * 255.0));
    }
  return out;
}

/// An in-memory GDAL dataset holding `bytes`, optionally georeferenced.
inline DatasetPtr MemDataset(const Bytes& bytes, const GeoTransform* gt, const std::string& crs) {
  EnsureGdalRegistered();
  DatasetPtr ds(GDALCreate(GDALGetDriverByName("MEM"), "", bytes.width, bytes.height, bytes.channels, GDT_Byte, nullptr));
  for (int c = 0; c < bytes.channels; ++c) {
    GDALRasterBandH band = GDALGetRasterBand(ds.get(), c + 1);
    std::vector<std::uint8_t> plane(bytes.data.begin() + static_cast<std::ptrdiff_t>(c) * bytes.width * bytes.height,
                                    bytes.data.begin() + static_cast<std::ptrdiff_t>(c + 1) * bytes.width * bytes.height);
    EXPECT_EQ(GDALRasterIO(band, GF_Write, 0, 0, bytes.width, bytes.height, plane.data(), bytes.width, bytes.height,
                           GDT_Byte, 0, 0), CE_None);
    if (bytes.channels >= 3 && c < 3) GDALSetRasterColorInterpretation(band, c == 0 ? GCI_RedBand : c == 1 ? GCI_GreenBand : GCI_BlueBand);
    if (bytes.channels == 4 && c == 3) GDALSetRasterColorInterpretation(band, GCI_AlphaBand);
    if (bytes.channels == 2 && c == 1) GDALSetRasterColorInterpretation(band, GCI_AlphaBand);
  }
  if (gt) {
    std::array<double, 6> g = gt->gt;
    GDALSetGeoTransform(ds.get(), g.data());
  }
  if (!crs.empty()) {
    OGRSpatialReference srs = Srs(crs);
    GDALSetSpatialRef(ds.get(), OGRSpatialReference::ToHandle(&srs));
  }
  return ds;
}

/// Copies `ds` to `path` with `driver` ("GTiff", "PNG", "MBTiles", ...).
inline void CopyTo(GDALDatasetH ds, const std::string& path, const char* driver,
                   const std::vector<std::string>& options = {}) {
  EnsureGdalRegistered();
  CPLStringList opts;
  for (const auto& o : options) opts.AddString(o.c_str());
  DatasetPtr out(GDALCreateCopy(GDALGetDriverByName(driver), path.c_str(), ds, FALSE, opts.List(), nullptr, nullptr));
  ASSERT_TRUE(out) << driver << " " << path << ": " << CPLGetLastErrorMsg();
}

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  out << text;
}

/// An ESRI world file (.pgw/.jgw/.wld): pixel sizes, rotations, centre of the top-left pixel.
inline void WriteWorldFile(const std::string& path, const GeoTransform& gt) {
  const auto& g = gt.gt;
  const EastNorth centre = gt.PixelToCrs({0.5, 0.5});
  WriteText(path, CPLSPrintf("%.15g\n%.15g\n%.15g\n%.15g\n%.15f\n%.15f\n", g[1], g[4], g[2], g[5],
                             centre.easting, centre.northing));
}

/// Ground length (m) of a step of `dlon_deg` along the parallel at `lat_deg` on WGS84.
inline double ParallelMetres(double lat_deg, double dlon_deg) {
  const double a = 6378137.0, e2 = 6.69437999014e-3;
  const double s = std::sin(DegToRad(lat_deg));
  return a / std::sqrt(1.0 - e2 * s * s) * std::cos(DegToRad(lat_deg)) * DegToRad(dlon_deg);
}

}  // namespace ecml::geo::fixtures
