#include "ecml/search/temperature.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ecml/core/error.h"
#include "synthetic_energy.h"

namespace ecml::search {
namespace {

/// Frames whose truths are drawn from the Boltzmann distribution at `t0` over random energies:
/// the maximum-likelihood temperature is then t0 (up to sampling error).
std::vector<ValidationFrame> SampledFrames(double t0, int num_frames, int poses, std::mt19937* rng) {
  std::normal_distribution<double> energy(0.0, 1.0);
  std::vector<ValidationFrame> frames;
  for (int f = 0; f < num_frames; ++f) {
    ValidationFrame frame;
    std::vector<double> w;
    for (int i = 0; i < poses; ++i) {
      frame.energies.push_back(static_cast<float>(energy(*rng)));
      frame.weights.push_back(1.0f);
      w.push_back(std::exp(-frame.energies.back() / t0));
    }
    std::discrete_distribution<std::size_t> truth(w.begin(), w.end());
    frame.truth_index = truth(*rng);
    frames.push_back(std::move(frame));
  }
  return frames;
}

TEST(FitTemperature, RecoversTheTemperatureTheTruthsWereDrawnAt) {
  std::mt19937 rng(42);
  for (double t0 : {0.25, 0.5, 1.0, 3.0}) {
    const auto frames = SampledFrames(t0, 600, 200, &rng);
    const double t = FitTemperature(frames);
    EXPECT_NEAR(std::log(t), std::log(t0), 0.15) << "t0 " << t0 << " fitted " << t;
  }
}

TEST(FitTemperature, MatchesABruteForceScanOfTheLikelihood) {
  std::mt19937 rng(7);
  const auto frames = SampledFrames(0.7, 50, 100, &rng);
  double best_t = 0, best_ll = -1e300;
  for (double log_t = std::log(1e-3); log_t <= std::log(1e3); log_t += 1e-3) {
    const double ll = MeanLogLikelihood(frames, std::exp(log_t));
    if (ll > best_ll) best_ll = ll, best_t = std::exp(log_t);
  }
  const double t = FitTemperature(frames);
  EXPECT_NEAR(std::log(t), std::log(best_t), 2e-3);
  EXPECT_GE(MeanLogLikelihood(frames, t), best_ll - 1e-9);
}

TEST(FitTemperature, WeightsCountTheCandidatesACoarsePoseStandsFor) {
  // One pose of weight 3 is the same as three poses of the same energy.
  ValidationFrame merged{{0.0f, 1.0f}, {1.0f, 3.0f}, 0};
  ValidationFrame split{{0.0f, 1.0f, 1.0f, 1.0f}, {1.0f, 1.0f, 1.0f, 1.0f}, 0};
  for (double t : {0.1, 1.0, 10.0})
    EXPECT_NEAR(MeanLogLikelihood({merged}, t), MeanLogLikelihood({split}, t), 1e-12);
  // Uniform energies: log p(truth) = -ln N at any temperature.
  ValidationFrame flat{{2.0f, 2.0f, 2.0f, 2.0f}, {1.0f, 1.0f, 1.0f, 1.0f}, 2};
  EXPECT_NEAR(MeanLogLikelihood({flat}, 0.5), -std::log(4.0), 1e-12);
}

TEST(FitTemperature, TruthAlwaysBestGivesTheSmallestTemperature) {
  ValidationFrame frame{{0.0f, 1.0f, 2.0f}, {1.0f, 1.0f, 1.0f}, 0};
  TemperatureFitOptions options;
  options.min_temperature = 0.01;
  EXPECT_NEAR(FitTemperature({frame}, options), 0.01, 1e-4);
}

TEST(FitTemperature, NoFramesIsAnError) {
  try {
    FitTemperature({});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_STREQ(e.what(), "temperature fit: no validation frames");
  }
}

TEST(MakeValidationFrame, MatchesTheTruthToTheNearestScoredPose) {
  testing::SyntheticEnergy e;
  e.wells = std::vector<testing::Well>{testing::Well{20, 20, 0}};
  const PoseGrid grid(48, 48, 16, HeadingRange{0.0, 10.0});
  const SearchResult r = SearchEnergies(e.Fn(), grid, SearchOptions{});  // two-stage
  const ValidationFrame frame = MakeValidationFrame(r, 20.4, 19.6, 0.3);
  ASSERT_EQ(frame.energies.size(), r.scored.size());
  const ScoredPose& s = r.scored[frame.truth_index];
  EXPECT_EQ(s.x_px, 20);
  EXPECT_EQ(s.y_px, 20);
  EXPECT_DOUBLE_EQ(s.heading_deg, 0.0);
  EXPECT_EQ(frame.weights[frame.truth_index], 1.0f);
}

}  // namespace
}  // namespace ecml::search
