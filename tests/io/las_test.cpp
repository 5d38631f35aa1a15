#include <cmath>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;
using ::ecml::testing::TestPoint;

constexpr int kBaseRecord[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};

/// A variable-length record (54-byte header) or, with `extended`, an EVLR (60-byte header).
std::string Vlr(const std::string& user, std::uint16_t record, const std::string& payload, bool extended = false) {
  std::string out;
  testing::Put<std::uint16_t>(&out, 0);
  std::string id = user;
  id.resize(16, '\0');
  out += id;
  testing::Put<std::uint16_t>(&out, record);
  if (extended) testing::Put<std::uint64_t>(&out, payload.size());
  else testing::Put<std::uint16_t>(&out, static_cast<std::uint16_t>(payload.size()));
  out += std::string(32, '\0');  // description
  return out + payload;
}

std::string GeoKeys(std::uint16_t projected, std::uint16_t geographic) {
  std::string p;
  std::vector<std::uint16_t> keys = {1024, 0, 1, 1};
  if (projected) keys.insert(keys.end(), {3072, 0, 1, projected});
  if (geographic) keys.insert(keys.end(), {2048, 0, 1, geographic});
  keys.insert(keys.end(), {3076, 0, 1, 9002});  // linear units: foot
  for (std::uint16_t v : {std::uint16_t{1}, std::uint16_t{1}, std::uint16_t{0},
                          static_cast<std::uint16_t>(keys.size() / 4)})
    testing::Put(&p, v);
  for (std::uint16_t v : keys) testing::Put(&p, v);
  return p;
}

struct LasSpec {
  int minor = 2;
  int format = 0;
  int extra_bytes = 0;
  double scale[3] = {0.01, 0.01, 0.001};
  double offset[3] = {100.0, -200.0, 5.0};
  std::string vlrs;   ///< concatenated VLRs
  std::string evlrs;  ///< concatenated EVLRs (LAS 1.4)
  int evlr_count = 0;
  std::uint16_t global_encoding = 0;
};

/// A LAS file of `pts` (quantized with the spec's scale and offset); `expected` gets what a
/// reader must return.
std::string LasFile(const LasSpec& s, const std::vector<TestPoint>& pts, std::vector<TestPoint>* expected) {
  const std::size_t header = s.minor >= 4 ? 375 : s.minor == 3 ? 235 : 227;
  const std::size_t record = static_cast<std::size_t>(kBaseRecord[s.format] + s.extra_bytes);
  std::string h(header, '\0');
  std::memcpy(h.data(), "LASF", 4);
  h[24] = 1;
  h[25] = static_cast<char>(s.minor);
  std::memcpy(h.data() + 26, "ecml test", 9);
  testing::Poke<std::uint16_t>(&h, 6, s.global_encoding);
  testing::Poke<std::uint16_t>(&h, 94, static_cast<std::uint16_t>(header));
  testing::Poke<std::uint32_t>(&h, 96, static_cast<std::uint32_t>(header + s.vlrs.size()));
  std::uint32_t vlr_count = 0;
  for (std::size_t pos = 0; pos < s.vlrs.size(); ++vlr_count) {
    std::uint16_t len;
    std::memcpy(&len, s.vlrs.data() + pos + 20, 2);
    pos += 54 + len;
  }
  testing::Poke<std::uint32_t>(&h, 100, vlr_count);
  h[104] = static_cast<char>(s.format);
  testing::Poke<std::uint16_t>(&h, 105, static_cast<std::uint16_t>(record));
  // LAS 1.4 point formats 6-10 leave the legacy count at 0.
  testing::Poke<std::uint32_t>(&h, 107, s.minor >= 4 && s.format >= 6 ? 0u : static_cast<std::uint32_t>(pts.size()));
  for (int k = 0; k < 3; ++k) {
    testing::Poke<double>(&h, 131 + 8 * static_cast<std::size_t>(k), s.scale[k]);
    testing::Poke<double>(&h, 155 + 8 * static_cast<std::size_t>(k), s.offset[k]);
  }
  std::string points;
  expected->clear();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    std::string rec(record, '\0');
    const double v[3] = {pts[i].x, pts[i].y, pts[i].z};
    double q[3];
    for (int k = 0; k < 3; ++k) {
      const auto X = static_cast<std::int32_t>(std::lround((v[k] - s.offset[k]) / s.scale[k]));
      testing::Poke(&rec, 4 * static_cast<std::size_t>(k), X);
      q[k] = X * s.scale[k] + s.offset[k];
    }
    const auto intensity = static_cast<std::uint16_t>(pts[i].intensity * 200);
    testing::Poke(&rec, 12, intensity);
    for (std::size_t b = 14; b < record; ++b) rec[b] = static_cast<char>(i * 31 + b);  // other attributes: noise
    points += rec;
    expected->push_back({q[0], q[1], q[2], static_cast<double>(intensity)});
  }
  if (s.minor >= 4) {
    testing::Poke<std::uint64_t>(&h, 235, header + s.vlrs.size() + points.size());
    testing::Poke<std::uint32_t>(&h, 243, static_cast<std::uint32_t>(s.evlr_count));
    testing::Poke<std::uint64_t>(&h, 247, pts.size());
  }
  return h + s.vlrs + points + s.evlrs;
}

