#include "ecml/train/expected_tile_loss.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "ecml/train/augment.h"

namespace ecml::train {
namespace {

/// A tiny CCT on 16-px tiles, with dropout and stochastic depth on (training mode).
std::shared_ptr<model::EnergyNet> TinyNet(double dropout) {
  model::ModelSpec spec;
  spec.arch = "ecml-ct";
  spec.tile_px = 16;
  spec.arch_options = {{"embed_dim", 16}, {"conv_channels", 8}, {"num_layers", 1},
                       {"attention_dropout", dropout}, {"stochastic_depth", dropout}, {"dropout", dropout}};
  spec.mean = {0.1f, 0.4f, 0.4f, 0.4f};
  spec.stdev = {0.3f, 0.2f, 0.2f, 0.2f};
  torch::manual_seed(3);
  return model::CreateEnergyNet(spec, torch::kCPU);
}

Example RandomExample(int radius, int random) {
  torch::manual_seed(11);
  Example ex;
  ex.dense_radius_px = radius;
  ex.lidar = (torch::rand({1, 16, 16}) > 0.8).to(torch::kFloat32);
  ex.window = torch::rand({3, 16 + 2 * radius, 16 + 2 * radius});
  ex.random_tiles = torch::rand({random, 3, 16, 16});
  return ex;
}

/// Full autograd over all candidates at once (the reference): dense via ScoreWindow, random via Score.
std::vector<torch::Tensor> ReferenceGradient(model::EnergyNet& net, const Example& ex, double* loss_out,
                                             Loss loss_name) {
  const int side = 2 * ex.dense_radius_px + 1;
  auto xs = torch::arange(side, torch::kInt64).repeat({side});
  auto ys = torch::arange(side, torch::kInt64).repeat_interleave(side);
  auto tl = torch::stack({xs, ys}, 1);
  for (auto& p : net.parameters()) p.mutable_grad() = torch::Tensor();
  auto dense = net.ScoreWindow(ex.lidar, ex.window, tl, side * side);
  auto rnd = net.Score(ex.lidar.unsqueeze(0).expand({ex.random_tiles.size(0), -1, -1, -1}), ex.random_tiles);
  auto scores = torch::cat({dense, rnd});
  // Written out here, independently of Objective().
  const int64_t t = ex.dense_radius_px * (side + 1);
  torch::Tensor loss;
  if (loss_name == Loss::kCe) {
    loss = -torch::log_softmax(scores, 0)[t];
  } else if (loss_name == Loss::kBce) {  // -log sigmoid(s_true) and the mean of -log(1 - sigmoid(s_other))
    const auto others = torch::cat({scores.slice(0, 0, t), scores.slice(0, t + 1)});
    loss = 0.5 * (-torch::log_sigmoid(scores[t]) - torch::log_sigmoid(-others).mean());
  } else {
    loss = TileLoss(PredictedTile(ex, torch::softmax(scores, 0)), ex.true_tile(), loss_name);
  }
  loss.backward();
  *loss_out = loss.item<double>();
  std::vector<torch::Tensor> grads;
  for (auto& p : net.parameters()) grads.push_back(p.grad().clone());
  return grads;
}

// Both ways AccumulateExampleGradient may take: one graph for all candidates (graph_pairs at
// least their number) and the two chunked passes (graph_pairs 0).
void ExpectGradientsMatch(model::EnergyNet& net, const Example& ex, int chunk, Loss loss = Loss::kL1) {
  auto generator = at::detail::getDefaultCPUGenerator();
  const torch::Tensor state = generator.get_state();
  double ref_loss = 0;
  const auto ref = ReferenceGradient(net, ex, &ref_loss, loss);
  for (const int graph_pairs : {0, ex.candidates()}) {
    SCOPED_TRACE(graph_pairs == 0 ? "two passes" : "one graph");
    generator.set_state(state);
    for (auto& p : net.parameters()) p.mutable_grad() = torch::Tensor();
    const ExampleLoss got = AccumulateExampleGradient(net, ex, {loss, chunk, false, graph_pairs}, 1.0);
    EXPECT_NEAR(got.loss, ref_loss, 1e-6);
    EXPECT_EQ(got.pairs, ex.candidates());
    const auto params = net.parameters();
    double max_ref = 0, max_diff = 0;
    for (std::size_t i = 0; i < params.size(); ++i) {
      ASSERT_TRUE(params[i].grad().defined()) << "parameter " << i << " got no gradient";
      max_ref = std::max(max_ref, ref[i].abs().max().item<double>());
      max_diff = std::max(max_diff, (params[i].grad() - ref[i]).abs().max().item<double>());
    }
    EXPECT_GT(max_ref, 0.0);
    EXPECT_LT(max_diff, 1e-5 * std::max(1.0, max_ref)) << "max |grad| " << max_ref;
  }
}

TEST(ExpectedTileLoss, PredictedTileIsTheBetaWeightedSumOfTiles) {
  const Example ex = RandomExample(3, 5);
  const int n = ex.candidates();
  auto beta = torch::softmax(torch::randn({n}), 0);
  torch::Tensor expected = torch::zeros({3, 16, 16});
  int i = 0;
  for (int dy = 0; dy < 7; ++dy)
    for (int dx = 0; dx < 7; ++dx, ++i)
      expected += beta[i] * ex.window.slice(1, dy, dy + 16).slice(2, dx, dx + 16);
  for (int k = 0; k < 5; ++k, ++i) expected += beta[i] * ex.random_tiles[k];
  EXPECT_TRUE(torch::allclose(PredictedTile(ex, beta), expected, 1e-5, 1e-6));
  // The true tile is the centre of the window.
  EXPECT_TRUE(torch::equal(ex.true_tile(), ex.window.slice(1, 3, 19).slice(2, 3, 19)));
}

TEST(ExpectedTileLoss, ChunkedTwoPassGradientEqualsFullAutogradInEvalMode) {
  auto net = TinyNet(0.0);
  net->train(false);
  ExpectGradientsMatch(*net, RandomExample(3, 6), /*chunk=*/7);
}

TEST(ExpectedTileLoss, CrossEntropyTwoPassGradientEqualsFullAutograd) {
  auto net = TinyNet(0.0);
  net->train(false);
  const Example ex = RandomExample(3, 6);
  EXPECT_EQ(TrueCandidateIndex(ex), 24);  // centre of the 7 x 7 grid
  ExpectGradientsMatch(*net, ex, /*chunk=*/7, Loss::kCe);
  // The objective is -log beta_true, and it is what ExampleLossValue reports.
  const auto scores = ScoreCandidates(*net, ex, 7);
  const double expected = -torch::log_softmax(scores, 0)[24].item<double>();
  EXPECT_NEAR(ExampleLossValue(*net, ex, {Loss::kCe, 7, false}), expected, 1e-5);
}

TEST(ExpectedTileLoss, BinaryCrossEntropyTwoPassGradientEqualsFullAutograd) {
  auto net = TinyNet(0.0);
  net->train(false);
  ExpectGradientsMatch(*net, RandomExample(2, 9), /*chunk=*/5, Loss::kBce);
  // The classifier's objective falls as the true pair's logit rises above the others'.
  const Example ex = RandomExample(1, 3);
  const auto low = torch::tensor({0.f, 0.f, 0.f, 0.f, -2.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f, 0.f});
  const auto high = torch::tensor({-3.f, -3.f, -3.f, -3.f, 4.f, -3.f, -3.f, -3.f, -3.f, -3.f, -3.f, -3.f});
  EXPECT_GT(Objective(ex, low, Loss::kBce, nullptr).item<double>(), Objective(ex, high, Loss::kBce, nullptr).item<double>() + 1.0);
}

TEST(ExpectedTileLoss, TwoPassGradientKeepsTheDropoutMasks) {
  auto net = TinyNet(0.3);
  net->train(true);
  // One chunk holding every candidate: the reference makes the same calls in the same order.
  const Example ex = RandomExample(2, 4);
  ExpectGradientsMatch(*net, ex, ex.candidates());
}

TEST(ExpectedTileLoss, Bf16StaysCloseToFloat32) {
  auto net = TinyNet(0.0);
  net->train(false);
  const Example ex = RandomExample(3, 6);
  const double fp32 = ExampleLossValue(*net, ex, {Loss::kL1, 16, false});
  const double bf16 = ExampleLossValue(*net, ex, {Loss::kL1, 16, true});
  EXPECT_NEAR(bf16, fp32, 0.02 * std::max(1e-3, fp32));
}

TEST(ExpectedTileLoss, CandidatesOffTheMapTakeNoPartInAnyLoss) {
  Example ex = RandomExample(3, 5);
  const int side = 7, t = 3 * side + 3;
  // The left two columns of the dense grid are off the map.
  ex.dense_valid = torch::ones({side * side}, torch::kBool);
  for (int y = 0; y < side; ++y)
    for (int x = 0; x < 2; ++x) ex.dense_valid[y * side + x] = false;
  const torch::Tensor mask = ex.candidate_mask();
  ASSERT_EQ(mask.size(0), ex.candidates());
  EXPECT_EQ(mask.sum().item<int64_t>(), ex.candidates() - 2 * side);
  torch::manual_seed(5);
  const torch::Tensor scores = torch::randn({ex.candidates()});
  // Whatever the masked candidates score, no loss changes, and none of them gets a gradient.
  const torch::Tensor wild = scores.masked_fill(mask.logical_not(), 1e4);
  for (const Loss loss : {Loss::kCe, Loss::kL1, Loss::kSmoothL1, Loss::kBce}) {
    const double a = Objective(ex, scores, loss, nullptr).item<double>();
    const torch::Tensor s = wild.clone().requires_grad_(true);
    const torch::Tensor b = Objective(ex, s, loss, nullptr);
    b.backward();
    EXPECT_NEAR(a, b.item<double>(), 1e-6) << NameOf(loss);
    EXPECT_TRUE(std::isfinite(a)) << NameOf(loss);
    EXPECT_EQ(s.grad().masked_select(mask.logical_not()).abs().max().item<double>(), 0.0) << NameOf(loss);
    EXPECT_TRUE(torch::isfinite(s.grad()).all().item<bool>()) << NameOf(loss);
  }
  // The cross-entropy is the one over the valid candidates alone.
  const torch::Tensor valid_scores = scores.masked_select(mask);
  const int64_t t_valid = mask.slice(0, 0, t).sum().item<int64_t>();
  EXPECT_NEAR(Objective(ex, scores, Loss::kCe, nullptr).item<double>(),
              -torch::log_softmax(valid_scores, 0)[t_valid].item<double>(), 1e-6);
  // Without a mask the masked-out candidates would count.
  Example unmasked = ex;
  unmasked.dense_valid = torch::Tensor();
  EXPECT_GT(std::abs(Objective(unmasked, wild, Loss::kCe, nullptr).item<double>() -
                     Objective(ex, wild, Loss::kCe, nullptr).item<double>()), 1.0);
}

TEST(JointTransform, KeepsTheTrueTileAtTheWindowCentre) {
  const Example ex = RandomExample(4, 1);
  for (int k = 0; k < 4; ++k)
    for (bool flip : {false, true}) {
      const JointTransform t{k, flip};
      Example moved = ex;
      moved.window = t.Apply(ex.window);
      EXPECT_TRUE(torch::equal(moved.true_tile(), t.Apply(ex.true_tile()))) << k << " " << flip;
    }
  // Four quarter turns are the identity; a flip twice too.
  EXPECT_TRUE(torch::equal(JointTransform{1, false}.Apply(JointTransform{3, false}.Apply(ex.window)), ex.window));
  EXPECT_TRUE(torch::equal(JointTransform{0, true}.Apply(JointTransform{0, true}.Apply(ex.window)), ex.window));
  EXPECT_FALSE(torch::equal(JointTransform{1, false}.Apply(ex.window), ex.window));
}

TEST(ColourJitter, StaysInRangeAndIdentityIsExact) {
  auto rgb = torch::rand({3, 8, 8});
  EXPECT_TRUE(torch::allclose(ColourJitter{}.Apply(rgb, 0.5), rgb));
  const auto out = ColourJitter{0.3, 1.5, 1.4}.Apply(rgb, 0.5);
  EXPECT_GE(out.min().item<float>(), 0.0f);
  EXPECT_LE(out.max().item<float>(), 1.0f);
  EXPECT_FALSE(torch::allclose(out, rgb));
}

}  // namespace
}  // namespace ecml::train
