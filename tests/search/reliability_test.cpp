/// Lost detection: each reason on its own, the texture and BEV measures on real-looking inputs.
#include "ecml/search/reliability.h"

#include <gtest/gtest.h>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

ReliabilityEvidence GoodFix() {
  ReliabilityEvidence e;
  e.confidence = 0.9;
  e.rival_ratio = 0.05;
  e.bev_pixels = 800;
  e.map_texture = 0.05;
  e.heading_offset_deg = 2;
  e.heading_tolerance_deg = 10;
  return e;
}

TEST(Reliability, AGoodFixIsReliableAndEachWeaknessIsNamed) {
  const Reliability good = AssessReliability(GoodFix());
  EXPECT_TRUE(good.reliable);
  EXPECT_TRUE(good.reasons.empty());
  auto reasons_of = [](auto change) {
    ReliabilityEvidence e = GoodFix();
    change(e);
    const Reliability r = AssessReliability(e);
    EXPECT_FALSE(r.reliable);
    return r.reasons;
  };
  using V = std::vector<std::string>;
  EXPECT_EQ(reasons_of([](auto& e) { e.confidence = 0.2; }), V{"flat-posterior"});  // default 0.3
  EXPECT_EQ(reasons_of([](auto& e) { e.rival_ratio = 0.8; }), V{"multi-modal"});
  EXPECT_EQ(reasons_of([](auto& e) { e.bev_pixels = 10; }), V{"few-points"});
  EXPECT_EQ(reasons_of([](auto& e) { e.map_texture = 0.001; }), V{"low-texture"});
  EXPECT_EQ(reasons_of([](auto& e) { e.heading_offset_deg = -10; }), V{"heading-at-edge"});
  EXPECT_EQ(reasons_of([](auto& e) { e.confidence = 0.1, e.bev_pixels = 0; }), (V{"flat-posterior", "few-points"}));
  // A full-circle search has no edge.
  ReliabilityEvidence circle = GoodFix();
  circle.heading_tolerance_deg = 180;
  circle.heading_offset_deg = 179;
  EXPECT_TRUE(AssessReliability(circle).reliable);
  // Thresholds are options.
  ReliabilityThresholds lax;
  lax.min_confidence = 0.1;
  ReliabilityEvidence low = GoodFix();
  low.confidence = 0.2;
  EXPECT_TRUE(AssessReliability(low, lax).reliable);
  lax.max_rival_ratio = 0;
  EXPECT_THROW(ValidateReliabilityThresholds(lax), Error);
}

TEST(Reliability, TextureIsZeroOnAFlatMapAndHighOnAStripedOne) {
  Image flat(3, 32, 32, 0.4f);
  EXPECT_DOUBLE_EQ(MapTexture(flat), 0.0);
  Image stripes(3, 32, 32, 0.0f);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x) stripes.data[stripes.Index(c, y, x)] = (x / 2) % 2 ? 0.8f : 0.2f;
  EXPECT_GT(MapTexture(stripes), 0.1);
  EXPECT_GT(MapTexture(stripes), ReliabilityThresholds{}.min_map_texture);
}

TEST(Reliability, EvidenceCountsOccupiedPixelsAndTheRivalMode) {
  Image bev(1, 8, 8, 0.0f);
  bev.data[bev.Index(0, 1, 2)] = 1.0f;
  bev.data[bev.Index(0, 7, 7)] = 1.0f;
  EXPECT_EQ(OccupiedPixels(bev), 2);
  Posterior post;
  post.hypotheses = {{0, 0, 0, 0, 0.6}, {40, 40, 0, 0, 0.3}};
  const ReliabilityEvidence e = GatherReliabilityEvidence(post, 0.55, bev, 0.04, 365.0, 3.0, 10.0);
  EXPECT_DOUBLE_EQ(e.rival_ratio, 0.5);  // >= the default 0.3
  EXPECT_EQ(e.bev_pixels, 2);
  EXPECT_NEAR(e.heading_offset_deg, 2.0, 1e-9);  // wrapped: 365 - 3 = 362 = 2 deg
  const Reliability r = AssessReliability(e);
  EXPECT_EQ(r.reasons, (std::vector<std::string>{"multi-modal", "few-points"}));
}

}  // namespace
}  // namespace ecml::search