TEST(Las, ReadsLas12Formats0To5) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(500, 31, false);
  std::vector<TestPoint> expected;
  for (int format : {0, 1, 2, 3, 4, 5}) {
    SCOPED_TRACE("format " + std::to_string(format));
    LasSpec s;
    s.format = format;
    s.vlrs = Vlr("LASF_Projection", 34735, GeoKeys(2994, 4269));
    testing::WriteBytes(dir.file("a.las"), LasFile(s, pts, &expected));
    const PointCloud c = ReadLas(dir.file("a.las"));
    testing::ExpectCloud(c, expected, /*intensity=*/true);
    EXPECT_EQ(c.crs_wkt, "EPSG:2994");
  }
}

TEST(Las, ReadsLas14Formats6To10WithExtraBytesAnd64BitCounts) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(300, 32, false);
  std::vector<TestPoint> expected;
  const std::string wkt = "PROJCS[\"NAD83 / UTM zone 10N\",GEOGCS[\"NAD83\"],AUTHORITY[\"EPSG\",\"26910\"]]";
  for (int format : {6, 7, 8, 9, 10}) {
    SCOPED_TRACE("format " + std::to_string(format));
    LasSpec s;
    s.minor = 4;
    s.format = format;
    s.extra_bytes = 7;
    s.vlrs = Vlr("LASF_Projection", 2112, wkt + std::string(3, '\0'));
    testing::WriteBytes(dir.file("b.las"), LasFile(s, pts, &expected));
    const PointCloud c = ReadPointCloud(dir.file("b.las"));
    testing::ExpectCloud(c, expected, /*intensity=*/true);
    EXPECT_EQ(c.crs_wkt, wkt);
  }
}

TEST(Las, WktInExtendedVlrAndGeographicKeyAndLas13) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(40, 33, false);
  std::vector<TestPoint> expected;
  LasSpec s;
  s.minor = 4;
  s.format = 1;  // legacy format in a 1.4 file: both counts set
  s.evlrs = Vlr("LASF_Projection", 2112, "GEOGCS[\"WGS 84\"]", /*extended=*/true);
  s.evlr_count = 1;
  testing::WriteBytes(dir.file("e.las"), LasFile(s, pts, &expected));
  PointCloud c = ReadLas(dir.file("e.las"));
  testing::ExpectCloud(c, expected, true);
  EXPECT_EQ(c.crs_wkt, "GEOGCS[\"WGS 84\"]");

  LasSpec g;
  g.minor = 3;
  g.vlrs = Vlr("other", 1, "abc") + Vlr("LASF_Projection", 34735, GeoKeys(0, 4326));
  testing::WriteBytes(dir.file("g.las"), LasFile(g, pts, &expected));
  c = ReadLas(dir.file("g.las"));
  testing::ExpectCloud(c, expected, true);
  EXPECT_EQ(c.crs_wkt, "EPSG:4326");

  LasSpec none;
  testing::WriteBytes(dir.file("n.las"), LasFile(none, pts, &expected));
  EXPECT_TRUE(ReadLas(dir.file("n.las")).crs_wkt.empty());
}

TEST(Las, CrsPrefersGeoKeysBeforeLas14AndWktWhenFlagged) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(5, 35, false);
  std::vector<TestPoint> expected;
  const std::string both = Vlr("LASF_Projection", 2112, "PROJCS[\"informal\"]") +
                           Vlr("LASF_Projection", 34735, GeoKeys(2994, 0));
  LasSpec s12;
  s12.vlrs = both;
  testing::WriteBytes(dir.file("a.las"), LasFile(s12, pts, &expected));
  EXPECT_EQ(ReadLas(dir.file("a.las")).crs_wkt, "EPSG:2994");
  LasSpec s14 = s12;
  s14.minor = 4;
  s14.format = 1;
  s14.global_encoding = 0x10;  // WKT bit
  testing::WriteBytes(dir.file("b.las"), LasFile(s14, pts, &expected));
  EXPECT_EQ(ReadLas(dir.file("b.las")).crs_wkt, "PROJCS[\"informal\"]");
}

