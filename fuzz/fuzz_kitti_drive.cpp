// libFuzzer target: io::ReadKittiDrive on a one-frame drive whose velodyne timestamps.txt and
// OXTS record come from the input (split at its first NUL byte); the scan is empty.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>

#include "ecml/io/kitti_drive.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const fs::path root = "/tmp/ecml-fuzz-drive-" + std::to_string(::getpid());
  static const bool made = [] {
    fs::create_directories(root / "velodyne_points" / "data");
    fs::create_directories(root / "oxts" / "data");
    std::ofstream(root / "velodyne_points" / "data" / "0000000000.bin", std::ios::binary);
    return true;
  }();
  (void)made;
  const char* begin = reinterpret_cast<const char*>(data);
  const char* split = std::find(begin, begin + size, '\0');
  std::ofstream(root / "velodyne_points" / "timestamps.txt", std::ios::binary | std::ios::trunc)
      .write(begin, split - begin);
  const char* rest = split == begin + size ? split : split + 1;
  std::ofstream(root / "oxts" / "data" / "0000000000.txt", std::ios::binary | std::ios::trunc)
      .write(rest, begin + size - rest);
  try {
    ecml::io::ReadKittiDrive(root.string());
  } catch (const ecml::Error&) {
  }
  return 0;
}
