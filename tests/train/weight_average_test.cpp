/// The weight average: its arithmetic (warm-up decay, then the configured one) and its round trip
/// through a checkpoint.
#include "ecml/train/weight_average.h"

#include <gtest/gtest.h>

#include "ecml/core/error.h"
#include "ecml/model/model_spec.h"
#include "ecml/train/checkpoint.h"
#include "testing.h"

namespace ecml::train {
namespace {

model::ModelSpec SmallSpec() {
  model::ModelSpec spec;
  spec.arch = "siamese";
  spec.tile_px = 16;
  spec.arch_options = {{"hidden", 8}, {"embed", 4}, {"layers", 2}};
  spec.mean = {0.2f, 0.4f, 0.45f, 0.5f};
  spec.stdev = {0.3f, 0.25f, 0.2f, 0.22f};
  return spec;
}

void Fill(model::EnergyNet& net, float value) {
  torch::NoGradGuard no_grad;
  for (torch::Tensor& t : WeightTensors(net))
    if (t.is_floating_point()) t.fill_(value);
}

TEST(WeightAverage, FollowsTheWeightsWithAWarmUpDecay) {
  auto net = model::CreateEnergyNet(SmallSpec(), torch::kCPU);
  Fill(*net, 1.0f);
  WeightAverage average(*net, 0.5);
  EXPECT_EQ(average.updates(), 0);
  EXPECT_DOUBLE_EQ(average.CurrentDecay(), 0.1);  // (1 + 0) / (10 + 0)
  Fill(*net, 3.0f);
  average.Update(*net);  // 0.1 * 1 + 0.9 * 3 = 2.8
  for (const torch::Tensor& t : WeightTensors(average.net()))
    if (t.is_floating_point()) {
      EXPECT_NEAR(t.mean().item<double>(), 2.8, 1e-6);
    }
  // The warm-up (1 + n) / (10 + n) grows past the configured 0.5 after n = 8 updates.
  for (int i = 1; i < 9; ++i) average.Update(*net);
  EXPECT_DOUBLE_EQ(average.CurrentDecay(), 0.5);
  Fill(*net, 0.0f);
  const double before = average.net().parameters()[0].mean().item<double>();
  average.Update(*net);
  EXPECT_NEAR(average.net().parameters()[0].mean().item<double>(), 0.5 * before, 1e-6);
  EXPECT_EQ(average.updates(), 10);
  // The trained net's own weights are untouched.
  EXPECT_EQ(net->parameters()[0].abs().max().item<double>(), 0.0);
  EXPECT_THROW(WeightAverage(*net, 1.0), Error);
}

TEST(WeightAverage, TravelsInACheckpointAndOldCheckpointsHaveNone) {
  testing::TempDir dir;
  auto net = model::CreateEnergyNet(SmallSpec(), torch::kCPU);
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  WeightAverage average(*net, 0.9);
  Fill(*net, 2.0f);
  average.Update(*net);
  average.Update(*net);
  CheckpointState state;
  state.step = 2;
  SaveCheckpoint(dir.file("with.ckpt"), *net, adam, state, &average);
  SaveCheckpoint(dir.file("without.ckpt"), *net, adam, state);
  const LoadedCheckpoint with = LoadCheckpoint(dir.file("with.ckpt"));
  const LoadedCheckpoint without = LoadCheckpoint(dir.file("without.ckpt"));
  EXPECT_EQ(with.average_updates, 2);
  EXPECT_FALSE(with.average_bytes.empty());
  EXPECT_TRUE(without.average_bytes.empty());
  auto other = model::CreateEnergyNet(SmallSpec(), torch::kCPU);
  WeightAverage restored(*other, 0.9);
  restored.Restore(with.average_bytes, with.average_updates, dir.file("with.ckpt"));
  EXPECT_EQ(restored.updates(), 2);
  const auto a = WeightTensors(average.net()), b = WeightTensors(restored.net());
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_TRUE(torch::equal(a[i], b[i])) << "tensor " << i;
}

}  // namespace
}  // namespace ecml::train
