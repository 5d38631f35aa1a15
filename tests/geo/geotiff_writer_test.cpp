#include "ecml/geo/geotiff_writer.h"

#include <gdal.h>
#include <ogr_srs_api.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "ecml/geo/gdal_handles.h"
#include "testing.h"

namespace ecml::geo {
namespace {

Image RandomImage(int c, int h, int w, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Image image(c, h, w);
  for (float& v : image.data) v = u(rng);
  return image;
}

struct ReadBack {
  int width = 0, height = 0, bands = 0;
  GDALDataType type = GDT_Unknown;
  std::array<double, 6> gt{};
  std::string epsg, compression;
  std::vector<std::vector<double>> planes;
  GDALColorInterp first_interp = GCI_Undefined;
};

ReadBack Read(const std::string& path) {
  EnsureGdalRegistered();
  DatasetPtr ds(GDALOpen(path.c_str(), GA_ReadOnly));
  EXPECT_TRUE(ds);
  ReadBack r;
  if (!ds) return r;
  r.width = GDALGetRasterXSize(ds.get());
  r.height = GDALGetRasterYSize(ds.get());
  r.bands = GDALGetRasterCount(ds.get());
  r.type = GDALGetRasterDataType(GDALGetRasterBand(ds.get(), 1));
  r.first_interp = GDALGetRasterColorInterpretation(GDALGetRasterBand(ds.get(), 1));
  GDALGetGeoTransform(ds.get(), r.gt.data());
  if (OGRSpatialReferenceH srs = GDALGetSpatialRef(ds.get()); srs && OSRGetAuthorityCode(srs, nullptr))
    r.epsg = OSRGetAuthorityCode(srs, nullptr);
  if (const char* c = GDALGetMetadataItem(ds.get(), "COMPRESSION", "IMAGE_STRUCTURE")) r.compression = c;
  for (int b = 1; b <= r.bands; ++b) {
    std::vector<double> plane(static_cast<std::size_t>(r.width) * static_cast<std::size_t>(r.height));
    EXPECT_EQ(GDALRasterIO(GDALGetRasterBand(ds.get(), b), GF_Read, 0, 0, r.width, r.height,
                           plane.data(), r.width, r.height, GDT_Float64, 0, 0),
              CE_None);
    r.planes.push_back(std::move(plane));
  }
  return r;
}

TEST(GeoTiffWriter, Float32KeepsValuesTransformAndCrs) {
  testing::TempDir dir;
  std::mt19937 rng(42);
  Image image = RandomImage(2, 17, 23, rng);
  image.at(1, 3, 4) = -1234.5f;
  const GeoTransform gt = GeoTransform::NorthUp(493961.78, 4878793.64, 0.5);
  const std::string path = dir.file("dsm.tif");
  WriteGeoTiff(path, image, gt, "EPSG:26910", GeoTiffType::kFloat32);

  const ReadBack r = Read(path);
  EXPECT_EQ(r.width, 23);
  EXPECT_EQ(r.height, 17);
  ASSERT_EQ(r.bands, 2);
  EXPECT_EQ(r.type, GDT_Float32);
  EXPECT_EQ(r.epsg, "26910");
  EXPECT_EQ(r.compression, "DEFLATE");
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(r.gt[static_cast<std::size_t>(i)], gt.gt[static_cast<std::size_t>(i)]);
  for (int c = 0; c < 2; ++c)
    for (int y = 0; y < 17; ++y)
      for (int x = 0; x < 23; ++x)
        EXPECT_EQ(static_cast<float>(r.planes[static_cast<std::size_t>(c)][static_cast<std::size_t>(y * 23 + x)]),
                  image.at(c, y, x));
  // Atomic write: nothing but the final file is left in the folder.
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) names.push_back(e.path().filename().string());
  EXPECT_EQ(names, std::vector<std::string>{"dsm.tif"});
}

TEST(GeoTiffWriter, ByteAndUInt16ScaleUnitRange) {
  testing::TempDir dir;
  std::mt19937 rng(42);
  Image image = RandomImage(3, 9, 11, rng);
  image.at(0, 0, 0) = -0.5f;  // clamped to 0
  image.at(0, 0, 1) = 7.0f;   // clamped to max
  for (const auto& [type, max, gdal_type] :
       {std::tuple{GeoTiffType::kByte, 255.0, GDT_Byte}, std::tuple{GeoTiffType::kUInt16, 65535.0, GDT_UInt16}}) {
    const std::string path = dir.file("rgb.tif");
    WriteGeoTiff(path, image, GeoTransform::NorthUp(10, 20, 1.83), "", type);
    const ReadBack r = Read(path);
    ASSERT_EQ(r.bands, 3);
    EXPECT_EQ(r.type, gdal_type);
    EXPECT_TRUE(r.epsg.empty());
    if (type == GeoTiffType::kByte) {
      EXPECT_EQ(r.first_interp, GCI_RedBand);
    }
    for (int c = 0; c < 3; ++c)
      for (int y = 0; y < 9; ++y)
        for (int x = 0; x < 11; ++x) {
          const double expected = std::round(std::clamp(static_cast<double>(image.at(c, y, x)), 0.0, 1.0) * max);
          EXPECT_NEAR(r.planes[static_cast<std::size_t>(c)][static_cast<std::size_t>(y * 11 + x)], expected, 1.0)
              << c << " " << y << " " << x;
        }
  }
}

TEST(GeoTiffWriter, RawUInt16KeepsCounts) {
  testing::TempDir dir;
  Image counts(1, 1, 6);
  counts.data = {0.0f, 7.0f, 12.6f, 70000.0f, -3.0f, std::nanf("")};
  const std::string path = dir.file("density.tif");
  WriteGeoTiff(path, counts, GeoTransform::NorthUp(10, 20, 1.83), "EPSG:32610", GeoTiffType::kUInt16Raw);
  const ReadBack r = Read(path);
  EXPECT_EQ(r.type, GDT_UInt16);
  EXPECT_EQ(r.planes[0], (std::vector<double>{0, 7, 13, 65535, 0, 0}));
}

TEST(GeoTiffWriter, FourByteBandsAreRgba) {
  ecml::testing::TempDir dir;
  const std::string path = dir.file("rgba.tif");
  WriteGeoTiff(path, Image(4, 6, 7, 1.0f), GeoTransform::NorthUp(0, 0, 1), "EPSG:32633", GeoTiffType::kByte);
  EnsureGdalRegistered();
  DatasetPtr ds(GDALOpen(path.c_str(), GA_ReadOnly));
  ASSERT_TRUE(ds);
  const GDALColorInterp expected[] = {GCI_RedBand, GCI_GreenBand, GCI_BlueBand, GCI_AlphaBand};
  for (int b = 0; b < 4; ++b)
    EXPECT_EQ(GDALGetRasterColorInterpretation(GDALGetRasterBand(ds.get(), b + 1)), expected[b]) << b;
}

TEST(GeoTiffWriter, OverwritesAnExistingFile) {
  testing::TempDir dir;
  const std::string path = dir.file("map.tif");
  WriteGeoTiff(path, Image(1, 4, 4, 1.0f), GeoTransform::NorthUp(0, 0, 1), "EPSG:32633");
  WriteGeoTiff(path, Image(1, 5, 6, 2.0f), GeoTransform::NorthUp(0, 0, 1), "EPSG:32633");
  const ReadBack r = Read(path);
  EXPECT_EQ(r.width, 6);
  EXPECT_EQ(r.height, 5);
  EXPECT_EQ(r.planes[0][0], 2.0);
}

TEST(GeoTiffWriter, ErrorsNameTheFile) {
  testing::TempDir dir;
  const std::string missing_dir = dir.file("no/such/dir/map.tif");
  try {
    WriteGeoTiff(missing_dir, Image(1, 4, 4), GeoTransform::NorthUp(0, 0, 1), "EPSG:32633");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  try {
    WriteGeoTiff(dir.file("bad.tif"), Image(1, 4, 4), GeoTransform::NorthUp(0, 0, 1), "not a crs");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("coordinate reference system not understood"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("bad.tif")));
  try {
    WriteGeoTiff(dir.file("empty.tif"), Image(), GeoTransform::NorthUp(0, 0, 1), "");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("empty image"), std::string::npos) << e.what();
  }
  // Only the failed writes happened here: no temporary files left behind.
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace ecml::geo
