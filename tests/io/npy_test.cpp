#include <algorithm>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;
using ::ecml::testing::TestPoint;

std::string Dict(const std::string& descr, bool fortran, const std::string& shape) {
  return "{'descr': " + descr + ", 'fortran_order': " + (fortran ? "True" : "False") + ", 'shape': " + shape + ", }";
}

/// A plain N x cols array (float32 or float64), C or Fortran order.
std::string PlainData(const std::vector<TestPoint>& pts, int cols, int size, bool fortran) {
  auto value = [&](std::size_t r, int c) {
    const TestPoint& p = pts[r];
    return c == 0 ? p.x : c == 1 ? p.y : c == 2 ? p.z : c == 3 ? p.intensity : 42.0;
  };
  std::string out;
  if (fortran) {
    for (int c = 0; c < cols; ++c)
      for (std::size_t r = 0; r < pts.size(); ++r) testing::PutTyped(&out, 'f', size, value(r, c));
  } else {
    for (std::size_t r = 0; r < pts.size(); ++r)
      for (int c = 0; c < cols; ++c) testing::PutTyped(&out, 'f', size, value(r, c));
  }
  return out;
}

TEST(Npy, PlainArraysEveryShapeTypeOrderAndVersion) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(300, 21);
  for (int major : {1, 2, 3})
    for (int cols : {3, 4, 5})
      for (int size : {4, 8})
        for (bool fortran : {false, true}) {
          SCOPED_TRACE("v" + std::to_string(major) + " cols " + std::to_string(cols) + " f" + std::to_string(size) +
                       (fortran ? " F" : " C"));
          const std::string path = dir.file("p.npy");
          const std::string shape = "(" + std::to_string(pts.size()) + ", " + std::to_string(cols) + ")";
          testing::WriteBytes(path, testing::NpyFile(major, Dict(size == 4 ? "'<f4'" : "'<f8'", fortran, shape),
                                                     PlainData(pts, cols, size, fortran)));
          testing::ExpectCloud(ReadNpy(path), pts, /*intensity=*/cols >= 4);
        }
}

/// The ECML authors' layout: x, y, z f4 at 0, 4, 8, padding, intensity f4 at 16, ring u2 at 20, itemsize 32.
std::string EcmlRecords(const std::vector<TestPoint>& pts) {
  std::string out;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    for (double v : {pts[i].x, pts[i].y, pts[i].z}) testing::Put(&out, static_cast<float>(v));
    out += std::string(4, '\x7f');
    testing::Put(&out, static_cast<float>(pts[i].intensity));
    testing::Put(&out, static_cast<std::uint16_t>(i % 64));
    out += std::string(10, '\x55');
  }
  return out;
}

TEST(Npy, StructuredListWithPaddingEntries) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(400, 22);
  const std::string descr =
      "[('x', '<f4'), ('y', '<f4'), ('z', '<f4'), ('', '|V4'), ('intensity', '<f4'), ('ring', '<u2'), ('', '|V10')]";
  for (int major : {1, 2}) {
    const std::string path = dir.file("s.npy");
    testing::WriteBytes(path, testing::NpyFile(major, Dict(descr, false, "(400,)"), EcmlRecords(pts)));
    testing::ExpectCloud(ReadNpy(path), pts, /*intensity=*/true);
  }
}

TEST(Npy, StructuredDictFormWithOffsetsOutOfOrderAndBigEndian) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(200, 23);
  // z is a big-endian double at 16, x/y little-endian floats at 4/0, intensity a u1 at 25.
  std::string data;
  for (const TestPoint& p : pts) {
    std::string rec(32, '\0');
    testing::Poke(&rec, 0, static_cast<float>(p.y));
    testing::Poke(&rec, 4, static_cast<float>(p.x));
    double z = p.z;
    char zb[8];
    std::memcpy(zb, &z, 8);
    std::reverse(zb, zb + 8);
    std::memcpy(rec.data() + 16, zb, 8);
    rec[25] = static_cast<char>(static_cast<std::uint8_t>(p.intensity));
    data += rec;
  }
  const std::string descr =
      "{'names': ['y', 'x', 'z', 'reflectance'], 'formats': ['<f4', '<f4', '>f8', '|u1'], "
      "'offsets': [0, 4, 16, 25], 'itemsize': 32}";
  testing::WriteBytes(dir.file("d.npy"), testing::NpyFile(1, Dict(descr, false, "(200,)"), data));
  testing::ExpectCloud(ReadPointCloud(dir.file("d.npy")), pts, /*intensity=*/true);
}

