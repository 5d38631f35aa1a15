/// scripts/pandaset_to_kitti.py on a tiny PandaSet-shaped sequence that the test writes itself.
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "cloud_files.h"
#include "ecml/core/pose.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

using Vec3 = std::array<double, 3>;
using Mat3 = std::array<Vec3, 3>;

Mat3 RotZ(double a) { return {{{std::cos(a), -std::sin(a), 0}, {std::sin(a), std::cos(a), 0}, {0, 0, 1}}}; }
Mat3 RotX(double a) { return {{{1, 0, 0}, {0, std::cos(a), -std::sin(a)}, {0, std::sin(a), std::cos(a)}}}; }
Mat3 Mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
  return c;
}
Vec3 Apply(const Mat3& m, const Vec3& v) {
  return {m[0][0] * v[0] + m[0][1] * v[1] + m[0][2] * v[2], m[1][0] * v[0] + m[1][1] * v[1] + m[1][2] * v[2],
          m[2][0] * v[0] + m[2][1] * v[1] + m[2][2] * v[2]};
}

/// One frame of the synthetic sequence: lidar pose = Rz(yaw) * Rx(nose_up) (a rotation about
/// PandaSet's x = right axis tilts the forward axis y up), translated by `t`.
struct Frame {
  double yaw_rad, nose_up_rad;
  Vec3 t;
};

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

double AngleDiff(double a, double b) { return std::remainder(a - b, 2 * kPi); }

const std::vector<Frame> kFrames = {
    {DegToRad(30), 0.0, {10, 20, 1.5}}, {DegToRad(-100), 0.0, {13, 24, 1.6}}, {DegToRad(170), DegToRad(5), {15, 26, 1.7}}};
/// Sensor-frame points in KITTI axes (x forward, y left, z up).
const std::vector<Vec3> kSensorPoints = {{5, 2, 0.5}, {-3, -7, 1.25}};
const char* kStamps[] = {"1557539924.100011", "1557539924.200027", "1557539924.300043"};
const std::int64_t kStampNs[] = {1557539924100011000, 1557539924200027000, 1557539924300043000};

/// Python that writes the sequence: every number comes from this test.
std::string GeneratorScript() {
  std::ostringstream py;
  py << "import json, os, sys\nimport pandas as pd\nd = sys.argv[1]\n"
        "os.makedirs(d + '/lidar')\nos.makedirs(d + '/meta')\nposes, gps = [], []\n";
  for (std::size_t k = 0; k < kFrames.size(); ++k) {
    const Frame& f = kFrames[k];
    const Mat3 r = Mul(RotZ(f.yaw_rad), RotX(f.nose_up_rad));
    py << "rows = [\n";
    for (const Vec3& s : kSensorPoints) {
      const Vec3 lidar = {-s[1], s[0], s[2]};  // PandaSet lidar axes: x right, y forward, z up
      const Vec3 rotated = Apply(r, lidar);
      py << "  (" << Num(rotated[0] + f.t[0]) << ", " << Num(rotated[1] + f.t[1]) << ", " << Num(rotated[2] + f.t[2])
         << ", 128.0, 0.05, 0),\n";
    }
    py << "  (1.0, 1.0, 1.0, 7.0, 0.05, 1)]\n";  // a PandarGT point: dropped by default
    py << "pd.DataFrame(rows, columns=['x', 'y', 'z', 'i', 't', 'd']).to_pickle(d + '/lidar/" << (k < 10 ? "0" : "")
       << k << ".pkl.gz')\n";
    // Quaternion of Rz(yaw) * Rx(a): (cz*cx, cz*sx, sz*sx, sz*cx) with half angles.
    const double cz = std::cos(f.yaw_rad / 2), sz = std::sin(f.yaw_rad / 2);
    const double cx = std::cos(f.nose_up_rad / 2), sx = std::sin(f.nose_up_rad / 2);
    py << "poses.append({'position': {'x': " << Num(f.t[0]) << ", 'y': " << Num(f.t[1]) << ", 'z': " << Num(f.t[2])
       << "}, 'heading': {'w': " << Num(cz * cx) << ", 'x': " << Num(cz * sx) << ", 'y': " << Num(sz * sx)
       << ", 'z': " << Num(sz * cx) << "}})\n";
    py << "gps.append({'lat': " << Num(37.7749 + static_cast<double>(k) * 1e-5)
       << ", 'long': " << Num(-122.4194 + static_cast<double>(k) * 1e-5) << ", 'height': " << Num(10.0 + static_cast<double>(k))
       << ", 'xvel': 3.0, 'yvel': 4.0})\n";
  }
  py << "json.dump(poses, open(d + '/lidar/poses.json', 'w'))\n"
        "json.dump(gps, open(d + '/meta/gps.json', 'w'))\n"
        "open(d + '/lidar/timestamps.json', 'w').write('[" << kStamps[0] << ", " << kStamps[1] << ", " << kStamps[2]
     << "]')\n";
  return py.str();
}

class PandasetConverter : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing::PythonHas("pandas")) GTEST_SKIP() << "/usr/bin/python3 lacks pandas: skipped";
    testing::WriteBytes(dir_.file("gen.py"), GeneratorScript());
    ASSERT_EQ(testing::Run("/usr/bin/python3 " + dir_.file("gen.py") + " " + dir_.file("seq")), 0);
  }
  int Convert(const std::string& extra = "") {
    return testing::Run("/usr/bin/python3 " + script_ + " " + dir_.file("seq") + " " + dir_.file("kitti") + " " +
                        extra + " 2>" + dir_.file("stderr.txt"));
  }
  std::string Stderr() const { return testing::ReadBytes(dir_.file("stderr.txt")); }

  testing::TempDir dir_;
  const std::string script_ = std::string(ECML_SOURCE_DIR) + "/scripts/pandaset_to_kitti.py";
};

