// libFuzzer target: io::ReadManifest (the CSV of `ecml localize --batch`) on arbitrary bytes.
#include "ecml/io/manifest.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return ecml::fuzz::Read(data, size, ".csv", [](const std::string& path) { ecml::io::ReadManifest(path); });
}
