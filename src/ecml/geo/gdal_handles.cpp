#include "ecml/geo/gdal_handles.h"

#include <cpl_error.h>

#include <mutex>

#include "ecml/core/error.h"

namespace ecml::geo {

void EnsureGdalRegistered() {
  static std::once_flag once;
  std::call_once(once, [] { GDALAllRegister(); });
}

OGRSpatialReference ParseSrs(const std::string& definition, const std::string& what) {
  QuietGdalErrors quiet;
  OGRSpatialReference srs;
  if (definition.empty() || srs.SetFromUserInput(definition.c_str()) != OGRERR_NONE)
    Fail(what, ": coordinate reference system not understood: '", definition.substr(0, 200), "'");
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

OGRSpatialReference Wgs84() {
  OGRSpatialReference srs;
  srs.importFromEPSG(4326);
  srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return srs;
}

TransformPtr MakeTransform(const OGRSpatialReference& from, const OGRSpatialReference& to,
                           const std::string& what) {
  QuietGdalErrors quiet;
  TransformPtr t(OGRCreateCoordinateTransformation(&from, &to));
  if (!t) Fail(what, ": no coordinate transformation available (", LastGdalError(), ")");
  return t;
}

std::string ToWkt(const OGRSpatialReference& srs) {
  QuietGdalErrors quiet;
  char* wkt = nullptr;
  if (srs.exportToWkt(&wkt) != OGRERR_NONE || wkt == nullptr || *wkt == '\0') {
    CPLFree(wkt);
    wkt = nullptr;
    const char* const options[] = {"FORMAT=WKT2_2019", nullptr};
    srs.exportToWkt(&wkt, options);
  }
  std::string out = wkt ? wkt : "";
  CPLFree(wkt);
  return out;
}

std::string LastGdalError() {
  const char* msg = CPLGetLastErrorMsg();
  return (msg && *msg) ? std::string(msg) : std::string("unknown GDAL error");
}

QuietGdalErrors::QuietGdalErrors() {
  CPLPushErrorHandler(CPLQuietErrorHandler);
  CPLErrorReset();
}
QuietGdalErrors::~QuietGdalErrors() { CPLPopErrorHandler(); }

}  // namespace ecml::geo
