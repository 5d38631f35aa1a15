#include "ecml/search/posterior.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>
#include <numeric>
#include <random>

#include "ecml/core/error.h"
#include "synthetic_energy.h"

namespace ecml::search {
namespace {

using testing::SyntheticEnergy;
using testing::Well;

constexpr double kMpp = 1.83;

SearchResult Exhaustive(SyntheticEnergy* e, const PoseGrid& grid) {
  SearchOptions o;
  o.method = SearchMethod::kExhaustive;
  return SearchEnergies(e->Fn(), grid, o);
}

// Paper Eq. 3 with the candidates each score stands for: p_i = w_i exp(-E_i / T) / sum_j w_j exp(-E_j / T),
// against the formula evaluated by hand, and shift-invariant (energies near -1e4 do not underflow).
TEST(Posterior, ProbabilitiesAreTheWeightedBoltzmannDistribution) {
  std::vector<ScoredPose> scored{{0, 0, 0.0, 1.0f, 1.0f}, {1, 0, 0.0, 2.0f, 1.0f}, {2, 0, 0.0, 1.5f, 4.0f}};
  const double t = 0.5;
  const double w0 = std::exp(-1.0 / t), w1 = std::exp(-2.0 / t), w2 = 4.0 * std::exp(-1.5 / t), z = w0 + w1 + w2;
  const std::vector<double> p = BoltzmannProbabilities(scored, t);
  ASSERT_EQ(p.size(), 3u);
  EXPECT_NEAR(p[0], w0 / z, 1e-12);
  EXPECT_NEAR(p[1], w1 / z, 1e-12);
  EXPECT_NEAR(p[2], w2 / z, 1e-12);
  for (ScoredPose& s : scored) s.energy -= 10000.0f;
  const std::vector<double> shifted = BoltzmannProbabilities(scored, t);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(shifted[i], p[i], 1e-9);
  // A two-stage search's coarse poses carry the weight of their cells: the grid's candidates in all.
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{20, 20, 5}};
  const PoseGrid grid(48, 48, 16, HeadingRange{0.0, 10.0});
  SearchOptions o;
  o.method = SearchMethod::kTwoStage;
  const SearchResult r = SearchEnergies(e.Fn(), grid, o);
  double candidates = 0;
  for (const ScoredPose& s : r.scored) candidates += s.weight;
  EXPECT_NEAR(candidates, static_cast<double>(grid.size()), 1e-6);
}

TEST(Posterior, SharpPeakIsConfident) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{25, 22, 3, 200.0, 2.0, 2.0}};  // deep and narrow against T = 1
  const PoseGrid grid(48, 48, 16, HeadingRange{0.0, 10.0});
  const SearchResult r = Exhaustive(&e, grid);
  const Posterior post = ComputePosterior(r, kMpp, 1.0);
  EXPECT_GT(post.confidence, 0.999);
  EXPECT_LT(post.entropy, 0.05);
  EXPECT_LT(post.covariance_m2[0], 0.05);
  EXPECT_LT(post.covariance_m2[3], 0.05);
  EXPECT_LT(post.heading_std_deg, 0.5);
  ASSERT_EQ(post.hypotheses.size(), 1u);
  EXPECT_GT(post.hypotheses[0].probability, 0.999);
  EXPECT_EQ(post.hypotheses[0].x_px, 25);
  EXPECT_EQ(post.hypotheses[0].y_px, 22);
  EXPECT_DOUBLE_EQ(post.hypotheses[0].heading_deg, 3.0);
}

