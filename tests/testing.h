#pragma once
/// Test helpers: a self-deleting temporary folder and the ../shared lookup.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>

#include "ecml/core/error.h"

namespace ecml::testing {

/// How many times slower this test binary runs than a plain build: 6 under AddressSanitizer
/// (`make test-sanitize`), else 1. The time limits that tests set only as guards against a hang
/// (a short training run's) scale by it, so that a sanitizer build on a busy machine is not cut.
#if defined(__SANITIZE_ADDRESS__)
inline constexpr double kSanitizerSlowdown = 6.0;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr double kSanitizerSlowdown = 6.0;
#else
inline constexpr double kSanitizerSlowdown = 1.0;
#endif
#else
inline constexpr double kSanitizerSlowdown = 1.0;
#endif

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

/// The whole contents of the file at `path` ("" when it cannot be read).
inline std::string Slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// The message of the ecml::Error that `f` throws, or "" when it throws none.
inline std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

/// The shared data folder ($ECML_SHARED or ../shared beside the checkout), or "" if absent.
inline std::string SharedDir() {
  if (const char* env = std::getenv("ECML_SHARED"); env && std::filesystem::is_directory(env)) return env;
  const auto beside = std::filesystem::path(ECML_SOURCE_DIR).parent_path() / "shared";
  return std::filesystem::is_directory(beside) ? beside.string() : std::string();
}

/// Inverts each byte of the file at `path` in turn, writes the result to `flipped` and calls
/// load(flipped); returns how many attempts were refused with an ecml::Error naming `flipped`
/// (all of them, for a checksummed file); any other outcome is reported as a test failure.
inline std::size_t CountRefusedByteFlips(const std::string& path, const std::string& flipped,
                                         const std::function<void(const std::string&)>& load) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes(std::istreambuf_iterator<char>(in), {});
  std::size_t refused = 0;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    std::string changed = bytes;
    changed[i] = static_cast<char>(~changed[i]);
    std::ofstream(flipped, std::ios::binary | std::ios::trunc) << changed;
    try {
      load(flipped);
      ADD_FAILURE() << "byte " << i << " of " << bytes.size() << " flipped: loaded";
    } catch (const Error& e) {
      if (std::string(e.what()).find(flipped) != std::string::npos) ++refused;
      else ADD_FAILURE() << "byte " << i << ": " << e.what();
    }
  }
  return refused;
}

}  // namespace ecml::testing

/// Skips the current test, with a message, when ../shared is absent.
#define ECML_REQUIRE_SHARED(var)                                                   \
  const std::string var = ::ecml::testing::SharedDir();                            \
  if (var.empty()) GTEST_SKIP() << "../shared (or $ECML_SHARED) not found: skipped"
