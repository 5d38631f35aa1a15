#include "ecml/geo/metric_crs.h"

#include "ecml/core/error.h"
#include "ecml/geo/gdal_handles.h"
#include "raster_fixtures.h"

namespace ecml::geo {
namespace {

TEST(MetricCrs, RecognisesWebMercator) {
  EnsureGdalRegistered();
  EXPECT_TRUE(IsWebMercator(fixtures::Srs("EPSG:3857")));
  EXPECT_TRUE(IsWebMercator(fixtures::Srs("EPSG:900913")));
  EXPECT_TRUE(IsWebMercator(fixtures::Srs(
      "+proj=merc +a=6378137 +b=6378137 +lat_ts=0 +lon_0=0 +x_0=0 +y_0=0 +k=1 +units=m +nadgrids=@null +no_defs")));
  EXPECT_FALSE(IsWebMercator(fixtures::Srs("EPSG:3395")));  // ellipsoidal World Mercator
  EXPECT_FALSE(IsWebMercator(fixtures::Srs("EPSG:32633")));
  EXPECT_FALSE(IsWebMercator(fixtures::Srs("EPSG:4326")));
}

TEST(MetricCrs, UtmZones) {
  EXPECT_EQ(UtmEpsg({42.455, 15.0}, "t"), 32633);
  EXPECT_EQ(UtmEpsg({44.06, -123.08}, "t"), 32610);
  EXPECT_EQ(UtmEpsg({42.28, -83.74}, "t"), 32617);  // Ann Arbor
  EXPECT_EQ(UtmEpsg({-33.86, 151.2}, "t"), 32756);
  EXPECT_EQ(UtmEpsg({0.0, 179.99}, "t"), 32660);
  EXPECT_EQ(UtmEpsg({0.0, -180.0}, "t"), 32601);
  EXPECT_EQ(UtmEpsg({0.0, 0.0}, "t"), 32631);
  EXPECT_THROW(UtmEpsg({84.5, 0.0}, "t"), Error);
  EXPECT_THROW(UtmEpsg({-80.5, 0.0}, "t"), Error);
}

TEST(MetricCrs, PointScaleIsGroundMetresPerCrsUnit) {
  EnsureGdalRegistered();
  // Transverse Mercator's 0.9996 on the central meridian; 1.0004 would be off by 8e-4.
  double e = 15.0, n = 42.0;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:32633"), e, n);
  EXPECT_NEAR(PointScale(fixtures::Srs("EPSG:32633"), {e, n}, "t"), 1.0 / 0.9996, 2e-5);
  // Web Mercator: a nominal metre is cos(lat) ground metres.
  double x = 10.0, y = 60.0;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:3857"), x, y);
  EXPECT_NEAR(PointScale(fixtures::Srs("EPSG:3857"), {x, y}, "t"), 0.5, 2e-3);
}

TEST(MetricCrs, Choice) {
  EnsureGdalRegistered();
  double e = 15.0, n = 42.0;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:32633"), e, n);
  const MetricCrs own = ChooseMetricCrs(fixtures::Srs("EPSG:32633"), {e, n}, "t");
  EXPECT_TRUE(own.is_source);
  const MetricCrs geographic = ChooseMetricCrs(fixtures::Srs("EPSG:4326"), {-123.08, 44.06}, "t");
  EXPECT_FALSE(geographic.is_source);
  EXPECT_STREQ(geographic.srs.GetAuthorityCode(nullptr), "32610");
  double x = -123.08, y = 44.06;
  fixtures::Transform(Wgs84(), fixtures::Srs("EPSG:3857"), x, y);
  const MetricCrs mercator = ChooseMetricCrs(fixtures::Srs("EPSG:3857"), {x, y}, "t");
  EXPECT_FALSE(mercator.is_source);
  EXPECT_STREQ(mercator.srs.GetAuthorityCode(nullptr), "32610");
  // Feet are not metres: US survey feet state plane (Oregon North) goes to UTM.
  const OGRSpatialReference feet = fixtures::Srs("EPSG:2269");
  double fx = -123.08, fy = 44.06;
  fixtures::Transform(Wgs84(), feet, fx, fy);
  EXPECT_FALSE(ChooseMetricCrs(feet, {fx, fy}, "t").is_source);
  // Metre state plane (Oregon North, NAD83 metres) is kept: its scale is within 1% of true.
  const OGRSpatialReference metres = fixtures::Srs("EPSG:32126");
  double mx = -123.08, my = 44.06;
  fixtures::Transform(Wgs84(), metres, mx, my);
  EXPECT_TRUE(ChooseMetricCrs(metres, {mx, my}, "t").is_source);
}

}  // namespace
}  // namespace ecml::geo
