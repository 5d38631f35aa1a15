#include "ecml/io/kitti_drive.h"

#include <filesystem>
#include <random>

#include "cloud_files.h"
#include "ecml/io/point_cloud_reader.h"
#include "testing.h"

namespace ecml::io {
namespace {

namespace fs = std::filesystem;
using ::ecml::testing::TempDir;

/// Days from 1970-01-01 to y-m-d (proleptic Gregorian), by counting: the brute-force reference.
std::int64_t DaysSinceEpoch(int y, int m, int d) {
  auto leap = [](int yr) { return (yr % 4 == 0 && yr % 100 != 0) || yr % 400 == 0; };
  const int month_days[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  std::int64_t days = 0;
  for (int yr = 1970; yr < y; ++yr) days += leap(yr) ? 366 : 365;
  for (int mo = 1; mo < m; ++mo) days += month_days[mo - 1] + (mo == 2 && leap(y));
  return days + d - 1;
}

TEST(KittiTimestamp, ParsesNanosecondsInUtc) {
  const std::int64_t expected =
      ((DaysSinceEpoch(2011, 9, 26) * 24 + 13) * 60 + 2) * 60 + 25;
  EXPECT_EQ(ParseKittiTimestamp("2011-09-26 13:02:25.964389445", "t"), expected * 1000000000 + 964389445);
  EXPECT_EQ(ParseKittiTimestamp("  2011-09-26 13:02:25.5\r\n", "t"), expected * 1000000000 + 500000000);
  EXPECT_EQ(ParseKittiTimestamp("2011-09-26 13:02:25", "t"), expected * 1000000000);
  EXPECT_EQ(ParseKittiTimestamp("2000-02-29 00:00:00.000000001", "t"),
            DaysSinceEpoch(2000, 2, 29) * 86400 * 1000000000 + 1);
}

TEST(KittiTimestamp, FormatParseRoundTrip) {
  std::mt19937_64 rng(51);
  for (int i = 0; i < 500; ++i) {
    const std::int64_t ns = static_cast<std::int64_t>(rng() % (std::uint64_t{4} << 60)) - (std::int64_t{1} << 60);
    const std::string text = FormatKittiTimestamp(ns);
    ASSERT_EQ(ParseKittiTimestamp(text, "t"), ns) << text;
  }
  EXPECT_EQ(FormatKittiTimestamp(0), "1970-01-01 00:00:00.000000000");
  EXPECT_EQ(FormatKittiTimestamp(-1), "1969-12-31 23:59:59.999999999");
}

TEST(KittiTimestamp, BadTextNamesTheSource) {
  for (const char* bad : {"", "2011-09-26", "2011/09/26 13:02:25", "2011-13-26 13:02:25", "2011-09-26 13:02:25.",
                          "2011-09-26 13:02:25.1234567890", "2011-09-26 13:0x:25", "2011-09-26 13:02:25 junk",
                          // found by fuzz_kitti_drive: nanoseconds of year 2424 overflow int64
                          "2424-05-06 10:00:08.000000000", "9999-12-31 23:59:59", "0001-01-01 00:00:00"})
    EXPECT_ERROR_WITH(ParseKittiTimestamp(bad, "stamps.txt line 3"), "stamps.txt line 3", "is not \"YYYY-MM-DD");
}

PointCloud SmallCloud(unsigned seed) {
  PointCloud c;
  c.has_intensity = true;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-30.0f, 30.0f);
  for (int i = 0; i < 100; ++i) c.points.push_back({u(rng), u(rng), u(rng), 0.5f});
  return c;
}

void WriteDrive(const std::string& dir, int frames) {
  KittiDriveWriter writer(dir);
  for (int i = 0; i < frames; ++i) {
    OxtsRecord r;
    r.lat = 49.0 + i * 1e-5;
    r.lon = 8.4 + i * 1e-5;
    r.yaw = 0.1 * i;
    r.numsats = 10 + i;
    writer.Add(SmallCloud(static_cast<unsigned>(i)), r, 1317042145000000000 + i * 100000000LL + 7);
  }
  writer.Finish();
}

TEST(KittiDrive, WriterOutputReadsBack) {
  TempDir dir;
  const std::string root = dir.file("drive");
  WriteDrive(root, 3);
  EXPECT_TRUE(fs::exists(root + "/velodyne_points/data/0000000002.bin"));
  EXPECT_TRUE(fs::exists(root + "/oxts/data/0000000002.txt"));
  EXPECT_EQ(testing::ReadBytes(root + "/oxts/timestamps.txt"), testing::ReadBytes(root + "/velodyne_points/timestamps.txt"));
  EXPECT_EQ(testing::ReadBytes(root + "/velodyne_points/timestamps.txt").substr(0, 30), "2011-09-26 13:02:25.000000007\n");
  const KittiDrive drive = ReadKittiDrive(root);
  ASSERT_EQ(drive.frames.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const KittiFrame& f = drive.frames[static_cast<std::size_t>(i)];
    EXPECT_EQ(fs::path(f.scan_path).filename().string(), "000000000" + std::to_string(i) + ".bin");
    EXPECT_EQ(f.timestamp_ns, 1317042145000000000 + i * 100000000LL + 7);
    EXPECT_EQ(f.oxts.lat, 49.0 + i * 1e-5);
    EXPECT_EQ(f.oxts.yaw, 0.1 * i);
    EXPECT_EQ(f.oxts.numsats, 10 + i);
    const PointCloud expected = SmallCloud(static_cast<unsigned>(i)), got = ReadPointCloud(f.scan_path);
    ASSERT_EQ(got.size(), expected.size());
    EXPECT_EQ(got.points[99].x, expected.points[99].x);
  }
  // No temporary files left behind.
  for (const char* sub : {"velodyne_points/data", "oxts/data", "oxts", "velodyne_points"})
    for (const auto& e : fs::directory_iterator(root + "/" + sub))
      EXPECT_NE(e.path().filename().string()[0], '.') << e.path();
}

TEST(KittiDrive, MismatchesAndMissingPartsAreNamed) {
  TempDir dir;
  const std::string root = dir.file("drive");
  WriteDrive(root, 3);
  fs::remove(root + "/oxts/data/0000000001.txt");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), root, "3 scans in velodyne_points/data but 2 OXTS records in oxts/data");
  fs::rename(root + "/oxts/data/0000000002.txt", root + "/oxts/data/0000000001.txt");
  fs::copy_file(root + "/oxts/data/0000000000.txt", root + "/oxts/data/0000000005.txt");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), root, "frame 2 pairs scan 0000000002.bin with OXTS record 0000000005.txt");
  WriteDrive(root, 3);
  fs::remove(root + "/oxts/data/0000000005.txt");
  testing::WriteBytes(root + "/velodyne_points/timestamps.txt", "2011-09-26 13:02:25.0\n2011-09-26 13:02:25.1\n");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), "3 scans in velodyne_points/data but 2 timestamps in velodyne_points/timestamps.txt");
  testing::WriteBytes(root + "/velodyne_points/timestamps.txt", "2011-09-26 13:02:25.0\nyesterday\n\n2011-09-26 13:02:25.1\n");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), "velodyne_points/timestamps.txt line 2", "'yesterday'");
  fs::remove(root + "/velodyne_points/timestamps.txt");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), "velodyne_points/timestamps.txt", "does not exist");
  fs::remove_all(root + "/oxts");
  EXPECT_ERROR_WITH(ReadKittiDrive(root), "oxts/data", "does not exist");
  EXPECT_ERROR_WITH(ReadKittiDrive(dir.file("nowhere")), "nowhere", "does not exist");
  fs::create_directories(dir.file("empty/velodyne_points/data"));
  fs::create_directories(dir.file("empty/oxts/data"));
  testing::WriteBytes(dir.file("empty/velodyne_points/timestamps.txt"), "\n");
  EXPECT_ERROR_WITH(ReadKittiDrive(dir.file("empty")), "has no scans");
}

}  // namespace
}  // namespace ecml::io
