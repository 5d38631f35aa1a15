/// The real files in ../shared/fixtures (skipped when ../shared is absent).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

TEST(Fixtures, KittiVelodyneScan) {
  ECML_REQUIRE_SHARED(shared);
  const std::string path = shared + "/fixtures/kitti/velodyne_example.bin";
  EXPECT_EQ(DetectCloudFormat(path), CloudFormat::kKittiBin);
  const PointCloud c = ReadPointCloud(path);
  EXPECT_EQ(c.size() + c.dropped_nonfinite, 120610u);
  EXPECT_EQ(c.dropped_nonfinite, 0u);
  EXPECT_TRUE(c.has_intensity);
  double max_range = 0, max_i = 0;
  for (const Point& p : c.points) {
    max_range = std::max(max_range, std::hypot(static_cast<double>(p.x), static_cast<double>(p.y)));
    max_i = std::max(max_i, static_cast<double>(p.intensity));
  }
  EXPECT_GT(max_range, 50.0);  // an HDL-64E sees far
  EXPECT_LT(max_range, 130.0);
  EXPECT_LE(max_i, 1.0);  // KITTI reflectance is 0..1
}

TEST(Fixtures, AutzenLas) {
  ECML_REQUIRE_SHARED(shared);
  const std::string path = shared + "/fixtures/las/autzen_trim.las";
  const PointCloud c = ReadPointCloud(path);
  EXPECT_EQ(c.size(), 110000u);
  // Its GeoTIFF keys are user-defined (ProjectedCSTypeGeoKey = 32767), so the CRS comes from its
  // WKT record: NAD83(HARN) Lambert Conformal Conic in feet with EPSG:2994's parameters
  // (Oregon Lambert: parallels 43 and 45.5, origin 41.75 N 120.5 W, false easting 400 km).
  for (const char* part : {"NAD83_High_Accuracy_Regional_Network", "Lambert_Conformal_Conic_2SP",
                           "\"standard_parallel_1\",43]", "\"standard_parallel_2\",45.5]",
                           "\"latitude_of_origin\",41.75]", "\"central_meridian\",-120.5]",
                           "\"false_easting\",1312335.958005249]", "UNIT[\"foot\",0.3048"})
    EXPECT_NE(c.crs_wkt.find(part), std::string::npos) << part << " not in " << c.crs_wkt;
  EXPECT_NEAR(400000.0 / 0.3048, 1312335.958005249, 1e-6);
  // The header's bounding box (max x, min x, max y, min y, max z, min z at byte 179) is reached
  // by the scaled and offset points: float storage costs at most 1/16 ft at 850,000 ft.
  const std::string bytes = testing::ReadBytes(path);
  double box[6];
  std::memcpy(box, bytes.data() + 179, sizeof box);
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (const Point& p : c.points) {
    const float v[3] = {p.x, p.y, p.z};
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], v[k]);
      hi[k] = std::max(hi[k], v[k]);
    }
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(hi[k], box[2 * k], 0.07) << "axis " << k;
    EXPECT_NEAR(lo[k], box[2 * k + 1], 0.07) << "axis " << k;
  }
  // Oregon Lambert feet: the Autzen survey lies near E 636000-639000 ft, N 849000-854000 ft.
  EXPECT_GT(lo[0], 630000.0f);
  EXPECT_LT(hi[0], 645000.0f);
  EXPECT_GT(lo[1], 845000.0f);
  EXPECT_LT(hi[1], 860000.0f);
}

TEST(Fixtures, EcmlSampleStructuredNpy) {
  ECML_REQUIRE_SHARED(shared);
  const std::filesystem::path folder = shared + "/fixtures/ecml-sample/2_2024-02-15-14-03-43_0/lidar_data";
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(folder)) {
    SCOPED_TRACE(e.path().string());
    const std::string bytes = testing::ReadBytes(e.path().string());
    const std::size_t shape_at = bytes.find("'shape': (");
    ASSERT_NE(shape_at, std::string::npos);
    const std::size_t rows = std::stoul(bytes.substr(shape_at + 10));
    const PointCloud c = ReadPointCloud(e.path().string());
    EXPECT_EQ(c.size() + c.dropped_nonfinite, rows);
    EXPECT_GT(c.size(), 1000u);
    EXPECT_TRUE(c.has_intensity);
    // The first record, decoded by hand at the documented offsets (x 0, y 4, z 8, intensity 16; itemsize 32).
    const std::size_t data = bytes.size() - rows * 32;
    float x, y, z, in;
    std::memcpy(&x, bytes.data() + data, 4);
    std::memcpy(&y, bytes.data() + data + 4, 4);
    std::memcpy(&z, bytes.data() + data + 8, 4);
    std::memcpy(&in, bytes.data() + data + 16, 4);
    if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) {
      EXPECT_EQ(c.points[0].x, x);
      EXPECT_EQ(c.points[0].y, y);
      EXPECT_EQ(c.points[0].z, z);
      EXPECT_EQ(c.points[0].intensity, in);
    }
    ++files;
  }
  EXPECT_EQ(files, 5);
}

}  // namespace
}  // namespace ecml::io
