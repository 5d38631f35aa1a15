#include "ecml/model/fast_softmax.h"

#include <cmath>
#include <limits>

#include "testing.h"

namespace ecml::model {
namespace {

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kDouble) - b.to(torch::kDouble)).abs().max().item<double>();
}

// Row lengths with and without a tail past the 16-lane blocks, one shorter than a block, and
// the CCT's 256; scores spread as attention logits are, and much wider.
TEST(FastSoftmax, MatchesLibTorchInFp32) {
  torch::manual_seed(3);
  for (int64_t n : {1, 5, 16, 37, 256, 1000})
    for (double spread : {1.0, 8.0, 60.0}) {
      const torch::Tensor x = torch::randn({3, 7, n}) * spread;
      const torch::Tensor y = SoftmaxLastDim(x);
      ASSERT_EQ(y.sizes(), x.sizes());
      ASSERT_EQ(y.scalar_type(), torch::kFloat);
      EXPECT_LT(MaxAbsDiff(y, x.softmax(-1)), 2e-6) << "n " << n << " spread " << spread;
      EXPECT_LT(MaxAbsDiff(y.sum(-1), torch::ones({3, 7})), 2e-5) << "n " << n;
    }
}

TEST(FastSoftmax, MatchesLibTorchInBf16WithinOneRounding) {
  torch::manual_seed(4);
  const torch::Tensor x = (torch::randn({4, 2, 256, 256}) * 4).to(torch::kBFloat16);
  const torch::Tensor y = SoftmaxLastDim(x);
  ASSERT_EQ(y.scalar_type(), torch::kBFloat16);
  // Both round an fp32 softmax of the same bf16 inputs to bf16: at most one bf16 step apart,
  // which is 2^-8 relative (values here are below 1).
  const torch::Tensor ref = x.softmax(-1).to(torch::kFloat), ours = y.to(torch::kFloat);
  const torch::Tensor step = ref.abs().clamp_min(1e-30) * (1.0 / 128);
  EXPECT_TRUE(((ours - ref).abs() <= step).all().item<bool>());
  // And the rows still sum to 1 within bf16's rounding of each term.
  EXPECT_LT(MaxAbsDiff(ours.sum(-1), torch::ones({4, 2, 256})), 0.02);
}

// Rows are split between intra-op threads; each row is computed the same way by any of them.
TEST(FastSoftmax, ThreadsGiveTheSameBits) {
  torch::manual_seed(7);
  const torch::Tensor x = (torch::randn({8, 2, 256, 256}) * 4).to(torch::kBFloat16);
  const int before = torch::get_num_threads();
  torch::set_num_threads(1);
  const torch::Tensor one = SoftmaxLastDim(x);
  torch::set_num_threads(2);
  const torch::Tensor two = SoftmaxLastDim(x);
  torch::set_num_threads(before);
  EXPECT_TRUE(torch::equal(one, two));
}

TEST(FastSoftmax, NonContiguousInputAndOtherTypes) {
  torch::manual_seed(5);
  const torch::Tensor x = torch::randn({6, 40}).t();  // strided
  EXPECT_LT(MaxAbsDiff(SoftmaxLastDim(x), x.softmax(-1)), 2e-6);
  const torch::Tensor d = torch::randn({2, 9}, torch::kDouble);  // LibTorch's own path
  EXPECT_EQ(SoftmaxLastDim(d).scalar_type(), torch::kDouble);
  EXPECT_LT(MaxAbsDiff(SoftmaxLastDim(d), d.softmax(-1)), 1e-12);
  EXPECT_EQ(SoftmaxLastDim(torch::zeros({0, 4})).numel(), 0);
}

TEST(FastSoftmax, MinusInfinityGetsNoWeightAndNaNSpreadsToItsRow) {
  const float inf = std::numeric_limits<float>::infinity(), nan = std::numeric_limits<float>::quiet_NaN();
  const torch::Tensor y = SoftmaxLastDim(torch::tensor({{0.0f, -inf, 1.0f}, {2.0f, nan, 1.0f}}));
  EXPECT_NEAR(y[0][0].item<float>(), 0.268941f, 1e-6);
  EXPECT_LT(y[0][1].item<float>(), 1e-37);
  EXPECT_NEAR(y[0][2].item<float>(), 0.731059f, 1e-6);
  EXPECT_TRUE(torch::isnan(y[1]).all().item<bool>()) << y;
}

TEST(FastSoftmax, GradientIsSoftmaxs) {
  torch::manual_seed(6);
  const torch::Tensor base = torch::randn({5, 33});
  const torch::Tensor w = torch::randn({5, 33});
  const torch::Tensor a = base.clone().requires_grad_(true), b = base.clone().requires_grad_(true);
  (SoftmaxLastDim(a) * w).sum().backward();
  (b.softmax(-1) * w).sum().backward();
  EXPECT_LT(MaxAbsDiff(a.grad(), b.grad()), 1e-6);
}

}  // namespace
}  // namespace ecml::model
