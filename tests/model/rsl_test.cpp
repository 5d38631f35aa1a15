/// RSL (the paper's RSL-Net baseline): the dense NCC against a direct per-window computation,
/// dense scores against pair scores, the generator's shapes and gradients, and the model file.
#include "ecml/model/rsl.h"

#include <algorithm>
#include <cmath>

#include "ecml/model/energy_net.h"
#include "ecml/model/model_file.h"
#include "testing.h"

namespace ecml::model {
namespace {

using torch::indexing::Slice;

ModelSpec RslSpec(int tile_px = 16) {
  ModelSpec spec;
  spec.arch = "rsl";
  spec.tile_px = tile_px;
  spec.arch_options = {{"base_channels", 4}, {"levels", 2}};
  spec.mean = {0.2f, 0.4f, 0.45f, 0.5f};
  spec.stdev = {0.3f, 0.25f, 0.2f, 0.22f};
  return spec;
}

/// NCC of template t with the window of `image` at top-left (x, y), directly; the window's norm
/// floored at 0.01 sqrt(n) as NccAllPositions does (a flat window scores about 0).
double DirectNcc(const torch::Tensor& image, const torch::Tensor& t, int64_t x, int64_t y) {
  auto w = image.index({Slice(), Slice(y, y + t.size(1)), Slice(x, x + t.size(2))}).to(torch::kDouble);
  auto k = t.to(torch::kDouble);
  w = w - w.mean();
  k = k - k.mean();
  const double floor = 0.01 * std::sqrt(static_cast<double>(w.numel()));
  return ((w * k).sum() / (std::max(w.norm().item<double>(), floor) * k.norm())).item<double>();
}

TEST(NccAllPositions, EqualsTheDirectNormalisedCorrelationOfEveryWindow) {
  torch::manual_seed(11);
  auto image = torch::rand({2, 23, 31});
  auto templates = torch::rand({3, 2, 8, 10});
  auto ncc = NccAllPositions(image, templates);
  ASSERT_EQ(ncc.sizes(), (std::vector<int64_t>{3, 16, 22}));
  double worst = 0;
  for (int64_t t = 0; t < 3; ++t)
    for (int64_t y = 0; y < 16; y += 3)
      for (int64_t x = 0; x < 22; x += 5)
        worst = std::max(worst, std::abs(ncc[t][y][x].item<double>() - DirectNcc(image, templates[t], x, y)));
  EXPECT_LT(worst, 1e-4);
  // A template cut from the image finds itself with NCC 1, and nowhere else is as good.
  auto own = image.index({Slice(), Slice(5, 13), Slice(9, 19)}).unsqueeze(0);
  auto self = NccAllPositions(image, own)[0];
  EXPECT_NEAR(self[5][9].item<double>(), 1.0, 1e-4);
  EXPECT_EQ(self.argmax().item<int64_t>(), 5 * self.size(1) + 9);
}

TEST(NccAllPositions, AFlatWindowOrAnEmptyTemplateScoresAboutZero) {
  auto image = torch::full({1, 20, 20}, 0.3);
  image.index_put_({0, Slice(0, 10), Slice()}, torch::rand({10, 20}));  // textured top, flat bottom
  auto templates = torch::rand({1, 1, 8, 8});
  auto ncc = NccAllPositions(image, templates)[0];
  EXPECT_LT(ncc.index({Slice(10, 13), Slice()}).abs().max().item<double>(), 1e-3);  // windows in the flat half
  auto empty = NccAllPositions(image, torch::zeros({1, 1, 8, 8}))[0];
  EXPECT_LT(empty.abs().max().item<double>(), 1e-3);
  EXPECT_TRUE(torch::isfinite(ncc).all().item<bool>());
}

TEST(Rsl, GeneratesABevOfTheMapsSizeForAnySize) {
  torch::manual_seed(12);
  Rsl rsl(RslOptions().base_channels(4).levels(3));
  torch::NoGradGuard no_grad;
  for (auto [h, w] : {std::pair<int64_t, int64_t>{64, 64}, {70, 93}, {9, 17}}) {
    auto g = rsl->Generate(torch::randn({2, 3, h, w}));
    ASSERT_EQ(g.sizes(), (std::vector<int64_t>{2, 1, h, w}));
    EXPECT_GT(g.min().item<float>(), 0.0f);
    EXPECT_LT(g.max().item<float>(), 1.0f);
  }
}

TEST(Rsl, DenseScoresAreThePairScoresAtEveryTile) {
  torch::manual_seed(13);
  auto net = CreateEnergyNet(RslSpec(), torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(net->dense());
  EXPECT_TRUE(net->generative());
  // On a tile-sized map the dense volume has one position: the pair score.
  auto lidar = (torch::rand({1, 16, 16}) > 0.7).to(torch::kFloat), tile = torch::rand({3, 16, 16});
  const double pair = net->Score(lidar.unsqueeze(0), tile.unsqueeze(0)).item<double>();
  auto dense = net->ScoreAllPositions(lidar.unsqueeze(0), net->MapFeatures(tile));
  ASSERT_EQ(dense.sizes(), (std::vector<int64_t>{1, 1, 1}));
  EXPECT_NEAR(dense.item<double>(), pair, 1e-3 * (1 + std::abs(pair)));
  // On a larger window each position scores the generated BEV under that tile (generated once
  // for the whole window, so the tile sees its neighbourhood; the pair path sees the tile alone).
  auto window = torch::rand({3, 40, 48});
  auto generated = net->MapFeatures(window);
  auto volume = net->ScoreAllPositions(lidar.unsqueeze(0), generated)[0];
  ASSERT_EQ(volume.sizes(), (std::vector<int64_t>{25, 33}));
  auto normalised = net->NormalizeLidar(lidar.unsqueeze(0))[0];
  for (auto [x, y] : {std::pair<int64_t, int64_t>{0, 0}, {32, 24}, {7, 3}}) {
    const double direct = 10.0 * DirectNcc(generated, normalised, x, y);
    EXPECT_NEAR(volume[y][x].item<double>(), direct, 1e-3) << x << ", " << y;
  }
  auto top_left = torch::tensor({32, 24, 7, 3}, torch::kLong).view({2, 2});
  auto scores = net->ScoreWindow(lidar, window, top_left);
  EXPECT_FLOAT_EQ(scores[0].item<float>(), volume[24][32].item<float>());
  EXPECT_FLOAT_EQ(scores[1].item<float>(), volume[3][7].item<float>());
}

TEST(Rsl, TheGeneratorLossReachesEveryLayerAndTheModelFileRoundTrips) {
  torch::manual_seed(14);
  auto net = CreateEnergyNet(RslSpec(), torch::kCPU);
  auto window = torch::rand({3, 32, 32});
  auto target = (torch::rand({1, 32, 32}) > 0.8).to(torch::kFloat);
  torch::l1_loss(net->MapFeatures(window).unsqueeze(0), target.unsqueeze(0)).backward();
  for (const auto& p : net->parameters()) {
    ASSERT_TRUE(p.grad().defined());
    EXPECT_GT(p.grad().abs().sum().item<double>(), 0.0);
  }
  testing::TempDir dir;
  net->train(false);
  SaveModelFile(dir.file("r.ecml"), *net);
  auto back = LoadModelFile(dir.file("r.ecml"), torch::kCPU);
  EXPECT_EQ(back->spec().arch, "rsl");
  torch::NoGradGuard no_grad;
  auto lidar = torch::rand({2, 1, 16, 16}), tile = torch::rand({2, 3, 16, 16});
  EXPECT_TRUE(torch::equal(net->Score(lidar, tile), back->Score(lidar, tile)));
  ModelSpec bad = RslSpec();
  bad.arch_options = {{"levels", 9}};
  EXPECT_THROW(CreateEnergyNet(bad, torch::kCPU), Error);
}

}  // namespace
}  // namespace ecml::model