TEST(Posterior, FlatEnergyIsUniformWithTheCovarianceOfTheGrid) {
  SyntheticEnergy e;  // no wells, no noise: E = 0 everywhere
  const PoseGrid grid(60, 40, 16, HeadingRange{0.0, 10.0});
  for (SearchMethod method : {SearchMethod::kExhaustive, SearchMethod::kTwoStage}) {
    SearchOptions o;
    o.method = method;
    const SearchResult r = SearchEnergies(e.Fn(), grid, o);
    const Posterior post = ComputePosterior(r, kMpp, 1.0);
    // Uniform over N candidates: entropy ln N, exact with the coarse-cell weights too.
    EXPECT_NEAR(post.entropy, std::log(static_cast<double>(grid.size())), 1e-6);
    if (method == SearchMethod::kExhaustive) {
      // Variance of a discrete uniform over n values: (n^2 - 1) / 12.
      const double nx = grid.num_x(), ny = grid.num_y();
      EXPECT_NEAR(post.covariance_m2[0], (nx * nx - 1) / 12 * kMpp * kMpp, 1e-6);
      EXPECT_NEAR(post.covariance_m2[3], (ny * ny - 1) / 12 * kMpp * kMpp, 1e-6);
      EXPECT_NEAR(post.covariance_m2[1], 0.0, 1e-6);
      // Confidence = the fraction of candidates within 5 m and 3 deg of the (first) optimum.
      EXPECT_LT(post.confidence, 0.2);
      EXPECT_NEAR(post.mean_x_px, grid.x_min() + (nx - 1) / 2, 1e-9);
    } else {
      EXPECT_GT(post.covariance_m2[0], 0.8 * (grid.num_x() * grid.num_x() - 1) / 12.0 * kMpp * kMpp);
    }
    EXPECT_GT(post.heading_std_deg, 5.0);
  }
}

TEST(Posterior, TwoEqualWellsGiveTwoHypothesesOfAboutHalf) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{20, 20, -5, 20.0, 1.5, 2.0}, Well{50, 44, 5, 20.0, 1.5, 2.0}};
  const PoseGrid grid(72, 64, 16, HeadingRange{0.0, 10.0});
  const SearchResult r = Exhaustive(&e, grid);
  const Posterior post = ComputePosterior(r, kMpp, 1.0);
  ASSERT_EQ(post.hypotheses.size(), 2u);
  EXPECT_NEAR(post.hypotheses[0].probability, 0.5, 0.02);
  EXPECT_NEAR(post.hypotheses[1].probability, 0.5, 0.02);
  EXPECT_NEAR(post.confidence, 0.5, 0.02);
  // Covariance: the two modes are 30 px east and 24 px south apart: an east-vs-north
  // correlation of the opposite sign (south = -north).
  EXPECT_NEAR(post.covariance_m2[0], 15.0 * 15.0 * kMpp * kMpp, 2.0 * kMpp * kMpp * 10);
  EXPECT_NEAR(post.covariance_m2[1], -(15.0 * 12.0) * kMpp * kMpp, 2.0 * kMpp * kMpp * 10);
  EXPECT_DOUBLE_EQ(post.covariance_m2[1], post.covariance_m2[2]);
  const double xs = post.hypotheses[0].x_px + post.hypotheses[1].x_px;
  EXPECT_DOUBLE_EQ(xs, 70.0);
}

