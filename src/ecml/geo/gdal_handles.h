#pragma once
/// Owning handles for GDAL/OGR C objects and the one-time driver registration. Internal to geo
/// (and the simulator's raster code): the rest of ecml never sees GDAL types.
#include <gdal.h>
#include <ogr_spatialref.h>

#include <memory>
#include <string>

namespace ecml::geo {

/// Registers all GDAL drivers exactly once (thread-safe); call before any GDAL use.
void EnsureGdalRegistered();

struct DatasetCloser {
  void operator()(GDALDatasetH ds) const { GDALClose(ds); }
};
using DatasetPtr = std::unique_ptr<std::remove_pointer_t<GDALDatasetH>, DatasetCloser>;

struct TransformDeleter {
  void operator()(OGRCoordinateTransformation* t) const { OGRCoordinateTransformation::DestroyCT(t); }
};
using TransformPtr = std::unique_ptr<OGRCoordinateTransformation, TransformDeleter>;

/// A spatial reference from WKT, "EPSG:NNNN", PROJ strings (anything SetFromUserInput takes),
/// with traditional GIS axis order (x = easting/longitude, y = northing/latitude).
/// Throws ecml::Error naming `what` when the definition is not understood.
OGRSpatialReference ParseSrs(const std::string& definition, const std::string& what);

/// WGS84 geographic (EPSG:4326) in traditional GIS order (lon, lat).
OGRSpatialReference Wgs84();

/// A transform from `from` to `to`; throws ecml::Error naming `what` when PROJ has none.
TransformPtr MakeTransform(const OGRSpatialReference& from, const OGRSpatialReference& to,
                           const std::string& what);

/// WKT (WKT1 when it can express the CRS, else WKT2) of a spatial reference.
std::string ToWkt(const OGRSpatialReference& srs);

/// The last GDAL/CPL error message, or "unknown GDAL error".
std::string LastGdalError();

/// Silences GDAL's stderr messages for its lifetime (errors are still kept for LastGdalError).
class QuietGdalErrors {
 public:
  QuietGdalErrors();
  ~QuietGdalErrors();
  QuietGdalErrors(const QuietGdalErrors&) = delete;
  QuietGdalErrors& operator=(const QuietGdalErrors&) = delete;
};

}  // namespace ecml::geo