TEST(Npy, StructuredWithoutIntensityAndWithSubarrayAndTitles) {
  TempDir dir;
  const std::vector<TestPoint> pts = testing::RandomPoints(30, 24);
  std::string data;
  for (const TestPoint& p : pts) {
    testing::Put(&data, 1.0);  // ('t', '<f8')
    for (int k = 0; k < 3; ++k) testing::Put(&data, static_cast<std::uint8_t>(k));  // ('rgb', '|u1', (3,))
    for (double v : {p.x, p.y, p.z}) testing::Put(&data, v);
  }
  const std::string descr = "[('t', '<f8'), ('rgb', '|u1', (3,)), (('the x', 'x'), '<f8'), ('y', '<f8'), ('z', '<f8')]";
  testing::WriteBytes(dir.file("t.npy"), testing::NpyFile(2, Dict(descr, false, "(30,)"), data));
  testing::ExpectCloud(ReadNpy(dir.file("t.npy")), pts, /*intensity=*/false);
}

TEST(Npy, MatchesFilesWrittenByNumpyItself) {
  if (!testing::PythonHas("numpy")) GTEST_SKIP() << "/usr/bin/python3 lacks numpy: skipped";
  TempDir dir;
  const std::string script = dir.file("w.py");
  testing::WriteBytes(script,
                      "import numpy as np, sys\n"
                      "d = sys.argv[1]\n"
                      "rng = np.random.default_rng(5)\n"
                      "xyz = rng.uniform(-40, 40, (257, 3))\n"
                      "xyz[7, 1] = np.nan\n"
                      "np.save(d + '/plain.npy', np.hstack([xyz, rng.uniform(0, 1, (257, 1))]).astype('<f4'))\n"
                      "dt = np.dtype({'names': ['x', 'y', 'z', 'intensity', 'ring'], 'formats': ['<f4'] * 4 + ['<u2'],"
                      " 'offsets': [0, 4, 8, 16, 20], 'itemsize': 32})\n"
                      "a = np.zeros(257, dtype=dt)\n"
                      "a['x'], a['y'], a['z'] = xyz[:, 0], xyz[:, 1], xyz[:, 2]\n"
                      "a['intensity'] = np.arange(257)\n"
                      "np.save(d + '/structured.npy', a)\n"
                      "al = np.zeros(257, dtype=np.dtype([('i', 'u1'), ('x', 'f8'), ('y', 'f8'), ('z', 'f4')], align=True))\n"
                      "al['x'], al['y'], al['z'], al['i'] = xyz[:, 0], xyz[:, 1], xyz[:, 2], 9\n"
                      "np.save(d + '/aligned.npy', al)\n"
                      "np.save(d + '/fortran.npy', np.asfortranarray(xyz))\n"
                      "np.savetxt(d + '/ref.txt', xyz, fmt='%.17g')\n");
  ASSERT_EQ(testing::Run("/usr/bin/python3 " + script + " " + dir.path().string()), 0);
  std::vector<TestPoint> ref;
  {
    std::ifstream in(dir.file("ref.txt"));
    std::string a, b, c;
    while (in >> a >> b >> c) ref.push_back({std::stod(a), std::stod(b), std::stod(c), 0});
  }
  ASSERT_EQ(ref.size(), 257u);
  for (const char* name : {"plain.npy", "structured.npy", "aligned.npy", "fortran.npy"}) {
    SCOPED_TRACE(name);
    const PointCloud c = ReadPointCloud(dir.file(name));
    ASSERT_EQ(c.size(), 256u);
    EXPECT_EQ(c.dropped_nonfinite, 1u);
    EXPECT_EQ(c.has_intensity, std::string(name) != "fortran.npy");
    for (std::size_t i = 0, j = 0; i < ref.size(); ++i) {
      if (!testing::Finite(ref[i])) continue;
      // float32 files hold rounded values; float64 ones are exact after the float cast
      EXPECT_EQ(c.points[j].x, static_cast<float>(ref[i].x)) << i;
      EXPECT_EQ(c.points[j].z, static_cast<float>(ref[i].z)) << i;
      if (std::string(name) == "structured.npy") {
        EXPECT_EQ(c.points[j].intensity, static_cast<float>(i));
      }
      if (std::string(name) == "aligned.npy") {
        EXPECT_EQ(c.points[j].intensity, 9.0f);
      }
      ++j;
    }
  }
}