// The lowest energy is a narrow well; a wide basin a little higher holds most of the mass. The
// fix goes to the posterior's mode, hypotheses[0], and its confidence is the mass about it.
TEST(Posterior, TheBestPoseMovesToTheMostProbableMode) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{20, 20, 0, 7.0, 0.4, 0.4}, Well{50, 44, 0, 6.0, 6.0, 6.0}};
  const PoseGrid grid(72, 64, 16, HeadingRange{0.0, 10.0});
  SearchResult r = Exhaustive(&e, grid);
  ASSERT_EQ(r.best.x_px, 20);
  const Posterior lowest = ComputePosterior(r, kMpp, 1.0);
  ASSERT_GE(lowest.hypotheses.size(), 2u);
  ASSERT_EQ(lowest.hypotheses[0].x_px, 50);  // the basin is the most probable mode
  ASSERT_GT(lowest.hypotheses[0].probability, 0.5);
  const Posterior post = MoveBestToPosteriorMode(r, kMpp, 1.0);
  EXPECT_EQ(r.best.x_px, 50);
  EXPECT_EQ(r.best.y_px, 44);
  EXPECT_NEAR(r.best.heading_rad, 0.0, 1e-12);
  EXPECT_EQ(r.scored[r.best_index].x_px, 50);
  EXPECT_FLOAT_EQ(r.energy, r.scored[r.best_index].energy);
  EXPECT_NEAR(r.energy, -6.0, 1e-3);
  EXPECT_GT(post.confidence, lowest.confidence);
  EXPECT_NEAR(post.confidence, MassNear(r.scored, r.sums, 50, 44, 0.0, kMpp, 1.0), 1e-12);
  EXPECT_EQ(post.hypotheses.size(), lowest.hypotheses.size());
  // Where the lowest energy holds the most mass, nothing moves.
  SyntheticEnergy sharp;
  sharp.wells = std::vector<Well>{Well{25, 22, 3, 200.0, 2.0, 2.0}};
  SearchResult s = Exhaustive(&sharp, PoseGrid(48, 48, 16, HeadingRange{0.0, 10.0}));
  const SearchResult before = s;
  const Posterior same = MoveBestToPosteriorMode(s, kMpp, 1.0);
  EXPECT_EQ(s.best_index, before.best_index);
  EXPECT_DOUBLE_EQ(same.confidence, ComputePosterior(before, kMpp, 1.0).confidence);
}

TEST(Posterior, GaussianEnergyGivesItsVariance) {
  // E = r^2 / (2 sigma^2) at T = 1 is a Gaussian posterior of standard deviation sigma.
  const double sigma_px = 3.0, sigma_deg = 4.0;
  std::vector<ScoredPose> scored;
  for (int y = 0; y <= 60; ++y)
    for (int x = 0; x <= 60; ++x)
      for (int h = -30; h <= 30; ++h) {
        // Elongated along north-east: u = (x - 30) - (y - 30) is east + north.
        const double u = ((x - 30) - (y - 30)) / std::sqrt(2.0), v = ((x - 30) + (y - 30)) / std::sqrt(2.0);
        const double e = 0.5 * (u * u / (2 * sigma_px * 2 * sigma_px) + v * v / (sigma_px * sigma_px) +
                                h * h / (sigma_deg * sigma_deg));
        scored.push_back(ScoredPose{x, y, static_cast<double>(h), static_cast<float>(e), 1.0f});
      }
  SearchResult r;
  r.scored = scored;
  r.best_index = 0;
  for (std::size_t i = 0; i < scored.size(); ++i)
    if (scored[i].energy < scored[r.best_index].energy) r.best_index = i;
  const Posterior post = ComputePosterior(r, kMpp, 1.0);
  const double su2 = 4 * sigma_px * sigma_px * kMpp * kMpp, sv2 = sigma_px * sigma_px * kMpp * kMpp;
  // In (east, north): u = (e + n) / sqrt 2 with variance su2, v = (e - n) / sqrt 2 with sv2.
  EXPECT_NEAR(post.covariance_m2[0], (su2 + sv2) / 2, 0.02 * su2);
  EXPECT_NEAR(post.covariance_m2[3], (su2 + sv2) / 2, 0.02 * su2);
  EXPECT_NEAR(post.covariance_m2[1], (su2 - sv2) / 2, 0.02 * su2);
  EXPECT_GT(post.covariance_m2[1], 0.0);  // north-east elongation: positive east-north covariance
  EXPECT_NEAR(post.heading_std_deg, sigma_deg, 0.1);
  // Entropy of a discretised Gaussian with unit cells: 0.5 ln((2 pi e)^3 |Sigma|) in px, px, deg.
  const double det = (2 * sigma_px) * (2 * sigma_px) * sigma_px * sigma_px * sigma_deg * sigma_deg;
  EXPECT_NEAR(post.entropy, 0.5 * std::log(std::pow(2 * kPi * std::exp(1.0), 3) * det), 0.02);
}

