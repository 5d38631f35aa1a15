/// `ecml simulate`: --seed seeds the procedural world as well as the routes (--world-seed alone
/// sets the world's), so that worlds held out by seed are other worlds.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "testing.h"

namespace {

std::string MapOf(const ecml::testing::TempDir& dir, const std::string& name, const std::string& seeds) {
  const std::string out = dir.file(name);
  const std::string cmd = std::string(ECML_BINARY_DIR) + "/ecml simulate --world procedural:suburb --map-size-m 200 " +
                          "--frames 0 --quiet " + seeds + " --out " + out + " > " + dir.file(name + ".log") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  std::ifstream in(out + "/map.tif", std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(SimulateCli, TheSeedSeedsTheProceduralWorld) {
  ecml::testing::TempDir dir;
  const std::string five = MapOf(dir, "a", "--seed 5");
  ASSERT_GT(five.size(), 1000u);
  EXPECT_EQ(MapOf(dir, "b", "--seed 5"), five);
  EXPECT_NE(MapOf(dir, "c", "--seed 6"), five);
  EXPECT_EQ(MapOf(dir, "d", "--seed 6 --world-seed 5"), five);
}

}  // namespace
