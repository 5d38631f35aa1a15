/// The library's log: one line per message on stderr, "warning: " / "info: ", levels.
#include "ecml/core/log.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>

namespace ecml::log {
namespace {

std::string Captured(const std::function<void()>& write) {
  ::testing::internal::CaptureStderr();
  write();
  return ::testing::internal::GetCapturedStderr();
}

TEST(Log, WarningsAndInfoAreOneLineEachOnStderrAndLevelsQuietThem) {
  EXPECT_EQ(Captured([] { Warn("drive ", "d0", ": ", 3, " frames skipped"); }), "warning: drive d0: 3 frames skipped\n");
  EXPECT_EQ(Captured([] { Info("a.las states no CRS"); }), "info: a.las states no CRS\n");
  SetLevel(Level::kWarning);
  EXPECT_EQ(Captured([] { Info("hidden"); }), "");
  EXPECT_EQ(Captured([] { Warn("shown"); }), "warning: shown\n");
  SetLevel(Level::kOff);
  EXPECT_EQ(Captured([] { Warn("hidden"); }), "");
  SetLevel(Level::kInfo);
  EXPECT_EQ(Captured([] { Info("back"); }), "info: back\n");
}

}  // namespace
}  // namespace ecml::log
