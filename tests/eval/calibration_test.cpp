/// Calibrating the lost detection on recorded fixes: the replay agrees with the assessment made
/// at the time, and calibration finds the threshold that separates wrong fixes from good ones.
#include "ecml/eval/calibration.h"

#include <gtest/gtest.h>

#include <random>

namespace ecml::eval {
namespace {

WaypointResult Fix(double error_px, double confidence, int bev_pixels = 500) {
  WaypointResult r;
  r.assessed = true;
  r.error_px = error_px;
  r.confidence = confidence;
  r.rival_ratio = 0.05;
  r.bev_pixels = bev_pixels;
  r.map_texture = 0.05;
  r.heading_deg = 3;
  r.prior_deg = 0;
  return r;
}

TEST(Calibration, ReplayAgreesWithTheAssessmentOfTheRecordedEvidence) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<WaypointResult> results;
  const search::ReliabilityThresholds t;
  int wrong = 0, wrong_flagged = 0;
  for (int i = 0; i < 300; ++i) {
    WaypointResult r = Fix(40 * u(rng), u(rng), static_cast<int>(200 * u(rng)));
    r.rival_ratio = u(rng);
    r.heading_deg = 20 * u(rng) - 10;
    search::ReliabilityEvidence e = RecordedEvidence(r, 10);
    r.reliable = search::AssessReliability(e, t).reliable;
    if (r.error_px > kWrongFixPx) wrong += 1, wrong_flagged += !r.reliable;
    results.push_back(r);
  }
  const FlagShares s = ReplayReliability(results, t, 10);
  EXPECT_EQ(s.wrong, wrong);
  EXPECT_DOUBLE_EQ(s.wrong_flagged, static_cast<double>(wrong_flagged) / wrong);
}

TEST(Calibration, FindsTheConfidenceThatSeparatesWrongFixesFromGoodOnes) {
  std::vector<WaypointResult> results;
  for (int i = 0; i < 20; ++i) results.push_back(Fix(1.0, 0.6 + 0.01 * i));   // good, confident
  for (int i = 0; i < 10; ++i) results.push_back(Fix(50.0, 0.2 + 0.02 * i));  // wrong, 0.20..0.38
  const search::ReliabilityThresholds in_use;  // confidence 0.3: flags half the wrong fixes
  EXPECT_DOUBLE_EQ(ReplayReliability(results, in_use, 10).wrong_flagged, 0.5);
  const search::ReliabilityThresholds c = CalibrateReliability(results, 10, in_use);
  const FlagShares s = ReplayReliability(results, c, 10);
  EXPECT_DOUBLE_EQ(s.wrong_flagged, 1.0);
  EXPECT_DOUBLE_EQ(s.good_flagged, 0.0);
  EXPECT_GT(c.min_confidence, 0.38);
  EXPECT_LE(c.min_confidence, 0.6);
  EXPECT_EQ(c.min_map_texture, in_use.min_map_texture);  // fields it does not calibrate are kept
}

TEST(Calibration, NeverFlagsMoreGoodFixesThanAllowed) {
  std::vector<WaypointResult> results;  // wrong and good fixes alike: nothing separates them
  for (int i = 0; i < 10; ++i) results.push_back(Fix(i % 2 ? 50.0 : 1.0, 0.1 * (i / 2)));
  const FlagShares s = ReplayReliability(results, CalibrateReliability(results, 10, {}, 0.3), 10);
  EXPECT_LE(s.good_flagged, 0.3);
}

}  // namespace
}  // namespace ecml::eval
