// libFuzzer target: the container of model and checkpoint files (magic, length, payload, CRC-32).
#include "ecml/core/checked_file.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return ecml::fuzz::Read(data, size, ".ecml",
                          [](const std::string& path) { ecml::ReadCheckedFile(path, "ECMLMODEL1"); });
}
