#include "ecml/geo/geo_transform.h"

#include <gdal.h>

#include <random>

#include "ecml/core/error.h"

#include "testing.h"

namespace ecml::geo {
namespace {

TEST(GeoTransform, ForwardMatchesTheGdalFormula) {
  const GeoTransform gt{{493961.78, 0.5, 0.02, 4878793.64, -0.03, -0.5}};
  const EastNorth en = gt.PixelToCrs({10.25, 20.5});
  EXPECT_DOUBLE_EQ(en.easting, 493961.78 + 10.25 * 0.5 + 20.5 * 0.02);
  EXPECT_DOUBLE_EQ(en.northing, 4878793.64 + 10.25 * -0.03 + 20.5 * -0.5);
}

TEST(GeoTransform, InverseAgreesWithGdalInvGeoTransform) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    GeoTransform gt{{1e5 * u(rng), 2 * u(rng), 0.3 * u(rng), 1e6 * u(rng), 0.3 * u(rng), 2 * u(rng)}};
    std::array<double, 6> inv{};
    std::array<double, 6> fwd = gt.gt;
    if (!GDALInvGeoTransform(fwd.data(), inv.data())) continue;
    const EastNorth en{gt.gt[0] + 500 * u(rng), gt.gt[3] + 500 * u(rng)};
    const PixelXY p = gt.CrsToPixel(en);
    EXPECT_NEAR(p.x, inv[0] + en.easting * inv[1] + en.northing * inv[2], 1e-6);
    EXPECT_NEAR(p.y, inv[3] + en.easting * inv[4] + en.northing * inv[5], 1e-6);
    const EastNorth back = gt.PixelToCrs(p);
    EXPECT_NEAR(back.easting, en.easting, 1e-7);
    EXPECT_NEAR(back.northing, en.northing, 1e-7);
  }
}

TEST(GeoTransform, NorthUpHasSquarePixelsAndTopLeftOrigin) {
  const GeoTransform gt = GeoTransform::NorthUp(1000.0, 2000.0, 1.83);
  const EastNorth corner = gt.PixelToCrs({0, 0});
  EXPECT_DOUBLE_EQ(corner.easting, 1000.0);
  EXPECT_DOUBLE_EQ(corner.northing, 2000.0);
  const EastNorth one = gt.PixelToCrs({1, 1});
  EXPECT_DOUBLE_EQ(one.easting, 1001.83);
  EXPECT_DOUBLE_EQ(one.northing, 2000.0 - 1.83);
  EXPECT_THROW(GeoTransform::NorthUp(0, 0, 0.0), std::logic_error);
}

TEST(GeoTransform, SingularTransformIsAClearError) {
  const GeoTransform gt{{0, 1, 2, 0, 2, 4}};
  try {
    gt.CrsToPixel({1, 1});
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("singular"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::geo
