#include "ecml/sim/geodesy.h"

#include <ogr_spatialref.h>

#include "ecml/core/error.h"

namespace ecml::sim {

struct CrsToLatLon::Impl {
  OGRSpatialReference crs, wgs84;
  std::unique_ptr<OGRCoordinateTransformation> forward, inverse;
};

CrsToLatLon::CrsToLatLon(const std::string& crs) : impl_(std::make_unique<Impl>()) {
  if (crs.empty() || impl_->crs.SetFromUserInput(crs.c_str()) != OGRERR_NONE)
    Fail("CRS '", crs.substr(0, 80), "': not a CRS OGR understands");
  impl_->wgs84.SetWellKnownGeogCS("WGS84");
  impl_->crs.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  impl_->wgs84.SetAxisMappingStrategy(OAMS_TRADITIONAL_GIS_ORDER);
  impl_->forward.reset(OGRCreateCoordinateTransformation(&impl_->crs, &impl_->wgs84));
  impl_->inverse.reset(OGRCreateCoordinateTransformation(&impl_->wgs84, &impl_->crs));
  if (!impl_->forward || !impl_->inverse) Fail("CRS '", crs.substr(0, 80), "': no transformation to WGS84");
}

CrsToLatLon::~CrsToLatLon() = default;

LatLon CrsToLatLon::ToLatLon(EastNorth en) const {
  double x = en.easting, y = en.northing;
  if (!impl_->forward->Transform(1, &x, &y)) Fail("cannot convert E ", en.easting, " N ", en.northing, " to WGS84");
  return {y, x};
}

EastNorth CrsToLatLon::ToCrs(LatLon ll) const {
  double x = ll.lon, y = ll.lat;
  if (!impl_->inverse->Transform(1, &x, &y)) Fail("cannot convert lat ", ll.lat, " lon ", ll.lon, " to the CRS");
  return {x, y};
}

}  // namespace ecml::sim
