#include "ecml/core/checked_file.h"

#include <fstream>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml {
namespace {

TEST(Crc32, MatchesKnownVector) {
  const std::string s = "123456789";
  EXPECT_EQ(Crc32(s.data(), s.size()), 0xCBF43926u);
}

TEST(CheckedFile, RoundTrip) {
  testing::TempDir dir;
  const std::string payload("a\0b binary payload", 18);
  WriteCheckedFile(dir.file("x.bin"), "ECMLTEST", payload);
  EXPECT_EQ(ReadCheckedFile(dir.file("x.bin"), "ECMLTEST"), payload);
}

TEST(CheckedFile, DetectsCorruptionTruncationAndWrongMagic) {
  testing::TempDir dir;
  const std::string path = dir.file("x.bin");
  WriteCheckedFile(path, "ECMLTEST", std::string(1000, 'q'));
  EXPECT_THROW(
      {
        try {
          ReadCheckedFile(path, "ECMLOTHR");
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("magic"), std::string::npos);
          throw;
        }
      },
      Error);
  {  // flip one payload byte
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(500);
    f.put('r');
  }
  try {
    ReadCheckedFile(path, "ECMLTEST");
    FAIL() << "corruption not detected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos);
  }
  std::filesystem::resize_file(path, 300);
  try {
    ReadCheckedFile(path, "ECMLTEST");
    FAIL() << "truncation not detected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos);
  }
}

}  // namespace
}  // namespace ecml
