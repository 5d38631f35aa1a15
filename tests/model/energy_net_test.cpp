#include "ecml/model/energy_net.h"

#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/model/compute.h"
#include "ecml/model/window_tiles.h"
#include "testing.h"

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "\"" << (text) << "\" lacks \"" << (part) << "\""

namespace ecml::model {
namespace {

ModelSpec SpecWithStats(const std::string& arch, int lidar_channels = 1) {
  ModelSpec spec;
  spec.arch = arch;
  spec.bev_channels = {"occupancy", "max_height", "intensity", "density"};
  spec.bev_channels.resize(static_cast<size_t>(lidar_channels));
  for (int c = 0; c < lidar_channels + 3; ++c) {
    spec.mean.push_back(0.1f * static_cast<float>(c + 1));
    spec.stdev.push_back(0.2f + 0.05f * static_cast<float>(c));
  }
  return spec;
}

/// Top-left corners covering the window's corners and edges plus random interior ones.
torch::Tensor Corners(int64_t h, int64_t w, int64_t d, int64_t random_count, uint64_t seed) {
  std::vector<int64_t> xy = {0, 0, w - d, 0, 0, h - d, w - d, h - d, 0, (h - d) / 2, (w - d) / 2, 0, 1, 1, w - d - 1, h - d - 1};
  std::mt19937_64 rng(seed);
  for (int64_t i = 0; i < random_count; ++i) {
    xy.push_back(static_cast<int64_t>(rng() % static_cast<uint64_t>(w - d + 1)));
    xy.push_back(static_cast<int64_t>(rng() % static_cast<uint64_t>(h - d + 1)));
  }
  return torch::tensor(xy, torch::kLong).view({-1, 2});
}

TEST(CropTiles, MatchesSlicing) {
  auto window = torch::rand({3, 20, 30});
  auto tl = torch::tensor({0, 0, 22, 12, 5, 7}, torch::kLong).view({3, 2});
  auto tiles = CropTiles(window, tl, 8);
  ASSERT_EQ(tiles.sizes(), (std::vector<int64_t>{3, 3, 8, 8}));
  using torch::indexing::Slice;
  EXPECT_TRUE(tiles[1].equal(window.index({Slice(), Slice(12, 20), Slice(22, 30)})));
  EXPECT_TRUE(tiles[2].equal(window.index({Slice(), Slice(7, 15), Slice(5, 13)})));
  auto strided = CropTiles(window, tl.narrow(0, 2, 1), 4, 2);
  EXPECT_TRUE(strided[0].equal(window.index({Slice(), Slice(7, 15, 2), Slice(5, 13, 2)})));
  EXPECT_THROW(CropTiles(window, torch::tensor({23, 0}, torch::kLong).view({1, 2}), 8), c10::Error);
}

TEST(EnergyNet, NormalisationIsAppliedInsideScore) {
  torch::manual_seed(10);
  auto net = CreateEnergyNet(SpecWithStats("ecml-ct"), torch::kCPU);
  net->train(false);
  auto lidar = torch::rand({2, 1, 64, 64}), sat = torch::rand({2, 3, 64, 64});
  auto x = torch::cat({lidar, sat}, 1);
  auto mean = torch::tensor(net->spec().mean).view({1, 4, 1, 1});
  auto stdev = torch::tensor(net->spec().stdev).view({1, 4, 1, 1});
  EXPECT_TRUE(torch::allclose(net->Normalize(lidar, sat), (x - mean) / stdev));
  torch::NoGradGuard no_grad;
  auto expected = net->cct()->forward((x - mean) / stdev);
  EXPECT_TRUE(torch::allclose(net->Score(lidar, sat), expected, 1e-5, 1e-6));
  // Without statistics the input goes in unchanged, which scores differently.
  ModelSpec plain = net->spec();
  plain.mean.clear();
  plain.stdev.clear();
  net->set_spec(plain, "test");
  EXPECT_TRUE(torch::allclose(net->Score(lidar, sat), net->cct()->forward(x), 1e-5, 1e-6));
  EXPECT_GT((net->Score(lidar, sat) - expected).abs().max().item<float>(), 1e-4f);
  // A spec of another network, or an invalid one, is refused and the net keeps its own.
  ModelSpec other = net->spec();
  other.tile_px = 40;
  try {
    net->set_spec(other, "test spec");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("test spec: describes another network than this one (tile_px: 64 vs 40)"),
              std::string::npos)
        << e.what();
  }
  ModelSpec cold = net->spec();
  cold.temperature = 0;
  EXPECT_THROW(net->set_spec(cold, "test spec"), Error);
  EXPECT_EQ(net->spec().tile_px, 64);
  EXPECT_EQ(net->spec().temperature, 1.0);
}

TEST(EnergyNet, ScoreIsDifferentiable) {
  torch::manual_seed(11);
  auto net = CreateEnergyNet(SpecWithStats("ecml-ct"), torch::kCPU);
  auto s = net->Score(torch::rand({2, 1, 64, 64}), torch::rand({2, 3, 64, 64}));
  s.sum().backward();
  EXPECT_TRUE(net->cct()->convs[0]->weight.grad().defined());
  EXPECT_GT(net->cct()->convs[0]->weight.grad().abs().sum().item<float>(), 0.0f);
}

TEST(EnergyNet, ShiftInvariantParametersGetNoGradientFromASoftmax) {
  // In double precision the gradients that training zeroes are zero up to rounding, while every
  // other parameter learns; with the score itself as the loss (no softmax) only the pooling bias
  // stays blind.
  torch::manual_seed(12);
  auto net = CreateEnergyNet(SpecWithStats("ecml-ct"), torch::kCPU);
  net->module().to(torch::kFloat64);
  net->train(false);  // no dropout: the same function for every candidate
  const auto lidar = torch::rand({1, 1, 64, 64}, torch::kFloat64).expand({6, 1, 64, 64});
  const auto input = torch::cat({lidar, torch::rand({6, 3, 64, 64}, torch::kFloat64)}, 1);  // normalised pairs
  for (const bool softmax : {true, false}) {
    SCOPED_TRACE(softmax ? "softmax over candidates" : "raw score");
    net->module().zero_grad();
    const auto scores = net->cct()->forward(input);  // in double (Forward returns float)
    const auto loss = softmax ? -torch::log_softmax(scores, 0)[0] : scores[0];
    loss.backward();
    const auto invariant = net->ShiftInvariantParameters(softmax);
    EXPECT_EQ(invariant.size(), softmax ? 3u : 1u);
    for (const auto& p : net->parameters()) {
      bool listed = false;
      for (const auto& q : invariant) listed = listed || q.is_same(p);
      const double g = p.grad().abs().max().item<double>();
      if (listed) {
        EXPECT_LT(g, 1e-12) << "a listed parameter of " << p.numel() << " values learns";
      } else if (p.numel() > 1) {
        EXPECT_GT(g, 1e-9) << "an unlisted parameter of " << p.numel() << " values has no gradient";
      }
    }
  }
  EXPECT_TRUE(CreateEnergyNet(SpecWithStats("siamese"), torch::kCPU)->ShiftInvariantParameters(true).empty());
}

TEST(EnergyNet, ChunkedScoreEqualsOneForwardAndKeepsGradients) {
  torch::manual_seed(12);
  for (const char* arch : {"ecml-ct", "ecml-cnn"}) {
    auto net = CreateEnergyNet(SpecWithStats(arch), torch::kCPU);
    net->train(false);
    EXPECT_EQ(net->max_chunk(), EnergyNet::kCpuChunk);
    auto lidar = torch::rand({7, 1, 64, 64}), sat = torch::rand({7, 3, 64, 64});
    net->set_max_chunk(64);
    auto whole = net->Score(lidar, sat);
    net->set_max_chunk(3);  // chunks of 3, 3, 1
    auto chunked = net->Score(lidar, sat);
    ASSERT_EQ(chunked.sizes(), whole.sizes()) << arch;
    EXPECT_TRUE(torch::allclose(chunked, whole, 1e-4, 1e-5)) << arch;
    chunked.sum().backward();
    for (const auto& p : net->parameters()) ASSERT_TRUE(p.grad().defined()) << arch;
    // Mismatched batches stay an error naming the shapes, chunked or not.
    EXPECT_THROW(net->Score(lidar, torch::rand({6, 3, 64, 64})), c10::Error);
    EXPECT_THROW(net->set_max_chunk(0), Error);
  }
}

TEST(EnergyNet, UnknownArchAndOptionsAreErrors) {
  ModelSpec spec;
  spec.arch = "resnet-50";
  try {
    CreateEnergyNet(spec, torch::kCPU);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_CONTAINS(e.what(), "resnet-50");
  }
  spec.arch = "ecml-ct";
  spec.arch_options = {{"num_layer", 3}};
  try {
    CreateEnergyNet(spec, torch::kCPU);
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_CONTAINS(e.what(), "num_layer");
  }
  spec.arch_options = {{"num_layers", 3}, {"embed_dim", 64}, {"conv_channels", 32}};
  auto net = CreateEnergyNet(spec, torch::kCPU);
  EXPECT_EQ(net->cct()->blocks->size(), 3u);
  EXPECT_EQ(net->cct()->options.conv_widths(), (std::vector<int64_t>{32, 64}));
}

struct SplitCase {
  std::string arch;
  int lidar_channels;
  int64_t window_h, window_w;
};

class SplitFirstConv : public ::testing::TestWithParam<SplitCase> {};

TEST_P(SplitFirstConv, EqualsTheJointConv) {
  const auto& c = GetParam();
  torch::manual_seed(12);
  auto spec = SpecWithStats(c.arch, c.lidar_channels);
  auto net = CreateEnergyNet(spec, torch::kCPU);
  net->train(false);
  torch::NoGradGuard no_grad;
  EXPECT_FALSE(net->UsesSplitFirstConv());  // kAuto: joint for inference
  net->set_first_conv_mode(FirstConvMode::kSplit);
  ASSERT_TRUE(net->UsesSplitFirstConv());
  auto lidar = (torch::rand({c.lidar_channels, 64, 64}) > 0.7).to(torch::kFloat);
  auto window = torch::rand({3, c.window_h, c.window_w});
  auto tl = Corners(c.window_h, c.window_w, 64, 20, 99);
  auto split = net->ScoreWindow(lidar, window, tl, /*batch=*/7);
  auto joint = net->ScoreWindowJoint(lidar, window, tl, 64);
  // Brute force for one edge tile: crop by hand and Score.
  using torch::indexing::Slice;
  auto tile = window.index({Slice(), Slice(c.window_h - 64, c.window_h), Slice(c.window_w - 64, c.window_w)});
  auto one = net->Score(lidar.unsqueeze(0), tile.unsqueeze(0));
  ASSERT_EQ(split.sizes(), joint.sizes());
  EXPECT_LT((split - joint).abs().max().item<float>(), 1e-4f) << c.arch;
  EXPECT_LT((joint[3] - one[0]).abs().item<float>(), 1e-5f);
  // The scores are not all alike (the test would be vacuous otherwise).
  EXPECT_GT(joint.std().item<float>(), 1e-3f);
  net->set_first_conv_mode(FirstConvMode::kJoint);
  EXPECT_TRUE(net->ScoreWindow(lidar, window, tl, 7).equal(net->ScoreWindowJoint(lidar, window, tl, 7)));
}

INSTANTIATE_TEST_SUITE_P(Archs, SplitFirstConv,
                         ::testing::Values(SplitCase{"ecml-ct", 1, 96, 96}, SplitCase{"ecml-ct", 2, 70, 81},
                                           SplitCase{"cct-4/5x2", 1, 80, 66},
                                           SplitCase{"cct-2/7x2", 1, 77, 90}, SplitCase{"ecml-cnn", 1, 90, 75}));

TEST(SplitFirstConv, WindowConvAloneIsWrongOnlyOnTheTileBorder) {
  // Why ScoreWindow recomputes the border: cropping the window-wide conv matches the tile's own
  // (zero-padded) conv inside, but not on its 1-px border, where the window has real neighbours.
  torch::manual_seed(15);
  namespace F = torch::nn::functional;
  auto w = torch::randn({8, 3, 3, 3});
  auto window = torch::rand({3, 80, 80});
  auto window_conv = F::conv2d(window.unsqueeze(0), w, F::Conv2dFuncOptions().padding(1))[0];
  using torch::indexing::Slice;
  auto tile = window.index({Slice(), Slice(9, 73), Slice(5, 69)});
  auto own = F::conv2d(tile.unsqueeze(0), w, F::Conv2dFuncOptions().padding(1))[0];
  auto cropped = window_conv.index({Slice(), Slice(9, 73), Slice(5, 69)});
  auto inner = Slice(1, 63);
  EXPECT_LT((own.index({Slice(), inner, inner}) - cropped.index({Slice(), inner, inner})).abs().max().item<float>(), 1e-5f);
  EXPECT_GT((own.index({Slice(), 0}) - cropped.index({Slice(), 0})).abs().min().item<float>(), 0.0f);
  EXPECT_GT((own.index({Slice(), Slice(), 63}) - cropped.index({Slice(), Slice(), 63})).abs().max().item<float>(), 0.1f);
}

TEST(SplitFirstConv, GradientsEqualTheJointConv) {
  torch::manual_seed(13);
  auto net = CreateEnergyNet(SpecWithStats("ecml-ct"), torch::kCPU);
  net->train(false);  // no dropout, so both passes see the same function
  EXPECT_TRUE(net->UsesSplitFirstConv());  // kAuto: split when gradients are wanted in fp32
  auto lidar = torch::rand({1, 64, 64});
  auto window = torch::rand({3, 72, 72});
  auto tl = Corners(72, 72, 64, 6, 5);
  auto& w = net->cct()->convs[0]->weight;
  net->ScoreWindow(lidar, window, tl, 5).sum().backward();
  auto g_split = w.grad().clone();
  w.mutable_grad().zero_();
  net->ScoreWindowJoint(lidar, window, tl, 5).sum().backward();
  const float scale = w.grad().abs().max().item<float>();
  EXPECT_GT(scale, 0.0f);
  EXPECT_LT((g_split - w.grad()).abs().max().item<float>(), 1e-4f * std::max(1.0f, scale));
}

/// Skips a bf16 accuracy test where LibTorch emulates bf16 without oneDNN's fp32 accumulation:
/// on an AVX2-only CPU (AMD EPYC, family 23) its fallback GEMM accumulates in bf16 (scores
/// correlated 0.88 with fp32, gradients 0.19); ecml runs fp32 there (model::Bf16WhereNative).
#define ECML_SKIP_UNLESS_BF16_IS_SOUND()                                                              \
  if (!Bf16IsNative(torch::kCPU) && ThisCpu().isa != "avx512")                                     \
  GTEST_SKIP() << "bf16 is emulated with bf16 accumulation on this CPU (" << ThisCpu().Describe() \
               << "); ecml runs fp32 here"

TEST(EnergyNet, Bf16StaysCloseToFp32) {
  ECML_SKIP_UNLESS_BF16_IS_SOUND();
  torch::manual_seed(14);
  for (const std::string arch : {"ecml-ct", "ecml-cnn"}) {
    auto net = CreateEnergyNet(SpecWithStats(arch), torch::kCPU);
    net->train(false);
    torch::NoGradGuard no_grad;
    auto lidar = (torch::rand({1, 64, 64}) > 0.7).to(torch::kFloat);
    auto window = torch::rand({3, 96, 96});
    auto tl = Corners(96, 96, 64, 24, 7);
    auto fp32 = net->ScoreWindowJoint(lidar, window, tl, 64);
    net->set_precision(Precision::kBFloat16);
    net->set_first_conv_mode(FirstConvMode::kSplit);
    auto bf16 = net->ScoreWindowJoint(lidar, window, tl, 64);
    auto bf16_split = net->ScoreWindow(lidar, window, tl, 64);
    net->set_precision(Precision::kFloat32);
    EXPECT_EQ(bf16.scalar_type(), torch::kFloat);
    // Normalised error against the fp32 reference (as ggml's backend tests): relative to the spread.
    const float spread = (fp32.max() - fp32.min()).item<float>();
    ASSERT_GT(spread, 1e-4f) << arch;
    for (const auto& low : {bf16, bf16_split}) {
      EXPECT_FALSE(low.equal(fp32)) << arch << ": bf16 changed nothing (autocast off?)";
      EXPECT_LT((low - fp32).abs().max().item<float>(), 0.1f * spread) << arch;
      auto corr = torch::corrcoef(torch::stack({low, fp32}))[0][1].item<float>();
      EXPECT_GT(corr, 0.99f) << arch;
    }
    // Autocast is scoped: fp32 afterwards is bit-identical to before.
    EXPECT_TRUE(net->ScoreWindowJoint(lidar, window, tl, 64).equal(fp32));
  }
}

}  // namespace
}  // namespace ecml::model

