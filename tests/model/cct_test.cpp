#include "ecml/model/cct.h"

#include "ecml/core/error.h"
#include "ecml/model/cnn_energy.h"
#include "ecml/model/energy_net.h"
#include "testing.h"

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "\"" << (text) << "\" lacks \"" << (part) << "\""

namespace ecml::model {
namespace {

int64_t CountParameters(torch::nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

TEST(Cct, DefaultIsCct2With307714Parameters) {
  torch::manual_seed(1);
  Cct cct;
  // Tokenizer 4*64*9 + 64*128*9, positional 256*128, 2 blocks of 99,200, norm, SeqPool, head.
  EXPECT_EQ(CountParameters(*cct), 307714);
  EXPECT_EQ(cct->options.sequence_length(), 256);
  EXPECT_EQ(cct->options.conv_widths(), (std::vector<int64_t>{64, 128}));
}

TEST(Cct, NamedVariantsMatchTheCctPaper) {
  EXPECT_EQ(CctOptionsFor("ecml-ct").num_layers(), 2);
  const auto c4 = CctOptionsFor("cct-4");
  EXPECT_EQ(c4.num_layers(), 4);
  EXPECT_EQ(c4.embed_dim(), 128);
  const auto c7 = CctOptionsFor("cct-7/3x1");
  EXPECT_EQ(c7.num_layers(), 7);
  EXPECT_EQ(c7.num_heads(), 4);
  EXPECT_EQ(c7.embed_dim(), 256);
  EXPECT_EQ(c7.conv_layers(), 1);
  EXPECT_DOUBLE_EQ(c7.mlp_ratio(), 2.0);
  EXPECT_EQ(c7.conv_stride(), 1);
  // Reference _cct(): a 7x7 tokenizer conv has stride 2 and padding 3.
  const auto c7x2 = CctOptionsFor("cct-7/7x2");
  EXPECT_EQ(c7x2.conv_stride(), 2);
  EXPECT_EQ(c7x2.conv_padding(), 3);
  EXPECT_EQ(c7x2.sequence_length(), 16);  // 64 -> conv 32 -> pool 16 -> conv 8 -> pool 4
  try {
    CctOptionsFor("cct-5");
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_CONTAINS(e.what(), "cct-5");
  }
  EXPECT_THROW(CctOptionsFor("vit"), Error);
}

TEST(Cct, ShapesForVariants) {
  torch::manual_seed(2);
  for (const std::string name : {"ecml-ct", "cct-4", "cct-7", "cct-7/3x1"}) {
    // cct-7/3x1 keeps 1,024 tokens at 64 px; a 32-px tile keeps the test fast.
    const int64_t size = name == "cct-7/3x1" ? 32 : 64;
    Cct cct(CctOptionsFor(name, 4, size));
    cct->eval();
    torch::NoGradGuard no_grad;
    auto y = cct->forward(torch::rand({2, 4, size, size}));
    EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2})) << name;
    EXPECT_TRUE(torch::isfinite(y).all().item<bool>()) << name;
  }
  // Two-channel lidar (occupancy + max height) and a 32-px tile.
  Cct small(CctOptionsFor("ecml-ct", 5, 32));
  EXPECT_EQ(small->options.sequence_length(), 64);
  EXPECT_EQ(small->forward(torch::rand({2, 5, 32, 32})).sizes(), (std::vector<int64_t>{2}));
  EXPECT_THROW(small->forward(torch::rand({2, 4, 32, 32})), c10::Error);
}