TEST(Las, LargeScaleProducesNonFiniteFloatsThatAreDropped) {
  TempDir dir;
  std::vector<TestPoint> pts = {{1, 1, 1, 0}, {2, 2, 2, 0}};
  std::vector<TestPoint> expected;
  LasSpec s;
  s.scale[0] = 1e300;
  s.offset[0] = 0;
  std::string file = LasFile(s, pts, &expected);
  testing::Poke<std::int32_t>(&file, 227, 7);  // first point X = 7 -> 7e300: beyond float range
  testing::WriteBytes(dir.file("s.las"), file);
  const PointCloud c = ReadLas(dir.file("s.las"));
  EXPECT_EQ(c.size(), 1u);
  EXPECT_EQ(c.dropped_nonfinite, 1u);
}

TEST(Las, BadInputsNameTheFileAndTheProblem) {
  TempDir dir;
  const std::string p = dir.file("bad.las");
  auto expect = [&](const std::string& bytes, const std::string& problem) {
    testing::WriteBytes(p, bytes);
    EXPECT_ERROR_WITH(ReadLas(p), p, problem);
  };
  const std::vector<TestPoint> pts = testing::RandomPoints(20, 34, false);
  std::vector<TestPoint> expected;
  LasSpec s;
  s.format = 3;
  const std::string good = LasFile(s, pts, &expected);
  expect("", "is empty");
  expect("LASX" + good.substr(4), "wrong magic");
  expect(good.substr(0, 100), "truncated LAS header");
  expect(good.substr(0, good.size() - 1), "promises 20 points (680 bytes) but the file holds 679");
  std::string f = good;
  f[104] = static_cast<char>(0x83);
  expect(f, "LAZ-compressed; convert it with laszip or pdal first");
  f = good;
  f[104] = 11;
  expect(f, "point format 11 is not supported");
  f = good;
  testing::Poke<std::uint16_t>(&f, 105, 30);
  expect(f, "record length 30 is shorter than format 3's 34 bytes");
  f = good;
  testing::Poke<std::uint32_t>(&f, 96, 1u << 30);
  expect(f, "offset to point data 1073741824 lies outside the file");
  f = good;
  testing::Poke<std::uint16_t>(&f, 94, 60000);
  expect(f, "header size 60000 is invalid");
  f = good;
  f[24] = 2;
  expect(f, "LAS version 2.2 is not supported");
  f = good;
  testing::Poke<double>(&f, 139, 0.0);
  expect(f, "invalid scale");
  LasSpec v;
  v.vlrs = Vlr("other", 1, "");
  f = LasFile(v, pts, &expected);
  testing::Poke<std::uint16_t>(&f, 227 + 20, 60000);
  expect(f, "VLR 0 (60000 bytes) runs past the end of the file");
  f = LasFile(v, {}, &expected);
  testing::Poke<std::uint32_t>(&f, 100, 100000);
  expect(f, "promises 100000 VLRs but VLR 1 is truncated");
  LasSpec k;
  k.vlrs = Vlr("LASF_Projection", 34735, GeoKeys(2994, 0).substr(0, 12));
  expect(LasFile(k, pts, &expected), "GeoKeyDirectory promises 3 keys");
  LasSpec z;
  z.vlrs = Vlr("laszip encoded", 22204, std::string(34, '\0'));
  expect(LasFile(z, pts, &expected), "LAZ-compressed");
  LasSpec big;
  big.minor = 4;
  big.format = 6;
  f = LasFile(big, pts, &expected);
  testing::Poke<std::uint64_t>(&f, 247, std::uint64_t{1} << 40);
  expect(f, "absurd point count 1099511627776");
  f = LasFile(big, pts, &expected);
  testing::Poke<std::uint32_t>(&f, 243, 1);
  testing::Poke<std::uint64_t>(&f, 235, std::uint64_t{1} << 50);
  expect(f, "extended VLRs start at");
  f = LasFile(big, pts, &expected);
  testing::Poke<std::uint32_t>(&f, 243, 1);
  expect(f, "EVLR 0 is truncated");
}

}  // namespace
}  // namespace ecml::io
