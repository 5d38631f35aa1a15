#include <liblzf/lzf.h>

#include <cstdio>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;
using ::ecml::testing::TestPoint;

struct FieldSpec {
  std::string name;
  int size;
  char type;  // F, I, U
  int count;
};

double FieldValue(const FieldSpec& f, const TestPoint& p, std::size_t i, int j) {
  if (f.name == "x") return p.x;
  if (f.name == "y") return p.y;
  if (f.name == "z") return p.z;
  if (f.name == "intensity" || f.name == "reflectance" || f.name == "i") return p.intensity;
  return static_cast<double>((i * 7 + static_cast<std::size_t>(j) * 3) % 100);
}

char Kind(const FieldSpec& f) { return f.type == 'F' ? 'f' : f.type == 'I' ? 'i' : 'u'; }

std::string Header(const std::vector<FieldSpec>& fields, std::size_t width, std::size_t height, const std::string& mode,
                   bool points_line = true) {
  std::string names, sizes, types, counts;
  for (const FieldSpec& f : fields) {
    names += " " + f.name;
    sizes += " " + std::to_string(f.size);
    types += std::string(" ") + f.type;
    counts += " " + std::to_string(f.count);
  }
  std::string h = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS" + names + "\nSIZE" + sizes +
                  "\nTYPE" + types + "\nCOUNT" + counts + "\nWIDTH " + std::to_string(width) + "\nHEIGHT " +
                  std::to_string(height) + "\nVIEWPOINT 0 0 0 1 0 0 0\n";
  if (points_line) h += "POINTS " + std::to_string(width * height) + "\n";
  return h + "DATA " + mode + "\n";
}

/// A PCD file of `pts` in `mode` ("ascii", "binary", "binary_compressed").
std::string PcdFile(const std::vector<FieldSpec>& fields, const std::vector<TestPoint>& pts, const std::string& mode) {
  std::string out = Header(fields, pts.size(), 1, mode);
  if (mode == "ascii") {
    char buf[64];
    for (std::size_t i = 0; i < pts.size(); ++i) {
      std::string line;
      for (const FieldSpec& f : fields)
        for (int j = 0; j < f.count; ++j) {
          const double v = FieldValue(f, pts[i], i, j);
          if (f.type == 'F' && f.size == 4) std::snprintf(buf, sizeof buf, "%.9g", static_cast<double>(static_cast<float>(v)));
          else if (f.type == 'F') std::snprintf(buf, sizeof buf, "%.17g", v);
          else std::snprintf(buf, sizeof buf, "%lld", static_cast<long long>(std::round(v)));
          line += (line.empty() ? "" : " ") + std::string(buf);
        }
      out += line + "\n";
    }
    return out;
  }
  std::string raw;
  if (mode == "binary") {
    for (std::size_t i = 0; i < pts.size(); ++i)
      for (const FieldSpec& f : fields)
        for (int j = 0; j < f.count; ++j) testing::PutTyped(&raw, Kind(f), f.size, FieldValue(f, pts[i], i, j));
    return out + raw;
  }
  for (const FieldSpec& f : fields)  // column-major: one field after another
    for (std::size_t i = 0; i < pts.size(); ++i)
      for (int j = 0; j < f.count; ++j) testing::PutTyped(&raw, Kind(f), f.size, FieldValue(f, pts[i], i, j));
  std::string packed(raw.size() * 2 + 64, '\0');
  const unsigned int n = lzf_compress(raw.data(), static_cast<unsigned>(raw.size()), packed.data(),
                                      static_cast<unsigned>(packed.size()));
  EXPECT_GT(n, 0u);
  testing::Put(&out, static_cast<std::uint32_t>(n));
  testing::Put(&out, static_cast<std::uint32_t>(raw.size()));
  return out + packed.substr(0, n);
}

const std::vector<FieldSpec> kXyzi = {{"x", 4, 'F', 1}, {"y", 4, 'F', 1}, {"z", 4, 'F', 1}, {"intensity", 4, 'F', 1}};
/// A PCL-like mixed record: padding, a histogram before x, a double z, an integer intensity.
const std::vector<FieldSpec> kMixed = {{"_", 1, 'U', 3},        {"histogram", 4, 'F', 5}, {"x", 4, 'F', 1},
                                       {"y", 4, 'F', 1},        {"z", 8, 'F', 1},         {"rgb", 4, 'U', 1},
                                       {"intensity", 2, 'U', 1}, {"t", 8, 'I', 1}};

TEST(Pcd, ReadsAllThreeDataModes) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(700, 11);
  for (const char* mode : {"ascii", "binary", "binary_compressed"})
    for (const auto* fields : {&kXyzi, &kMixed}) {
      SCOPED_TRACE(std::string(mode) + (fields == &kXyzi ? " xyzi" : " mixed"));
      const std::string path = dir.file(std::string(mode) + ".pcd");
      testing::WriteBytes(path, PcdFile(*fields, pts, mode));
      testing::ExpectCloud(ReadPcd(path), pts, /*intensity=*/true);
    }
}

