/// The --batch manifest: columns by name, paths relative to the manifest, headings checked,
/// every problem named with its file and line.
#include "ecml/io/manifest.h"

#include <gtest/gtest.h>

#include <fstream>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml::io {
namespace {

std::string Write(const testing::TempDir& dir, const std::string& text) {
  const std::string path = dir.file("frames.csv");
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  return path;
}

TEST(Manifest, ColumnsByNameRelativePathsAndOptionalHeadings) {
  testing::TempDir dir;
  const std::string path =
      Write(dir, "scan,extra,heading_deg,map\n a.bin ,x,12.5,\"m.tif\"\n\n/abs/b.pcd,y,,/abs/m.tif\r\n");
  const auto entries = ReadManifest(path);
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].scan, dir.file("a.bin"));
  EXPECT_EQ(entries[0].map, dir.file("m.tif"));
  ASSERT_TRUE(entries[0].heading_deg);
  EXPECT_DOUBLE_EQ(*entries[0].heading_deg, 12.5);
  EXPECT_EQ(entries[0].line, 2);
  EXPECT_EQ(entries[1].scan, "/abs/b.pcd");
  EXPECT_FALSE(entries[1].heading_deg);  // empty: the full circle
  EXPECT_EQ(entries[1].line, 4);
}

TEST(Manifest, EveryProblemNamesTheFileAndLine) {
  testing::TempDir dir;
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "empty"},
      {"map,scan\nm.tif,a.bin\n", "must name the columns"},
      {"map,scan,heading_deg\nm.tif,a.bin\n", "line 2: 2 columns"},
      {"map,scan,heading_deg\n,a.bin,3\n", "line 2: empty map or scan"},
      {"map,scan,heading_deg\nm.tif,a.bin,north\n", "line 2: heading_deg 'north' is not a number"},
      {"map,scan,heading_deg\nm.tif,a.bin,1e9\n", "within ±360"},
      {"map,scan,heading_deg\nm.tif,a.bin,nan\n", "within ±360"},
      {"map,scan,heading_deg\n\n", "no frames"}};
  for (const auto& [text, message] : cases) {
    const std::string path = Write(dir, text);
    try {
      ReadManifest(path);
      ADD_FAILURE() << "no error for '" << text << "'";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ReadManifest(dir.file("absent.csv")), Error);
}

}  // namespace
}  // namespace ecml::io