TEST(Npy, BadInputsNameTheFileAndTheProblem) {
  TempDir dir;
  const std::string p = dir.file("bad.npy");
  auto expect = [&](const std::string& bytes, const std::string& problem) {
    testing::WriteBytes(p, bytes);
    EXPECT_ERROR_WITH(ReadNpy(p), p, problem);
  };
  const std::vector<TestPoint> pts = testing::RandomPoints(10, 25, false);
  const std::string good = testing::NpyFile(1, Dict("'<f4'", false, "(10, 4)"), PlainData(pts, 4, 4, false));
  expect("", "is empty");
  expect("PK\x03\x04 a zip file, not npy", "wrong magic");
  expect(good.substr(0, 9), "truncated");
  expect(good.substr(0, 40), "header claims");
  expect(good.substr(0, good.size() - 1), "promises 40 items (160 bytes) but the file holds 159");
  std::string v9 = good;
  v9[6] = 9;
  expect(v9, "version 9");
  expect(testing::NpyFile(1, Dict("'<f4'", false, "(10, 7)"), std::string(280, '\0')), "N x 7");
  expect(testing::NpyFile(1, Dict("'<f4'", false, "(40,)"), std::string(160, '\0')), "must be 2-D");
  expect(testing::NpyFile(1, Dict("'<f4'", false, "(1099511627776, 4)"), ""), "absurd");
  expect(testing::NpyFile(1, Dict("'<f4'", false, "(4294967296, 4)"), ""), "promises");
  expect(testing::NpyFile(1, Dict("'<c16'", false, "(1, 3)"), std::string(48, '\0')), "not numeric");
  expect(testing::NpyFile(1, Dict("'<q9x'", false, "(1, 3)"), std::string(48, '\0')), "'<q9x' is not understood");
  expect(testing::NpyFile(1, "{'descr': '<f4', 'shape': (10, 4", ""), "malformed NumPy header");
  expect(testing::NpyFile(1, "{'descr': '<f4', 'fortran_order': False}", ""), "lacks 'descr' or 'shape'");
  expect(testing::NpyFile(1, Dict("[('x', '<f4'), ('y', '<f4'), ('w', '<f4')]", false, "(1,)"), std::string(12, '\0')),
         "lacks one of the fields x, y, z (it has: x, y, w)");
  expect(testing::NpyFile(1, Dict("{'names': ['x', 'y', 'z'], 'formats': ['<f4', '<f4', '<f4'], 'offsets': [0, 4, 30], "
                                  "'itemsize': 32}", false, "(1,)"), std::string(32, '\0')),
         "field 'z' (offset 30, 4 bytes) lies outside the itemsize 32");
  expect(testing::NpyFile(1, Dict("[('x', '<f4'), ('y', '<f4'), ('z', '|S4')]", false, "(1,)"), std::string(12, '\0')),
         "field 'z' is not a numeric scalar");
  std::string deep(100, '[');
  expect(testing::NpyFile(1, "{'descr': " + deep, ""), "nesting too deep");
}

}  // namespace
}  // namespace ecml::io