TEST_F(PandasetConverter, KnownWorldPointsLandAtTheirSensorFrameCoordinates) {
  ASSERT_EQ(Convert(), 0) << Stderr();
  const KittiDrive drive = ReadKittiDrive(dir_.file("kitti"));
  ASSERT_EQ(drive.frames.size(), kFrames.size());
  for (std::size_t k = 0; k < kFrames.size(); ++k) {
    SCOPED_TRACE("frame " + std::to_string(k));
    const KittiFrame& frame = drive.frames[k];
    EXPECT_EQ(frame.timestamp_ns, kStampNs[k]);
    const PointCloud cloud = ReadKittiBin(frame.scan_path);
    ASSERT_EQ(cloud.size(), kSensorPoints.size());  // the PandarGT point is gone
    for (std::size_t i = 0; i < kSensorPoints.size(); ++i) {
      EXPECT_NEAR(cloud.points[i].x, kSensorPoints[i][0], 1e-4);
      EXPECT_NEAR(cloud.points[i].y, kSensorPoints[i][1], 1e-4);
      EXPECT_NEAR(cloud.points[i].z, kSensorPoints[i][2], 1e-4);
      EXPECT_FLOAT_EQ(cloud.points[i].intensity, 128.0f / 255.0f);
    }
    const OxtsRecord& o = frame.oxts;
    EXPECT_EQ(o.lat, 37.7749 + static_cast<double>(k) * 1e-5);
    EXPECT_EQ(o.lon, -122.4194 + static_cast<double>(k) * 1e-5);
    EXPECT_EQ(o.alt, 10.0 + static_cast<double>(k));
    // The vehicle's forward axis is PandaSet's +y: 90 degrees counter-clockwise from the lidar's +x.
    const double yaw = kFrames[k].yaw_rad + kPi / 2;
    EXPECT_NEAR(AngleDiff(o.yaw, yaw), 0.0, 1e-9) << o.yaw;
    EXPECT_NEAR(o.pitch, -kFrames[k].nose_up_rad, 1e-9);  // KITTI pitch: positive = front down
    EXPECT_NEAR(o.roll, 0.0, 1e-9);
    EXPECT_EQ(o.ve, 3.0);
    EXPECT_EQ(o.vn, 4.0);
    EXPECT_NEAR(o.vf, 3.0 * std::cos(yaw) * std::cos(kFrames[k].nose_up_rad) +
                          4.0 * std::sin(yaw) * std::cos(kFrames[k].nose_up_rad), 1e-9);
    EXPECT_NEAR(o.vl, -3.0 * std::sin(yaw) + 4.0 * std::cos(yaw), 1e-9);
  }
  EXPECT_NEAR(drive.frames[0].oxts.yaw, DegToRad(120), 1e-9);
  EXPECT_EQ(testing::ReadBytes(dir_.file("kitti/oxts/timestamps.txt")),
            testing::ReadBytes(dir_.file("kitti/velodyne_points/timestamps.txt")));
  EXPECT_EQ(testing::ReadBytes(dir_.file("kitti/velodyne_points/timestamps.txt")).substr(0, 30),
            "2019-05-11 01:58:44.100011000\n");
}

TEST_F(PandasetConverter, OptionsKeepAllLidarsRawIntensityAndRotateTheWorld) {
  ASSERT_EQ(Convert("--lidar all --raw-intensity --world-yaw-deg 90"), 0) << Stderr();
  const KittiDrive drive = ReadKittiDrive(dir_.file("kitti"));
  const PointCloud cloud = ReadKittiBin(drive.frames[0].scan_path);
  ASSERT_EQ(cloud.size(), 3u);
  EXPECT_EQ(cloud.points[0].intensity, 128.0f);
  EXPECT_EQ(cloud.points[2].intensity, 7.0f);
  // World +x points north: every heading turns by +90 degrees.
  EXPECT_NEAR(AngleDiff(drive.frames[0].oxts.yaw, DegToRad(210)), 0.0, 1e-9);
}

TEST_F(PandasetConverter, MismatchedSequenceFailsWithAMessage) {
  std::remove(dir_.file("seq/lidar/02.pkl.gz").c_str());
  EXPECT_EQ(Convert(), 1);
  const std::string err = Stderr();
  EXPECT_NE(err.find("poses.json: holds 3 entries but"), std::string::npos) << err;
  EXPECT_NE(err.find("has 2 sweeps"), std::string::npos) << err;
  EXPECT_EQ(testing::Run("/usr/bin/python3 " + script_ + " " + dir_.file("nowhere") + " " + dir_.file("k") + " 2>" +
                         dir_.file("stderr.txt")), 1);
  EXPECT_NE(Stderr().find("has no lidar/ folder"), std::string::npos) << Stderr();
}

TEST_F(PandasetConverter, HelpDescribesEveryOption) {
  ASSERT_EQ(testing::Run("/usr/bin/python3 " + script_ + " --help >" + dir_.file("help.txt")), 0);
  const std::string help = testing::ReadBytes(dir_.file("help.txt"));
  for (const char* part : {"--lidar", "--world-yaw-deg", "degrees", "--raw-intensity", "sequence", "out"})
    EXPECT_NE(help.find(part), std::string::npos) << part;
}

}  // namespace
}  // namespace ecml::io
