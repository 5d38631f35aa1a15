// libFuzzer target: io::ReadNpy on arbitrary bytes.
#include "ecml/io/point_cloud_reader.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return ecml::fuzz::Read(data, size, ".npy", [](const std::string& path) { ecml::io::ReadNpy(path); });
}
