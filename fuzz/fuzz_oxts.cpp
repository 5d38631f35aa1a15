// libFuzzer target: io::ReadOxts (one KITTI OXTS record) on arbitrary bytes.
#include "ecml/io/oxts.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return ecml::fuzz::Read(data, size, ".txt", [](const std::string& path) { ecml::io::ReadOxts(path); });
}
