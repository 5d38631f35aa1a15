#pragma once
/// CRS metres <-> WGS84 lat/lon for the OXTS records (OGR, traditional lon/lat axis order).
#include <memory>
#include <string>

#include "ecml/core/pose.h"

namespace ecml::sim {

class CrsToLatLon {
 public:
  /// `crs` as WKT or "EPSG:NNNN"; throws ecml::Error when OGR cannot use it.
  explicit CrsToLatLon(const std::string& crs);
  ~CrsToLatLon();
  CrsToLatLon(const CrsToLatLon&) = delete;
  CrsToLatLon& operator=(const CrsToLatLon&) = delete;

  LatLon ToLatLon(EastNorth en) const;
  EastNorth ToCrs(LatLon ll) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ecml::sim
