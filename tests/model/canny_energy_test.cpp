/// The Canny baseline: the edges of a BEV drawn from a map's own structure are found where they
/// belong on that map, densely and pair by pair.
#include "ecml/model/canny_energy.h"

#include <gtest/gtest.h>

#include <random>

#include "ecml/core/error.h"

namespace ecml::model {
namespace {

/// A 96 x 96 map: grey ground with bright random rectangles (roofs), RGB in [0, 1].
torch::Tensor RectangleMap(std::uint64_t seed) {
  std::mt19937 rng(static_cast<unsigned>(seed));
  torch::Tensor map = torch::full({3, 96, 96}, 0.3f);
  for (int k = 0; k < 14; ++k) {
    const int x = std::uniform_int_distribution<int>(0, 84)(rng), y = std::uniform_int_distribution<int>(0, 84)(rng);
    const int w = std::uniform_int_distribution<int>(4, 12)(rng), h = std::uniform_int_distribution<int>(4, 12)(rng);
    map.index_put_({torch::indexing::Slice(), torch::indexing::Slice(y, std::min(96, y + h)),
                    torch::indexing::Slice(x, std::min(96, x + w))},
                   0.9f);
  }
  return map;
}

TEST(CannyEnergy, FindsTheBevOfTheMapsOwnStructureWhereItBelongs) {
  CannyEnergy canny(CannyEnergyOptions{32});
  const torch::Tensor map = RectangleMap(7);
  const torch::Tensor features = canny.MapFeatures(map);
  ASSERT_EQ(features.sizes(), (std::vector<int64_t>{1, 96, 96}));
  // The "lidar" sees the walls: the bright parts of the map's tile at (41, 23) as occupancy.
  const int x0 = 41, y0 = 23;
  const torch::Tensor tile = map.index({torch::indexing::Slice(), torch::indexing::Slice(y0, y0 + 32),
                                        torch::indexing::Slice(x0, x0 + 32)});
  const torch::Tensor bev = (tile[0] > 0.5f).to(torch::kFloat).unsqueeze(0);
  const torch::Tensor scores = canny.ScoreAllPositions(bev.unsqueeze(0), features);
  ASSERT_EQ(scores.sizes(), (std::vector<int64_t>{1, 65, 65}));
  const int64_t best = scores[0].flatten().argmax().item<int64_t>();
  EXPECT_NEAR(best % 65, x0, 1);
  EXPECT_NEAR(best / 65, y0, 1);
  EXPECT_TRUE(torch::isfinite(scores).all().item<bool>());
  // Pair by pair: the true tile scores above a tile elsewhere.
  const torch::Tensor other = map.index({torch::indexing::Slice(), torch::indexing::Slice(60, 92),
                                         torch::indexing::Slice(2, 34)});
  const torch::Tensor pair = canny.Score(torch::stack({bev, bev}), torch::stack({tile, other}));
  EXPECT_GT(pair[0].item<float>(), pair[1].item<float>() + 0.1f);
  // An empty BEV is no evidence: zero everywhere, not NaN.
  const torch::Tensor none = canny.ScoreAllPositions(torch::zeros({1, 1, 32, 32}), features);
  EXPECT_EQ(none.abs().max().item<float>(), 0.0f);
  EXPECT_THROW(CannyEnergy(CannyEnergyOptions{4}), Error);
}

}  // namespace
}  // namespace ecml::model