TEST(Cct, InitialisationFollowsTheReference) {
  torch::manual_seed(3);
  Cct cct;
  // Positional embedding ~ N(0, 0.2), linears ~ N(0, 0.02) with zero bias, LayerNorm 1/0.
  EXPECT_NEAR(cct->positional_embedding.std().item<double>(), 0.2, 0.01);
  auto* block = (*cct->blocks)[0]->as<CctEncoderLayer>();
  EXPECT_NEAR(block->linear1->weight.std().item<double>(), 0.02, 0.002);
  EXPECT_EQ(block->linear1->bias.abs().max().item<float>(), 0.0f);
  EXPECT_FALSE(block->self_attn->qkv->options.bias());
  EXPECT_TRUE(block->self_attn->proj->options.bias());
  EXPECT_EQ(cct->norm->weight.min().item<float>(), 1.0f);
  // Kaiming normal (fan_in, gain sqrt(2)) on the first conv: std = sqrt(2 / (4 * 9)).
  EXPECT_NEAR(cct->convs[0]->weight.std().item<double>(), std::sqrt(2.0 / 36.0), 0.02);
  EXPECT_FALSE(cct->convs[0]->options.bias());
  // Stochastic depth rises linearly from 0 to 0.1.
  EXPECT_DOUBLE_EQ((*cct->blocks)[0]->as<CctEncoderLayer>()->drop_path_p, 0.0);
  EXPECT_DOUBLE_EQ((*cct->blocks)[1]->as<CctEncoderLayer>()->drop_path_p, 0.1);
}

TEST(Cct, DropPathIsIdentityInEvalAndScaledInTraining) {
  torch::manual_seed(4);
  auto x = torch::ones({2000, 3});
  EXPECT_TRUE(DropPath(x, 0.25, false).equal(x));
  auto y = DropPath(x, 0.25, true);
  // Each row is either 0 or 1/0.75, with about a quarter dropped; the mean is kept.
  auto kept = (y.select(1, 0) > 0).to(torch::kFloat).mean().item<double>();
  EXPECT_NEAR(kept, 0.75, 0.04);
  EXPECT_NEAR(y.mean().item<double>(), 1.0, 0.06);
  EXPECT_TRUE(((y == 0) | ((y - 1.0 / 0.75).abs() < 1e-6)).all().item<bool>());
}

TEST(Cct, EvalIsDeterministicTrainingIsStochastic) {
  torch::manual_seed(5);
  Cct cct;
  auto x = torch::rand({2, 4, 64, 64});
  cct->eval();
  EXPECT_TRUE(torch::allclose(cct->forward(x), cct->forward(x)));
  cct->train();
  EXPECT_FALSE(torch::allclose(cct->forward(x), cct->forward(x)));  // attention dropout
}

TEST(CnnEnergy, ShapeAndScoreIsMeanOfFeatures) {
  torch::manual_seed(6);
  CnnEnergy cnn;
  EXPECT_EQ(cnn->options.down_widths(), (std::vector<int64_t>{32, 64, 128}));
  auto x = torch::rand({3, 4, 64, 64});
  auto y = cnn->forward(x);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{3}));
  // Reference: run the layers by hand and average over C, H, W.
  auto h = x;
  for (auto& conv : cnn->down) h = torch::relu(conv(h));
  EXPECT_EQ(h.sizes(), (std::vector<int64_t>{3, 128, 8, 8}));
  h = cnn->blocks->forward(h);
  EXPECT_TRUE(torch::allclose(y, h.mean({1, 2, 3}), 1e-5, 1e-6));
  EXPECT_EQ(cnn->blocks->size(), 6u);
}

TEST(CnnEnergy, WithoutTheFinalReluTheScoreIsTheLastBlocksLinearOutput) {
  torch::manual_seed(6);
  CnnEnergy with;  // the default keeps the final ReLU (shipped model files rely on it)
  torch::manual_seed(6);
  CnnEnergy without(CnnEnergyOptions().final_relu(false));
  auto x = torch::rand({4, 4, 64, 64});
  // Same weights; the two differ only after the last block.
  auto h = x;
  for (auto& conv : without->down) h = torch::relu(conv(h));
  for (std::size_t i = 0; i + 1 < without->blocks->size(); ++i) h = without->blocks[i]->as<CnnResBlock>()->forward(h);
  auto last = without->blocks[without->blocks->size() - 1]->as<CnnResBlock>();
  auto linear = h + last->conv2(torch::relu(last->conv1(h)));
  EXPECT_TRUE(torch::allclose(without->forward(x), linear.mean({1, 2, 3}), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(with->forward(x), torch::relu(linear).mean({1, 2, 3}), 1e-5, 1e-6));
  // With the ReLU the score is never negative.
  EXPECT_TRUE((with->forward(x) >= 0).all().item<bool>());
}

}  // namespace
}  // namespace ecml::model
