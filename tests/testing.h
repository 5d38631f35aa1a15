#pragma once
/// Test helpers: a self-deleting temporary folder and the ../shared lookup.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>

namespace ecml::testing {

/// A fresh folder under the system temp dir, removed with its contents on destruction.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = std::filesystem::temp_directory_path() /
            ("ecml_test_" + std::to_string(rd()) + "_" + std::to_string(rd()));
    std::filesystem::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// The shared data folder ($ECML_SHARED or ../shared beside the checkout), or "" if absent.
inline std::string SharedDir() {
  if (const char* env = std::getenv("ECML_SHARED"); env && std::filesystem::is_directory(env)) return env;
  const auto beside = std::filesystem::path(ECML_SOURCE_DIR).parent_path() / "shared";
  return std::filesystem::is_directory(beside) ? beside.string() : std::string();
}

}  // namespace ecml::testing

/// Skips the current test, with a message, when ../shared is absent.
#define ECML_REQUIRE_SHARED(var)                                                   \
  const std::string var = ::ecml::testing::SharedDir();                            \
  if (var.empty()) GTEST_SKIP() << "../shared (or $ECML_SHARED) not found: skipped"
