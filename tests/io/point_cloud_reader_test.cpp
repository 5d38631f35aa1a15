#include "ecml/io/point_cloud_reader.h"

#include "cloud_files.h"
#include "ecml/core/error.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;

std::string MinimalPcd() { return "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2 3\n"; }

std::string MinimalNpy() { return testing::NpyFile(1, "{'descr': '<f4', 'fortran_order': False, 'shape': (1, 3), }", std::string(12, '\0')); }

std::string MinimalLas(std::uint8_t format_byte) {
  std::string h(227, '\0');
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[25] = 2;
  testing::Poke<std::uint16_t>(&h, 94, 227);
  testing::Poke<std::uint32_t>(&h, 96, 227);
  h[104] = static_cast<char>(format_byte);
  testing::Poke<std::uint16_t>(&h, 105, 20);
  testing::Poke<std::uint32_t>(&h, 107, 1);
  for (int k = 0; k < 3; ++k) testing::Poke<double>(&h, 131 + 8 * k, 0.01);
  return h + std::string(20, '\0');
}

TEST(DetectCloudFormat, MagicWinsOverExtension) {
  TempDir dir;
  testing::WriteBytes(dir.file("really_pcd.bin"), MinimalPcd());
  testing::WriteBytes(dir.file("really_npy.las"), MinimalNpy());
  testing::WriteBytes(dir.file("really_las.pcd"), MinimalLas(0));
  testing::WriteBytes(dir.file("scan.bin"), std::string(32, '\0'));
  EXPECT_EQ(DetectCloudFormat(dir.file("really_pcd.bin")), CloudFormat::kPcd);
  EXPECT_EQ(DetectCloudFormat(dir.file("really_npy.las")), CloudFormat::kNpy);
  EXPECT_EQ(DetectCloudFormat(dir.file("really_las.pcd")), CloudFormat::kLas);
  EXPECT_EQ(DetectCloudFormat(dir.file("scan.bin")), CloudFormat::kKittiBin);
  EXPECT_EQ(ReadPointCloud(dir.file("really_pcd.bin")).size(), 1u);
  EXPECT_EQ(ReadPointCloud(dir.file("really_npy.las")).size(), 1u);
  EXPECT_EQ(ReadPointCloud(dir.file("really_las.pcd")).size(), 1u);
  EXPECT_EQ(ReadPointCloud(dir.file("scan.bin")).size(), 2u);
}

TEST(DetectCloudFormat, ExtensionDecidesWithoutMagicAndTheReaderRejectsIt) {
  TempDir dir;
  for (const char* name : {"x.pcd", "x.npy", "x.las"}) testing::WriteBytes(dir.file(name), "garbage, no magic\n");
  EXPECT_EQ(DetectCloudFormat(dir.file("x.pcd")), CloudFormat::kPcd);
  EXPECT_EQ(DetectCloudFormat(dir.file("x.npy")), CloudFormat::kNpy);
  EXPECT_EQ(DetectCloudFormat(dir.file("x.las")), CloudFormat::kLas);
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("x.pcd")), "x.pcd", "wrong magic");
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("x.npy")), "x.npy", "wrong magic");
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("x.las")), "x.las", "wrong magic");
}

TEST(DetectCloudFormat, LazUnknownEmptyAndMissingFilesFailClearly) {
  TempDir dir;
  testing::WriteBytes(dir.file("a.laz"), MinimalLas(0x83));
  testing::WriteBytes(dir.file("b.las"), MinimalLas(0x83));
  testing::WriteBytes(dir.file("c.laz"), "not even LAS");
  testing::WriteBytes(dir.file("d.xyz"), "1 2 3\n");
  testing::WriteBytes(dir.file("e.pcd"), "");
  for (const char* name : {"a.laz", "b.las", "c.laz"})
    EXPECT_ERROR_WITH(ReadPointCloud(dir.file(name)), name, "LAZ-compressed", "laszip or pdal");
  EXPECT_ERROR_WITH(ReadLas(dir.file("b.las")), "b.las", "LAZ-compressed");
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("d.xyz")), "d.xyz", "unknown point-cloud format");
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("e.pcd")), "e.pcd", "is empty");
  EXPECT_ERROR_WITH(ReadPointCloud(dir.file("f.bin")), "f.bin", "does not exist");
}

TEST(ReadLimits, EveryFormatRefusesMorePointsThanTheLimitNamingFileAndLimit) {
  TempDir dir;
  PointCloud one;
  one.points.push_back(Point{1, 2, 3, 0.5f});
  WriteKittiBin(dir.file("one.bin"), one);
  testing::WriteBytes(dir.file("one.pcd"), MinimalPcd());
  testing::WriteBytes(dir.file("one.npy"), MinimalNpy());
  testing::WriteBytes(dir.file("one.las"), MinimalLas(0));
  ReadLimits none;
  none.max_points = 0;
  for (const char* name : {"one.bin", "one.pcd", "one.npy", "one.las"}) {
    const std::string path = dir.file(name);
    EXPECT_EQ(ReadPointCloud(path).points.size(), 1u) << name;  // the default limit: 2^31
    try {
      ReadPointCloud(path, none);
      ADD_FAILURE() << name << " read past a limit of 0 points";
    } catch (const Error& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_NE(what.find("limit of 0 points"), std::string::npos) << what;
    }
  }
}

}  // namespace
}  // namespace ecml::io