TEST(Pcd, IntensityIsOptionalAndAcceptsOtherNames) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(50, 12, false);
  const std::string path = dir.file("c.pcd");
  testing::WriteBytes(path, PcdFile({{"x", 4, 'F', 1}, {"y", 4, 'F', 1}, {"z", 4, 'F', 1}}, pts, "binary"));
  testing::ExpectCloud(ReadPcd(path), pts, /*intensity=*/false);
  for (const char* name : {"reflectance", "i"}) {
    testing::WriteBytes(path, PcdFile({{"x", 4, 'F', 1}, {"y", 4, 'F', 1}, {"z", 4, 'F', 1}, {name, 1, 'U', 1}}, pts,
                                      "binary_compressed"));
    testing::ExpectCloud(ReadPcd(path), pts, /*intensity=*/true);
  }
}

TEST(Pcd, OrganizedCloudWithoutPointsLineAndCrLf) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(12, 13, false);
  std::string text = Header(kXyzi, 4, 3, "ascii", /*points_line=*/false);
  for (const TestPoint& p : pts) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %g\r\n", static_cast<double>(static_cast<float>(p.x)),
                  static_cast<double>(static_cast<float>(p.y)), static_cast<double>(static_cast<float>(p.z)), p.intensity);
    text += buf;
  }
  testing::WriteBytes(dir.file("o.pcd"), text);
  testing::ExpectCloud(ReadPointCloud(dir.file("o.pcd")), pts, true);
}

TEST(Pcd, AsciiNanTokensAreDropped) {
  TempDir dir;
  testing::WriteBytes(dir.file("n.pcd"), Header(kXyzi, 3, 1, "ascii") + "1 2 3 4\nnan nan nan 0\n5 6 inf 1\n");
  const PointCloud c = ReadPcd(dir.file("n.pcd"));
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c.dropped_nonfinite, 2u);
  EXPECT_EQ(c.points[0].intensity, 4.0f);
}

TEST(Pcd, BadInputsNameTheFileAndTheProblem) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(100, 14);
  const std::string p = dir.file("bad.pcd");
  auto expect = [&](const std::string& bytes, const std::string& problem) {
    testing::WriteBytes(p, bytes);
    EXPECT_ERROR_WITH(ReadPcd(p), p, problem);
  };
  expect("", "is empty");
  expect("hello world\n", "wrong magic");
  const std::string binary = PcdFile(kXyzi, pts, "binary");
  expect(binary.substr(0, binary.size() - 5), "promises 100 points (1600 bytes) but the file holds 1595");
  const std::string ascii = PcdFile(kXyzi, pts, "ascii");
  expect(ascii.substr(0, ascii.rfind("\n", ascii.size() - 2) + 1), "promises 100 points but the file holds 99");
  expect(ascii + "1 2 3 4\n", "more than the 100 points");
  expect(Header(kXyzi, 1, 1, "ascii") + "1.0 2.0 3.0\n", "has 3 values, expected 4");
  expect(Header(kXyzi, 50, 1, "ascii") + "1 2 3 4\n", "promises 50 points but the 8 bytes of ascii data cannot hold them");
  expect(Header(kXyzi, 1, 1, "ascii") + "1 2 three 4\n", "not a number");
  const std::string compressed = PcdFile(kXyzi, pts, "binary_compressed");
  expect(compressed.substr(0, compressed.size() - 10), "truncated");
  std::string corrupt = compressed;
  const std::size_t data = corrupt.find("DATA binary_compressed\n") + 23 + 8;
  for (std::size_t k = data; k < corrupt.size(); k += 3) corrupt[k] = static_cast<char>(0xE0);
  expect(corrupt, "corrupt");
  std::string lying = compressed;
  testing::Poke<std::uint32_t>(&lying, data - 4, 999);
  expect(lying, "unpacks to 999 bytes");
  expect(Header({{"x", 4, 'F', 1}, {"y", 4, 'F', 1}, {"q", 4, 'F', 1}}, 1, 1, "ascii") + "1 2 3\n", "x, y, z");
  expect(Header({{"x", 3, 'F', 1}, {"y", 4, 'F', 1}, {"z", 4, 'F', 1}}, 1, 1, "binary"), "SIZE 3");
  expect(Header({{"x", 4, 'Q', 1}, {"y", 4, 'F', 1}, {"z", 4, 'F', 1}}, 1, 1, "binary"), "TYPE 'Q'");
  expect(Header(kXyzi, 3000000000, 1, "binary"), "absurd");
  expect(Header(kXyzi, 65536, 65536, "binary"), "absurd");
  expect("VERSION 0.7\nFIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 1\nDATA ascii\n", "3 FIELDS but 2 SIZE");
  expect("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nPOINTS 3\nDATA ascii\n", "POINTS 3 differs");
  expect("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\n", "no DATA line");
  expect("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 1\nDATA lzma\n", "DATA mode 'lzma'");
  expect("VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH -1\nDATA binary\n", "WIDTH value '-1'");
}

}  // namespace
}  // namespace ecml::io
