#include "ecml/model/energy_net.h"

#include "testing.h"

namespace ecml::model {
namespace {

/// Sanity check that the model can learn at all: on a tiny synthetic batch where the lidar is a
/// function of the satellite tile, a few dozen Adam steps of a contrastive loss (each BEV against
/// all tiles of the batch, softmax, cross-entropy to its own) rank the true pair above the others.
void TrainAndCheck(const std::string& arch, const nlohmann::json& arch_options) {
  torch::manual_seed(30);
  ModelSpec spec;
  spec.arch = arch;
  spec.arch_options = arch_options;
  spec.tile_px = 32;
  auto net = CreateEnergyNet(spec, torch::kCPU);
  const int64_t b = 6, d = 32;
  auto sat = torch::rand({b, 3, d, d});
  // "Buildings": lidar occupancy where the tile is dark-red-ish, smoothed into blobs.
  auto blobs = torch::nn::functional::avg_pool2d(sat, torch::nn::functional::AvgPool2dFuncOptions(5).stride(1).padding(2));
  sat = blobs;
  auto lidar = (blobs.select(1, 0) > blobs.select(1, 1)).to(torch::kFloat).unsqueeze(1);
  // All pairs: lidar i with sat j, score matrix [b, b].
  auto li = torch::arange(b).repeat_interleave(b), sj = torch::arange(b).repeat({b});
  auto all_scores = [&] { return net->Score(lidar.index({li}), sat.index({sj})).view({b, b}); };
  auto margin = [&] {
    torch::NoGradGuard no_grad;
    net->train(false);
    auto s = all_scores();
    net->train(true);
    auto off = s.masked_fill(torch::eye(b, torch::kBool), -1e9);
    return (s.diagonal() - std::get<0>(off.max(1))).min().item<float>();
  };
  const float before = margin();
  torch::optim::Adam adam(net->parameters(), torch::optim::AdamOptions(1e-3));
  net->train(true);
  for (int step = 0; step < 40; ++step) {
    adam.zero_grad();
    auto loss = torch::nn::functional::cross_entropy(all_scores(), torch::arange(b));
    ASSERT_TRUE(torch::isfinite(loss).item<bool>());
    loss.backward();
    adam.step();
  }
  const float after = margin();
  EXPECT_LT(before, 0.0f) << arch << ": already separated before training";
  EXPECT_GT(after, 0.0f) << arch << ": true pair not above every shuffled pair after training";
}

TEST(Overfit, CctLearnsATinyBatch) {
  TrainAndCheck("ecml-ct", {{"embed_dim", 32}, {"conv_channels", 16}});
}

TEST(Overfit, CnnLearnsATinyBatch) {
  TrainAndCheck("ecml-cnn", {{"base_channels", 8}, {"num_blocks", 2}});
}

}  // namespace
}  // namespace ecml::model
