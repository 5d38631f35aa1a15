#pragma once
/// Checks shared by the SatelliteMap tests: loaded pixels against the ground pattern.
#include <algorithm>
#include <functional>
#include <vector>

#include "ecml/geo/satellite_map.h"
#include "raster_fixtures.h"

namespace ecml::geo::fixtures {

inline MapLoadOptions Options(double mpp = 1.83, std::optional<double> source_mpp = std::nullopt) {
  MapLoadOptions o;
  o.mpp = mpp;
  o.source_mpp = source_mpp;
  o.progress = false;
  return o;
}

struct PatternError {
  double mean = 0, max = 0;
  int count = 0;
};

/// Compares each map pixel with Pattern at its centre's UTM 33N position (`to_ground` maps a
/// pixel centre to the easting/northing Pattern takes). Pixels within 2 px of data-less pixels
/// (outside the source footprint) are skipped.
inline PatternError ComparePattern(const SatelliteMap& map, const std::function<EastNorth(PixelXY)>& to_ground) {
  const Image& rgb = map.rgb();
  std::vector<std::uint8_t> valid(static_cast<std::size_t>(map.width() * map.height()));
  for (int y = 0; y < map.height(); ++y)
    for (int x = 0; x < map.width(); ++x)
      valid[static_cast<std::size_t>(y * map.width() + x)] =
          rgb.at(0, y, x) > 0.02f || rgb.at(1, y, x) > 0.02f || rgb.at(2, y, x) > 0.02f;
  PatternError err;
  for (int y = 2; y < map.height() - 2; ++y)
    for (int x = 2; x < map.width() - 2; ++x) {
      bool inside = true;
      for (int dy = -2; dy <= 2 && inside; ++dy)
        for (int dx = -2; dx <= 2 && inside; ++dx)
          inside = valid[static_cast<std::size_t>((y + dy) * map.width() + x + dx)] != 0;
      if (!inside) continue;
      const EastNorth g = to_ground({x + 0.5, y + 0.5});
      const auto expected = Pattern(g.easting, g.northing);
      for (int c = 0; c < 3; ++c) {
        const double e = std::abs(rgb.at(c, y, x) - expected[static_cast<std::size_t>(c)]);
        err.mean += e;
        err.max = std::max(err.max, e);
        ++err.count;
      }
    }
  if (err.count) err.mean /= err.count;
  return err;
}

/// Ground (UTM 33N) position of a map pixel, through the map's CRS and an independent OGR transform.
inline std::function<EastNorth(PixelXY)> ViaUtm33(const SatelliteMap& map) {
  auto from = std::make_shared<OGRSpatialReference>(Srs(map.crs_wkt()));
  auto utm = std::make_shared<OGRSpatialReference>(Srs("EPSG:32633"));
  std::shared_ptr<OGRCoordinateTransformation> t(MakeTransform(*from, *utm, "test").release(),
                                                 OGRCoordinateTransformation::DestroyCT);
  return [&map, t](PixelXY p) {
    EastNorth en = map.PixelToCrs(p);
    t->Transform(1, &en.easting, &en.northing);
    return en;
  };
}

#define EXPECT_PATTERN(map, to_ground, mean_tol, max_tol)                       \
  do {                                                                          \
    const auto err_ = ::ecml::geo::fixtures::ComparePattern(map, to_ground);     \
    EXPECT_GT(err_.count, 3 * (map).width() * (map).height() / 2);              \
    EXPECT_LT(err_.mean, mean_tol);                                             \
    EXPECT_LT(err_.max, max_tol);                                               \
  } while (0)

/// Error message of `fn`, or "" when it does not throw ecml::Error.
template <typename Fn>
std::string ErrorOf(Fn&& fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace ecml::geo::fixtures