TEST(Posterior, HigherTemperatureIsLessConfident) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{24, 24, 0, 1.0, 3.0, 3.0}};
  e.noise = 0.05;
  const PoseGrid grid(48, 48, 16, HeadingRange{0.0, 10.0});
  const SearchResult r = Exhaustive(&e, grid);
  double last_confidence = 2, last_entropy = -1;
  for (double t : {0.01, 0.03, 0.1, 0.3, 1.0}) {
    const Posterior post = ComputePosterior(r, kMpp, t);
    EXPECT_LE(post.confidence, last_confidence);
    EXPECT_GT(post.entropy, last_entropy);
    last_confidence = post.confidence;
    last_entropy = post.entropy;
  }
}

// The hypotheses are a greedy non-maximum suppression in energy order: every pose joins the first
// mode within the mode radius and heading, else opens one (at most 4 x max_hypotheses). The
// posterior finds the modes without sorting every pose; here against the sorted greedy pass
// itself, on a rugged surface with ties and the mode list full long before the last pose.
TEST(Posterior, HypothesesAreTheGreedyModesInEnergyOrder) {
  std::mt19937 rng(12);
  std::uniform_int_distribution<int> level(0, 40);  // coarse energies: many ties
  SearchResult r;
  for (int h = 0; h < 5; ++h)
    for (int y = 0; y < 40; ++y)
      for (int x = 0; x < 40; ++x)
        r.scored.push_back(ScoredPose{x, y, -10.0 + 5.0 * h, 0.1f * static_cast<float>(level(rng)) - 0.002f * (x + y), 1});
  r.best_index = 0;
  for (std::size_t i = 1; i < r.scored.size(); ++i)
    if (r.scored[i].energy < r.scored[r.best_index].energy) r.best_index = i;
  PosteriorOptions o;
  o.mode_radius_m = 4 * kMpp;
  o.mode_heading_deg = 6.0;
  o.max_hypotheses = 3;
  o.min_hypothesis_mass = 0.0;
  const double temperature = 0.3;
  const Posterior post = ComputePosterior(r, kMpp, temperature, o);
  // The reference: sort by (energy, index), then one greedy pass.
  const std::vector<double> p = BoltzmannProbabilities(r.scored, temperature);
  std::vector<std::size_t> order(r.scored.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return r.scored[a].energy < r.scored[b].energy; });
  std::vector<Hypothesis> modes;
  for (std::size_t i : order) {
    const ScoredPose& s = r.scored[i];
    bool joined = false;
    for (Hypothesis& m : modes)
      if (std::hypot(s.x_px - m.x_px, s.y_px - m.y_px) <= 4.0 && std::abs(s.heading_deg - m.heading_deg) <= 6.0) {
        m.probability += p[i];
        joined = true;
        break;
      }
    if (!joined && modes.size() < 12) modes.push_back(Hypothesis{double(s.x_px), double(s.y_px), s.heading_deg, s.energy, p[i]});
  }
  ASSERT_EQ(modes.size(), 12u);  // full: later poses outside every mode count for none
  std::stable_sort(modes.begin(), modes.end(), [](const Hypothesis& a, const Hypothesis& b) { return a.probability > b.probability; });
  ASSERT_EQ(post.hypotheses.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(post.hypotheses[k].x_px, modes[k].x_px) << k;
    EXPECT_EQ(post.hypotheses[k].y_px, modes[k].y_px) << k;
    EXPECT_EQ(post.hypotheses[k].heading_deg, modes[k].heading_deg) << k;
    EXPECT_NEAR(post.hypotheses[k].probability, modes[k].probability, 1e-12) << k;
  }
}

