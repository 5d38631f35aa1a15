#include "ecml/train/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "ecml/core/error.h"
#include "testing.h"

namespace ecml::train {
namespace {

std::shared_ptr<model::EnergyNet> SmallNet(std::uint64_t seed) {
  model::ModelSpec spec;
  spec.tile_px = 16;
  spec.arch_options = {{"embed_dim", 16}, {"conv_channels", 8}, {"num_layers", 1}};
  spec.mean = {0.1f, 0.2f, 0.3f, 0.4f};
  spec.stdev = {0.5f, 0.6f, 0.7f, 0.8f};
  torch::manual_seed(seed);
  return model::CreateEnergyNet(spec, torch::kCPU);
}

/// One Adam step on a fixed batch.
void Step(model::EnergyNet& net, torch::optim::Optimizer& opt) {
  torch::manual_seed(5);
  auto lidar = torch::rand({4, 1, 16, 16}), sat = torch::rand({4, 3, 16, 16});
  opt.zero_grad();
  net.Score(lidar, sat).sum().backward();
  opt.step();
}

bool SameParameters(model::EnergyNet& a, model::EnergyNet& b) {
  const auto pa = a.parameters(), pb = b.parameters();
  if (pa.size() != pb.size()) return false;
  for (std::size_t i = 0; i < pa.size(); ++i)
    if (!torch::equal(pa[i], pb[i])) return false;
  return true;
}

TEST(Checkpoint, RoundTripRestoresWeightsOptimizerRngAndState) {
  testing::TempDir dir;
  auto net = SmallNet(1);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  Step(*net, opt);
  CheckpointState state;
  state.step = 17;
  state.elapsed_s = 12.5;
  state.best_val = 3.25;
  state.has_best = true;
  state.config = {{"optim", {{"lr", 1e-3}}}};
  state.config_yaml = "optim:\n  lr: 0.001\n";
  torch::manual_seed(99);
  const std::string path = dir.file("ckpt_00000017.ckpt");
  SaveCheckpoint(path, *net, opt, state);
  const float next_random = torch::rand({1}).item<float>();

  const LoadedCheckpoint loaded = LoadCheckpoint(path);
  EXPECT_EQ(loaded.state.step, 17);
  EXPECT_DOUBLE_EQ(loaded.state.elapsed_s, 12.5);
  EXPECT_TRUE(loaded.state.has_best);
  EXPECT_EQ(loaded.state.config, state.config);
  EXPECT_EQ(loaded.state.config_yaml, state.config_yaml);
  EXPECT_EQ(loaded.spec.mean, net->spec().mean);
  EXPECT_EQ(loaded.spec.stdev, net->spec().stdev);

  auto other = SmallNet(2);
  torch::optim::Adam other_opt(other->parameters(), torch::optim::AdamOptions(1e-3));
  EXPECT_FALSE(SameParameters(*net, *other));
  torch::manual_seed(1234);
  RestoreCheckpoint(loaded, *other, other_opt, path);
  EXPECT_TRUE(SameParameters(*net, *other));
  EXPECT_EQ(torch::rand({1}).item<float>(), next_random);  // the RNG continues where it was saved
  // The optimizer state came along: one more step on both stays identical.
  Step(*net, opt);
  Step(*other, other_opt);
  EXPECT_TRUE(SameParameters(*net, *other));
}

TEST(Checkpoint, CorruptionAndTruncationAreDetected) {
  testing::TempDir dir;
  auto net = SmallNet(1);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  const std::string path = dir.file("c.ckpt");
  SaveCheckpoint(path, *net, opt, {});
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  ASSERT_GT(bytes.size(), 1000u);
  std::string flipped = bytes;
  flipped[bytes.size() / 2] = static_cast<char>(flipped[bytes.size() / 2] ^ 0x10);
  std::ofstream(dir.file("flipped.ckpt"), std::ios::binary) << flipped;
  std::ofstream(dir.file("short.ckpt"), std::ios::binary) << bytes.substr(0, bytes.size() - 100);
  for (const char* name : {"flipped.ckpt", "short.ckpt"}) {
    try {
      LoadCheckpoint(dir.file(name));
      FAIL() << name << " loaded";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(LoadCheckpoint(dir.file("missing.ckpt")), Error);
}

TEST(Checkpoint, EveryFlippedByteIsRefusedWithAMessage) {
  // Exhaustive: each byte of a small checkpoint (weights, Adam moments, RNG, state) inverted in
  // turn is refused with an ecml::Error naming the file, never restored.
  testing::TempDir dir;
  model::ModelSpec spec;
  spec.arch = "siamese";
  spec.tile_px = 8;
  spec.arch_options = {{"hidden", 2}, {"embed", 2}, {"layers", 1}};
  auto net = model::CreateEnergyNet(spec, torch::kCPU);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  const std::string path = dir.file("small.ckpt");
  SaveCheckpoint(path, *net, opt, {});
  const std::size_t size = std::filesystem::file_size(path);
  ASSERT_LT(size, 400000u);
  EXPECT_EQ(testing::CountRefusedByteFlips(path, dir.file("flipped.ckpt"),
                                           [](const std::string& p) { LoadCheckpoint(p); }),
            size);
}

}  // namespace
}  // namespace ecml::train
