#pragma once
/// Choice of the metric working CRS for a georeferenced raster (internal to geo): the raster's
/// own when it is projected in metres with ground-true scale, else the WGS84 UTM zone of the
/// raster centre. Web Mercator always goes to UTM: its nominal metres are 1/cos(lat) too long.
#include <ogr_spatialref.h>

#include <string>

#include "ecml/core/pose.h"

namespace ecml::geo {

/// True for EPSG:3857 and its aliases (900913, 3785, 102100, 102113) and spherical Mercator
/// definitions (+proj=merc on the 6378137 m sphere).
bool IsWebMercator(const OGRSpatialReference& srs);

/// EPSG code of the WGS84 UTM zone containing `ll` (326zz north, 327zz south).
/// Throws ecml::Error naming `what` outside UTM's latitude band (80 S .. 84 N).
int UtmEpsg(LatLon ll, const std::string& what);

/// Ground metres per CRS unit at `at` (a CRS position), measured with 1-unit-scaled steps east
/// and north on the WGS84 ellipsoid. 1.0 for ground-true metric projections.
double PointScale(const OGRSpatialReference& srs, EastNorth at, const std::string& what);

struct MetricCrs {
  OGRSpatialReference srs;  ///< traditional GIS axis order
  bool is_source = false;   ///< true when it is the raster's own CRS
};

/// The working CRS for a raster in `source` whose centre is `centre` (in `source` units).
MetricCrs ChooseMetricCrs(const OGRSpatialReference& source, EastNorth centre, const std::string& what);

}  // namespace ecml::geo