/// Feeds every pose of `grid` (energies from e) to a PosteriorStream in windows of `w` x `h`
/// positions, headings last first and windows from the bottom right, so that the reference
/// energy moves down as they come.
SearchResult Streamed(const SyntheticEnergy& e, const PoseGrid& grid, double temperature, std::size_t keep, int w,
                      int h) {
  PosteriorStream stream(grid, temperature, keep);
  std::vector<float> window;
  for (int k = grid.num_headings() - 1; k >= 0; --k)
    for (int y0 = grid.y_max(); y0 >= grid.y_min(); y0 -= h)
      for (int x0 = grid.x_max(); x0 >= grid.x_min(); x0 -= w) {
        const int wx0 = std::max(grid.x_min(), x0 - w + 1), wy0 = std::max(grid.y_min(), y0 - h + 1);
        window.clear();
        for (int y = wy0; y <= y0; ++y)
          for (int x = wx0; x <= x0; ++x) window.push_back(e.At(x, y, grid.HeadingDeg(k)));
        stream.AddWindow(k, wx0, wy0, x0 - wx0 + 1, y0 - wy0 + 1, window.data());
      }
  return stream.Finish();
}

// Streamed in windows and keeping every pose: the posterior of the search that holds them all.
/// Two wells in noise on a 56 x 60 px map (41 x 45 positions, 13 headings).
SyntheticEnergy TwoWellsInNoise() {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{30, 22, 4, 6.0, 3.0, 2.0}, Well{14, 40, -3, 5.5, 2.0, 3.0}};
  e.noise = 0.3;
  return e;
}

TEST(PosteriorStream, KeepingEveryPoseGivesThePosteriorOfTheWholeSearch) {
  SyntheticEnergy e = TwoWellsInNoise();
  const PoseGrid grid(56, 60, 16, HeadingRange{0.0, 6.0});
  const SearchResult whole = Exhaustive(&e, grid);
  const SearchResult r = Streamed(e, grid, 0.4, grid.size(), 7, 5);
  ASSERT_TRUE(r.sums);
  ASSERT_EQ(r.scored.size(), whole.scored.size());
  for (std::size_t i = 0; i < r.scored.size(); ++i) {  // grid order, the same energies
    EXPECT_EQ(r.scored[i].x_px, whole.scored[i].x_px);
    EXPECT_EQ(r.scored[i].y_px, whole.scored[i].y_px);
    EXPECT_EQ(r.scored[i].heading_deg, whole.scored[i].heading_deg);
    EXPECT_EQ(r.scored[i].energy, whole.scored[i].energy);
  }
  EXPECT_EQ(r.best_index, whole.best_index);
  EXPECT_EQ(r.pairs_scored, grid.size());
  const Posterior a = ComputePosterior(whole, kMpp, 0.4), b = ComputePosterior(r, kMpp, 0.4);
  EXPECT_NEAR(b.kept_mass, 1.0, 1e-12);
  EXPECT_NEAR(b.confidence, a.confidence, 1e-12);
  EXPECT_NEAR(b.mean_x_px, a.mean_x_px, 1e-9);
  EXPECT_NEAR(b.mean_y_px, a.mean_y_px, 1e-9);
  for (int k = 0; k < 4; ++k) EXPECT_NEAR(b.covariance_m2[k], a.covariance_m2[k], 1e-7) << k;
  EXPECT_NEAR(b.heading_std_deg, a.heading_std_deg, 1e-7);
  EXPECT_NEAR(b.entropy, a.entropy, 1e-9);
  ASSERT_EQ(b.hypotheses.size(), a.hypotheses.size());
  ASSERT_GE(a.hypotheses.size(), 2u);
  for (std::size_t k = 0; k < a.hypotheses.size(); ++k) {
    EXPECT_EQ(b.hypotheses[k].x_px, a.hypotheses[k].x_px) << k;
    EXPECT_EQ(b.hypotheses[k].y_px, a.hypotheses[k].y_px) << k;
    EXPECT_NEAR(b.hypotheses[k].probability, a.hypotheses[k].probability, 1e-12) << k;
  }
}