namespace ecml::model {
namespace {

TEST(EnergyNet, Bf16GradientsPointLikeFp32) {
  // Training under bf16 autocast: the weight gradients of a softmax loss over candidates keep
  // the fp32 direction (cosine similarity over all parameters).
  ECML_SKIP_UNLESS_BF16_IS_SOUND();
  torch::manual_seed(16);
  auto net = CreateEnergyNet(SpecWithStats("ecml-ct"), torch::kCPU);
  net->train(false);  // deterministic passes
  auto lidar = (torch::rand({1, 64, 64}) > 0.7).to(torch::kFloat);
  auto window = torch::rand({3, 72, 72});
  auto tl = Corners(72, 72, 64, 16, 3);
  auto grads = [&](Precision precision) {
    net->set_precision(precision);
    for (auto& p : net->parameters()) p.mutable_grad() = torch::Tensor();
    (-net->ScoreWindow(lidar, window, tl, 32).log_softmax(0)[0]).backward();
    std::vector<torch::Tensor> g;
    for (auto& p : net->parameters()) g.push_back(p.grad().flatten().clone());
    return torch::cat(g);
  };
  const auto fp32 = grads(Precision::kFloat32), bf16 = grads(Precision::kBFloat16);
  net->set_precision(Precision::kFloat32);
  const float cosine = torch::cosine_similarity(fp32, bf16, 0).item<float>();
  // Measured 0.96 at init, where the loss is a small difference of near-equal candidate scores.
  EXPECT_GT(cosine, 0.9f);
  EXPECT_LT(cosine, 1.0f - 1e-7f);  // bf16 did change something
}

}  // namespace
}  // namespace ecml::model
