// Map randomization (MapDegradation): identity when off, each effect what it says, the same for
// every tile of a frame, deterministic from the frame's seed, and off unless configured.
#include "ecml/train/augment.h"

#include <gtest/gtest.h>

#include <random>

namespace ecml::train {
namespace {

torch::Tensor Ramp() {  // [2, 3, 16, 16]: a horizontal ramp per channel, two tiles
  auto x = torch::linspace(0.1, 0.9, 16).view({1, 1, 1, 16}).expand({2, 3, 16, 16});
  return (x * torch::tensor({1.0f, 0.8f, 0.6f}).view({1, 3, 1, 1})).contiguous();
}

TEST(MapDegradation, DefaultIsTheIdentity) {
  const auto t = Ramp();
  EXPECT_TRUE(torch::allclose(MapDegradation{}.Apply(t), t));
}

TEST(MapDegradation, GammaGainBlurAndNoiseDoWhatTheySay) {
  const auto t = Ramp();
  MapDegradation g;
  g.gamma = 2;
  EXPECT_TRUE(torch::allclose(g.Apply(t), t.pow(2), 1e-5, 1e-6));
  MapDegradation c;
  c.gain[1] = 1.2;
  auto out = c.Apply(t);
  EXPECT_TRUE(torch::allclose(out.select(1, 1), (t.select(1, 1) * 1.2).clamp(0, 1), 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(out.select(1, 0), t.select(1, 0)));
  MapDegradation b;
  b.blur_sigma_px = 1.5;
  out = b.Apply(t);
  // A linear ramp stays linear inside under a symmetric blur; the means are kept.
  EXPECT_NEAR(out.index({0, 0, 8, 8}).item<float>(), t.index({0, 0, 8, 8}).item<float>(), 1e-4);
  EXPECT_NEAR(out.mean().item<float>(), t.mean().item<float>(), 0.01);
  auto step = torch::zeros({3, 16, 16});
  step.narrow(2, 8, 8).fill_(1.0);
  const auto blurred = b.Apply(step);
  EXPECT_GT(blurred.index({0, 5, 8}).item<float>(), 0.1f);   // the edge spreads
  EXPECT_LT(blurred.index({0, 5, 8}).item<float>(), 0.9f);
  MapDegradation n;
  n.noise_sigma = 0.05;
  n.noise_seed = 3;
  const auto a1 = n.Apply(t), a2 = n.Apply(t);
  EXPECT_TRUE(torch::equal(a1, a2));  // seeded
  const double sd = (a1 - t).std().item<double>();
  EXPECT_GT(sd, 0.03);
  EXPECT_LT(sd, 0.07);
  EXPECT_GE(a1.min().item<float>(), 0.0f);
  EXPECT_LE(a1.max().item<float>(), 1.0f);
}

TEST(MapDegradation, RandomStaysInItsRangesAndIsOffByDefault) {
  TrainConfig::Augment off;
  std::mt19937_64 rng(1);
  const MapDegradation d0 = MapDegradation::Random(off, rng);
  EXPECT_EQ(d0.gamma, 1);
  EXPECT_EQ(d0.blur_sigma_px, 0);
  EXPECT_EQ(d0.noise_sigma, 0);
  EXPECT_EQ(d0.gain[0], 1);
  TrainConfig::Augment on;
  on.gamma = 0.5;
  on.channel_gain = 0.1;
  on.blur_px = 1.0;
  on.noise = 0.02;
  for (int i = 0; i < 100; ++i) {
    const MapDegradation d = MapDegradation::Random(on, rng);
    EXPECT_GE(d.gamma, 1 / 1.5 - 1e-9);
    EXPECT_LE(d.gamma, 1.5 + 1e-9);
    for (double g : d.gain) {
      EXPECT_GE(g, 0.9);
      EXPECT_LE(g, 1.1);
    }
    EXPECT_LE(d.blur_sigma_px, 1.0);
    EXPECT_LE(d.noise_sigma, 0.02);
  }
}

}  // namespace
}  // namespace ecml::train
