#include "ecml/geo/metric_crs.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "ecml/core/error.h"
#include "ecml/geo/gdal_handles.h"

namespace ecml::geo {
namespace {

constexpr double kWgs84A = 6378137.0;
constexpr double kWgs84E2 = 6.69437999014e-3;
/// A metre-unit projection whose ground scale differs from 1 by more than this goes to UTM.
constexpr double kMaxScaleError = 0.01;

/// Ground length of a small step (dlat, dlon in degrees) at latitude `lat_deg` on WGS84:
/// meridional radius M and prime-vertical radius N.
double LocalDistance(double lat_deg, double dlat_deg, double dlon_deg) {
  const double s = std::sin(DegToRad(lat_deg));
  const double w = 1.0 - kWgs84E2 * s * s;
  const double m = kWgs84A * (1.0 - kWgs84E2) / (w * std::sqrt(w));
  const double n = kWgs84A / std::sqrt(w);
  const double dy = m * DegToRad(dlat_deg);
  const double dx = n * std::cos(DegToRad(lat_deg)) * DegToRad(dlon_deg);
  return std::hypot(dx, dy);
}

LatLon ToLatLon(OGRCoordinateTransformation& to_wgs84, EastNorth en, const std::string& what) {
  double x = en.easting, y = en.northing;
  if (!to_wgs84.Transform(1, &x, &y) || !std::isfinite(x) || !std::isfinite(y))
    Fail(what, ": cannot convert (", en.easting, ", ", en.northing, ") to latitude/longitude");
  return {y, x};
}

}  // namespace

bool IsWebMercator(const OGRSpatialReference& srs) {
  if (!srs.IsProjected()) return false;
  const char* name = srs.GetAuthorityName("PROJCS");
  const char* code = srs.GetAuthorityCode("PROJCS");
  if (name && code && (EQUAL(name, "EPSG") || EQUAL(name, "ESRI"))) {
    for (const char* alias : {"3857", "900913", "3785", "102100", "102113"})
      if (std::strcmp(code, alias) == 0) return true;
  }
  char* proj4 = nullptr;
  QuietGdalErrors quiet;
  bool spherical_mercator = false;
  if (srs.exportToProj4(&proj4) == OGRERR_NONE && proj4) {
    const std::string p = proj4;
    spherical_mercator = p.find("+proj=merc") != std::string::npos &&
                         (p.find("+a=6378137 +b=6378137") != std::string::npos ||
                          p.find("+R=6378137") != std::string::npos);
  }
  CPLFree(proj4);
  return spherical_mercator;
}

int UtmEpsg(LatLon ll, const std::string& what) {
  if (!(ll.lat >= -80.0 && ll.lat <= 84.0))
    Fail(what, ": latitude ", ll.lat, " is outside the UTM band (80 S .. 84 N); reproject the raster to a "
         "metric CRS first (e.g. gdalwarp -t_srs EPSG:3413)");
  double lon = WrapDeg(ll.lon);  // (-180, 180]
  if (lon >= 180.0) lon = -180.0;  // the antimeridian starts zone 1
  const int zone = std::min(60, std::max(1, static_cast<int>(std::floor((lon + 180.0) / 6.0)) + 1));
  return (ll.lat >= 0 ? 32600 : 32700) + zone;
}

double PointScale(const OGRSpatialReference& srs, EastNorth at, const std::string& what) {
  const OGRSpatialReference wgs84 = Wgs84();
  TransformPtr to_wgs84 = MakeTransform(srs, wgs84, what);
  const double step = 10.0;  // CRS units
  const LatLon c = ToLatLon(*to_wgs84, at, what);
  const LatLon e = ToLatLon(*to_wgs84, {at.easting + step, at.northing}, what);
  const LatLon n = ToLatLon(*to_wgs84, {at.easting, at.northing + step}, what);
  const double de = LocalDistance(c.lat, e.lat - c.lat, WrapDeg(e.lon - c.lon));
  const double dn = LocalDistance(c.lat, n.lat - c.lat, WrapDeg(n.lon - c.lon));
  return 0.5 * (de + dn) / step;
}

MetricCrs ChooseMetricCrs(const OGRSpatialReference& source, EastNorth centre, const std::string& what) {
  if (source.IsLocal() || source.IsGeocentric() || !(source.IsProjected() || source.IsGeographic()))
    Fail(what, ": unsupported coordinate reference system (only geographic and projected CRSs): ",
         source.GetName() ? source.GetName() : "unnamed");
  const bool metres = source.IsProjected() && std::abs(source.GetLinearUnits() - 1.0) < 1e-12;
  if (metres && !IsWebMercator(source) && std::abs(PointScale(source, centre, what) - 1.0) <= kMaxScaleError)
    return {source, true};

  TransformPtr to_wgs84 = MakeTransform(source, Wgs84(), what);
  const LatLon ll = ToLatLon(*to_wgs84, centre, what);
  MetricCrs utm;
  if (utm.srs.importFromEPSG(UtmEpsg(ll, what)) != OGRERR_NONE)
    Fail(what, ": PROJ has no definition for EPSG:", UtmEpsg(ll, what));
  utm.srs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  return utm;
}

}  // namespace ecml::geo
