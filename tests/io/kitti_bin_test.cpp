#include <filesystem>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;
using ::ecml::testing::TestPoint;

std::string BinBytes(const std::vector<TestPoint>& pts) {
  std::string out;
  for (const TestPoint& p : pts)
    for (double v : {p.x, p.y, p.z, p.intensity / 255.0}) testing::Put(&out, static_cast<float>(v));
  return out;
}

TEST(KittiBin, ReadsFloatRecordsAndDropsNonFinite) {
  TempDir dir;
  std::vector<TestPoint> pts = testing::RandomPoints(1000, 1);
  for (TestPoint& p : pts) p.intensity /= 255.0;
  std::string bytes;
  for (const TestPoint& p : pts)
    for (double v : {p.x, p.y, p.z, p.intensity}) testing::Put(&bytes, static_cast<float>(v));
  testing::WriteBytes(dir.file("scan.bin"), bytes);
  const PointCloud cloud = ReadKittiBin(dir.file("scan.bin"));
  testing::ExpectCloud(cloud, pts, /*intensity=*/true);
  EXPECT_GT(cloud.dropped_nonfinite, 0u);
  EXPECT_TRUE(cloud.crs_wkt.empty());
}

TEST(KittiBin, WriteReadRoundTripIsExactAndAtomic) {
  TempDir dir;
  PointCloud cloud;
  cloud.has_intensity = true;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-80.0f, 80.0f);
  for (int i = 0; i < 500; ++i) cloud.points.push_back({u(rng), u(rng), u(rng), u(rng)});
  WriteKittiBin(dir.file("out.bin"), cloud);
  const PointCloud back = ReadPointCloud(dir.file("out.bin"));
  ASSERT_EQ(back.size(), cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_EQ(back.points[i].x, cloud.points[i].x);
    EXPECT_EQ(back.points[i].y, cloud.points[i].y);
    EXPECT_EQ(back.points[i].z, cloud.points[i].z);
    EXPECT_EQ(back.points[i].intensity, cloud.points[i].intensity);
  }
  // Only the target is left in the folder: the temporary file was renamed into place.
  std::size_t files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) files += e.is_regular_file();
  EXPECT_EQ(files, 1u);
}

TEST(KittiBin, WithoutIntensityWritesZero) {
  TempDir dir;
  PointCloud cloud;
  cloud.points.push_back({1, 2, 3, 9});
  WriteKittiBin(dir.file("a.bin"), cloud);
  EXPECT_EQ(ReadKittiBin(dir.file("a.bin")).points[0].intensity, 0.0f);
}

TEST(KittiBin, BadInputsNameTheFileAndTheProblem) {
  TempDir dir;
  const std::string empty = dir.file("empty.bin"), odd = dir.file("odd.bin");
  testing::WriteBytes(empty, "");
  EXPECT_ERROR_WITH(ReadKittiBin(empty), empty, "is empty");
  testing::WriteBytes(odd, BinBytes(testing::RandomPoints(3, 2)) + "xyz");
  EXPECT_ERROR_WITH(ReadKittiBin(odd), odd, "51 bytes is not a multiple of 16");
  EXPECT_ERROR_WITH(ReadKittiBin(dir.file("missing.bin")), "missing.bin", "does not exist");
  EXPECT_ERROR_WITH(ReadKittiBin(dir.path().string()), "is a directory");
  EXPECT_ERROR_WITH(WriteKittiBin(dir.file("no/such/folder/x.bin"), PointCloud{}), "x.bin", "does not exist");
}

}  // namespace
}  // namespace ecml::io
