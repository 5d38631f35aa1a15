// libFuzzer target: the training-config YAML parser and its validation.
#include <string>

#include "ecml/train/train_config.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    ecml::train::ParseTrainConfig(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml");
  } catch (const ecml::Error&) {
  }
  return 0;
}