// Keeping fewer poses: the lowest energies (ties by grid order), the same best pose, the moments
// and entropy of every pose, the confidence short by at most the mass left out.
TEST(PosteriorStream, KeepingFewPosesKeepsTheLowestEnergies) {
  SyntheticEnergy e = TwoWellsInNoise();
  const PoseGrid grid(56, 60, 16, HeadingRange{0.0, 6.0});
  const SearchResult whole = Exhaustive(&e, grid);
  for (const std::size_t keep : {std::size_t{1}, std::size_t{2}, std::size_t{37}, std::size_t{500}}) {
    const SearchResult r = Streamed(e, grid, 0.4, keep, 9, 4);
    ASSERT_EQ(r.scored.size(), keep);
    std::vector<std::pair<float, std::size_t>> order;
    for (std::size_t i = 0; i < whole.scored.size(); ++i) order.emplace_back(whole.scored[i].energy, i);
    std::sort(order.begin(), order.end());
    std::vector<std::size_t> lowest;
    for (std::size_t i = 0; i < keep; ++i) lowest.push_back(order[i].second);
    std::sort(lowest.begin(), lowest.end());
    for (std::size_t i = 0; i < keep; ++i) {
      const ScoredPose& want = whole.scored[lowest[i]];
      EXPECT_EQ(r.scored[i].x_px, want.x_px) << keep << " " << i;
      EXPECT_EQ(r.scored[i].y_px, want.y_px) << keep << " " << i;
      EXPECT_EQ(r.scored[i].energy, want.energy) << keep << " " << i;
    }
    EXPECT_EQ(r.best.x_px, whole.best.x_px);
    EXPECT_EQ(r.best.y_px, whole.best.y_px);
    EXPECT_DOUBLE_EQ(r.best.heading_rad, whole.best.heading_rad);
    const Posterior a = ComputePosterior(whole, kMpp, 0.4), b = ComputePosterior(r, kMpp, 0.4);
    EXPECT_LT(b.kept_mass, 1.0);
    EXPECT_NEAR(b.mean_x_px, a.mean_x_px, 1e-9);
    EXPECT_NEAR(b.entropy, a.entropy, 1e-9);
    EXPECT_LE(b.confidence, a.confidence + 1e-12);
    EXPECT_GE(b.confidence, a.confidence - (1.0 - b.kept_mass) - 1e-12);
  }
}

TEST(PosteriorStream, BadInputIsAnError) {
  const PoseGrid grid(20, 20, 16, HeadingRange{0.0, 1.0});
  EXPECT_THROW(PosteriorStream(grid, 0.0, 10), Error);
  EXPECT_THROW(PosteriorStream(grid, 1.0, 0), Error);
  PosteriorStream stream(grid, 1.0, 10);
  const std::vector<float> energies = {0.0f, 1.0f, std::numeric_limits<float>::quiet_NaN(), 2.0f};
  try {
    stream.AddWindow(1, grid.x_min(), grid.y_min(), 2, 2, energies.data());
    FAIL() << "no error";
  } catch (const Error& err) {
    EXPECT_NE(std::string(err.what()).find("non-finite energy"), std::string::npos) << err.what();
  }
}

TEST(Posterior, BadTemperatureIsAnError) {
  SyntheticEnergy e;
  const PoseGrid grid(20, 20, 16, HeadingRange{0.0, 0.0});
  const SearchResult r = Exhaustive(&e, grid);
  try {
    ComputePosterior(r, kMpp, 0.0);
    FAIL() << "no error";
  } catch (const Error& err) {
    EXPECT_STREQ(err.what(), "posterior temperature 0: must be a positive number");
  }
}

}  // namespace
}  // namespace ecml::search
