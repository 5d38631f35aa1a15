// The training-config parser and the model spec build without LibTorch, as the fuzz project
// (fuzz/CMakeLists.txt) builds them: this executable links them to the torch-free libraries
// only, so a new dependency of either fails here, in the main build, not first under the fuzzer.
#include <gtest/gtest.h>

#include <filesystem>

#include "ecml/train/train_config.h"

namespace ecml {
namespace {

TEST(TorchFree, EveryShippedConfigParsesAndGivesAValidModelSpec) {
  const std::filesystem::path dir = std::filesystem::path(ECML_SOURCE_DIR) / "configs";
  int parsed = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    if (entry.path().extension() != ".yaml") continue;
    SCOPED_TRACE(entry.path().string());
    const train::TrainConfig config = train::LoadTrainConfig(entry.path().string());
    EXPECT_NO_THROW(train::ValidateTrainConfig(config));
    EXPECT_NO_THROW((void)train::SpecFromConfig(config));
    ++parsed;
  }
  EXPECT_GT(parsed, 0) << "no .yaml in " << dir;
}

}  // namespace
}  // namespace ecml
