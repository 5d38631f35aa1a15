#include "ecml/io/oxts.h"

#include <cstring>
#include <random>

#include "cloud_files.h"
#include "testing.h"

namespace ecml::io {
namespace {

using ::ecml::testing::TempDir;

OxtsRecord RandomRecord(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  OxtsRecord r;
  double* fields[] = {&r.lat, &r.lon, &r.alt, &r.roll, &r.pitch, &r.yaw, &r.vn, &r.ve, &r.vf,
                      &r.vl,  &r.vu,  &r.ax,  &r.ay,   &r.az,    &r.af,  &r.al, &r.au, &r.wx,
                      &r.wy,  &r.wz,  &r.wf,  &r.wl,   &r.wu,    &r.pos_accuracy, &r.vel_accuracy};
  for (double* f : fields) *f = u(rng) * std::pow(10.0, static_cast<int>(rng() % 20) - 10);
  r.navstat = 4;
  r.numsats = static_cast<int>(rng() % 20);
  r.posmode = 6;
  r.velmode = 5;
  r.orimode = -3;
  return r;
}

void ExpectSame(const OxtsRecord& a, const OxtsRecord& b) {
  EXPECT_EQ(std::memcmp(&a, &b, sizeof(OxtsRecord)), 0) << FormatOxts(a) << "\nvs\n" << FormatOxts(b);
}

TEST(Oxts, FormatParseRoundTripIsBitExact) {
  std::mt19937 rng(41);
  for (int i = 0; i < 200; ++i) {
    const OxtsRecord r = RandomRecord(rng);
    const std::string line = FormatOxts(r);
    EXPECT_EQ(line.find('\n'), std::string::npos);
    ExpectSame(ParseOxts(line, "mem"), r);
  }
}

TEST(Oxts, FieldOrderFollowsTheDevkit) {
  std::string line;
  for (int k = 1; k <= 30; ++k) line += std::to_string(k) + " ";
  const OxtsRecord r = ParseOxts(line, "mem");
  EXPECT_EQ(r.lat, 1);
  EXPECT_EQ(r.yaw, 6);
  EXPECT_EQ(r.vn, 7);
  EXPECT_EQ(r.vu, 11);
  EXPECT_EQ(r.ax, 12);
  EXPECT_EQ(r.au, 17);
  EXPECT_EQ(r.wx, 18);
  EXPECT_EQ(r.wu, 23);
  EXPECT_EQ(r.pos_accuracy, 24);
  EXPECT_EQ(r.vel_accuracy, 25);
  EXPECT_EQ(r.navstat, 26);
  EXPECT_EQ(r.orimode, 30);
}

TEST(Oxts, WriteReadFileAtomically) {
  TempDir dir;
  std::mt19937 rng(42);
  const OxtsRecord r = RandomRecord(rng);
  WriteOxts(dir.file("0000000000.txt"), r);
  ExpectSame(ReadOxts(dir.file("0000000000.txt")), r);
  const std::string text = testing::ReadBytes(dir.file("0000000000.txt"));
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(std::count(text.begin(), text.end(), ' '), 29);
}

TEST(Oxts, BadInputsNameTheSourceAndTheProblem) {
  TempDir dir;
  std::string line29;
  for (int k = 0; k < 29; ++k) line29 += "1.5 ";
  EXPECT_ERROR_WITH(ParseOxts(line29, "a.txt"), "a.txt", "has 29 values, expected 30");
  EXPECT_ERROR_WITH(ParseOxts(line29 + "1 2", "a.txt"), "has 31 values");
  EXPECT_ERROR_WITH(ParseOxts(line29 + "x", "b.txt"), "b.txt", "value 30 is not a number");
  EXPECT_ERROR_WITH(ParseOxts("1,2,3", "c.txt"), "c.txt", "value 1 is not a number");
  std::string frac;
  for (int k = 0; k < 30; ++k) frac += k == 27 ? "6.5 " : "1 ";
  EXPECT_ERROR_WITH(ParseOxts(frac, "d.txt"), "d.txt", "value 28 (6.5) must be an integer");
  testing::WriteBytes(dir.file("e.txt"), "");
  EXPECT_ERROR_WITH(ReadOxts(dir.file("e.txt")), "e.txt", "is empty");
  testing::WriteBytes(dir.file("f.txt"), line29 + "1\n" + line29 + "1\n");
  EXPECT_ERROR_WITH(ReadOxts(dir.file("f.txt")), "f.txt", "more than one line");
  EXPECT_ERROR_WITH(ReadOxts(dir.file("g.txt")), "g.txt", "does not exist");
}

TEST(Oxts, RealKittiRecordParsesExactly) {
  ECML_REQUIRE_SHARED(shared);
  const OxtsRecord r =
      ReadOxts(shared + "/fixtures/kitti/2011_09_26_drive_0001_sync/oxts/data/0000000000.txt");
  EXPECT_EQ(r.lat, 49.015003823272);
  EXPECT_EQ(r.lon, 8.4342971002335);
  EXPECT_EQ(r.alt, 116.43032836914);
  EXPECT_EQ(r.roll, 0.035752);
  EXPECT_EQ(r.pitch, 0.00903);
  EXPECT_EQ(r.yaw, -2.6087069803847);
  EXPECT_EQ(r.vel_accuracy, 0.012727922061358);
  EXPECT_EQ(r.navstat, 4);
  EXPECT_EQ(r.numsats, 11);
  EXPECT_EQ(r.posmode, 6);
  EXPECT_EQ(r.velmode, 6);
  EXPECT_EQ(r.orimode, 6);
  ExpectSame(ParseOxts(FormatOxts(r), "again"), r);
}

}  // namespace
}  // namespace ecml::io
