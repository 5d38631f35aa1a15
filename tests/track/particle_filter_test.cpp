// The particle filter on a synthetic energy, a noisy bowl around the true pose, so that convergence, recovery from a kidnapping, the unknown heading, the drift of
// the motion model alone and the cost of a converged frame are checked without a model.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "ecml/core/pose.h"
#include "ecml/track/particle_filter.h"
#include "testing.h"

namespace ecml::track {
namespace {

constexpr double kMpp = 1.83;
constexpr int kTile = 64;

struct Truth {
  double x = 0, y = 0, heading = 0;
};

double HeadingDiff(double a, double b) {
  double d = std::fmod(a - b + 540.0, 360.0);
  if (d < 0) d += 360.0;
  return d - 180.0;
}

/// E = min(d^2 / 4 px^2, 12) + min(dtheta^2 / 9 deg^2, 12) + noise: a bowl around the truth.
float Energy(const Truth& t, double x, double y, double heading, std::mt19937* rng) {
  std::normal_distribution<float> noise(0.0f, 0.3f);
  const double d2 = (x - t.x) * (x - t.x) + (y - t.y) * (y - t.y);
  const double h = HeadingDiff(heading, t.heading);
  return static_cast<float>(std::min(d2 / 4.0, 12.0) + std::min(h * h / 9.0, 12.0)) + noise(*rng);
}

/// A drive: the truth moving `step_m` forward a frame while turning `turn_deg`.
struct World {
  int size_px = 320;
  Truth truth{100, 200, 30};
  std::mt19937 rng{7};
  std::size_t scored = 0;

  Odometry Move(double step_m, double turn_deg) {
    const double mid = DegToRad(truth.heading + 0.5 * turn_deg);
    truth.x += step_m * std::cos(mid) / kMpp;
    truth.y -= step_m * std::sin(mid) / kMpp;
    truth.heading += turn_deg;
    return {step_m, 0.0, turn_deg};
  }
  ParticleFilter::ScoreFn Score() {
    return [this](const search::PoseGrid& grid) {
      std::vector<float> e(grid.size());
      for (std::size_t i = 0; i < grid.size(); ++i) {
        const search::GridPose p = grid.PoseAt(i);
        e[i] = Energy(truth, p.x_px, p.y_px, p.heading_deg, &rng);
      }
      scored += e.size();
      return e;
    };
  }
  /// The poses of the whole map within the bowl (the lowest energies, as a large map's search keeps).
  ParticleFilter::GlobalSearchFn Global() {
    return [this](const search::HeadingRange& headings) {
      const search::PoseGrid grid(size_px, size_px, kTile, headings);
      search::SearchResult r;
      // Poses 12 px or more from the truth sit on the flat rim (12 + the heading's term): left out.
      const int x0 = std::max(grid.x_min(), int(truth.x) - 12), x1 = std::min(grid.x_max(), int(truth.x) + 12);
      const int y0 = std::max(grid.y_min(), int(truth.y) - 12), y1 = std::min(grid.y_max(), int(truth.y) + 12);
      for (int h = 0; h < grid.num_headings(); ++h)
        for (int y = y0; y <= y1; ++y)
          for (int x = x0; x <= x1; ++x) {
            const float e = Energy(truth, x, y, grid.HeadingDeg(h), &rng);
            if (e < 20.0f) r.scored.push_back({x, y, grid.HeadingDeg(h), e, 1.0f});
          }
      r.pairs_scored = grid.size();
      for (std::size_t i = 0; i < r.scored.size(); ++i)
        if (r.scored[i].energy < r.scored[r.best_index].energy) r.best_index = i;
      const search::ScoredPose& best = r.scored[r.best_index];
      r.best = {double(best.x_px), double(best.y_px), DegToRad(best.heading_deg)};
      r.energy = best.energy;
      return r;
    };
  }
  double Error(const Belief& b) const { return std::hypot(b.x_px - truth.x, b.y_px - truth.y); }
};

TrackerOptions Options(std::optional<double> prior_deg) {
  TrackerOptions o;
  o.particles = 1000;
  o.initial_headings = search::HeadingRange{prior_deg, 10.0};
  return o;
}

TEST(ParticleFilter, ConvergesAlongADrive) {
  World w;
  ParticleFilter filter(Options(35.0), w.size_px, w.size_px, kTile, kMpp);
  Belief b = filter.Step(std::nullopt, w.Score(), w.Global());
  EXPECT_TRUE(b.global_search);
  for (int i = 0; i < 30; ++i) {
    const Odometry o = w.Move(2.0, i < 15 ? 0.0 : 3.0);
    b = filter.Step(o, w.Score(), w.Global());
    if (i >= 10) {
      EXPECT_LT(w.Error(b), 2.0) << "frame " << i;
      EXPECT_LT(std::abs(HeadingDiff(b.heading_deg, w.truth.heading)), 3.0) << "frame " << i;
      EXPECT_TRUE(b.converged) << "frame " << i;
    }
  }
}

TEST(ParticleFilter, TheHeadingUnknownConverges) {
  World w;
  ParticleFilter filter(Options(std::nullopt), w.size_px, w.size_px, kTile, kMpp);
  Belief b = filter.Step(std::nullopt, w.Score(), w.Global());
  for (int i = 0; i < 15; ++i) b = filter.Step(w.Move(2.0, 1.0), w.Score(), w.Global());
  EXPECT_LT(w.Error(b), 2.0);
  EXPECT_LT(std::abs(HeadingDiff(b.heading_deg, w.truth.heading)), 3.0);
  EXPECT_TRUE(b.converged);
}

TEST(ParticleFilter, AKidnappingIsFoundAndRecovered) {
  World w;
  ParticleFilter filter(Options(35.0), w.size_px, w.size_px, kTile, kMpp);
  Belief b = filter.Step(std::nullopt, w.Score(), w.Global());
  for (int i = 0; i < 20; ++i) b = filter.Step(w.Move(2.0, 0.0), w.Score(), w.Global());
  ASSERT_LT(w.Error(b), 2.0);
  // Teleported 120 px away; the odometry says it drove on as before.
  w.truth.x += 120;
  w.truth.y -= 40;
  bool reseeded = false;
  int recovered_at = -1;
  for (int i = 0; i < 20; ++i) {
    b = filter.Step(w.Move(2.0, 0.0), w.Score(), w.Global());
    reseeded = reseeded || b.reseeded;
    if (recovered_at < 0 && w.Error(b) < 3.0) recovered_at = i;
  }
  EXPECT_TRUE(reseeded);
  EXPECT_GE(recovered_at, 0) << "not relocalised within 20 frames of the kidnapping";
  EXPECT_LT(w.Error(b), 2.0);
  EXPECT_TRUE(b.converged);
}

TEST(ParticleFilter, TheMotionModelAloneDriftsWhereTheFilterDoesNot) {
  // Odometry as a real vehicle's: 4% long and a yaw-rate bias of 0.4 degrees a frame.
  World w;
  ParticleFilter filter(Options(35.0), w.size_px, w.size_px, kTile, kMpp);
  ParticleFilter dead(Options(35.0), w.size_px, w.size_px, kTile, kMpp);
  Belief b = filter.Step(std::nullopt, w.Score(), w.Global());
  Belief d = dead.Step(std::nullopt, w.Score(), w.Global());
  for (int i = 0; i < 50; ++i) {
    Odometry o = w.Move(2.0, i % 20 < 10 ? 2.0 : -2.0);
    o.forward_m *= 1.04;
    o.turn_deg += 0.4;
    b = filter.Step(o, w.Score(), w.Global());
    d = dead.Step(o, {}, {});  // motion only
    EXPECT_FALSE(d.measured);
  }
  EXPECT_GT(w.Error(d), 10.0);
  EXPECT_LT(w.Error(b), 2.0);
}

TEST(ParticleFilter, AConvergedFrameCostsTheSameOnAnyMapSize) {
  std::vector<std::size_t> per_frame;
  for (int size : {320, 2304}) {
    World w;
    w.size_px = size;
    ParticleFilter filter(Options(35.0), size, size, kTile, kMpp);
    filter.Step(std::nullopt, w.Score(), w.Global());
    for (int i = 0; i < 10; ++i) filter.Step(w.Move(2.0, 0.0), w.Score(), w.Global());
    w.scored = 0;
    const Belief b = filter.Step(w.Move(2.0, 0.0), w.Score(), w.Global());
    ASSERT_TRUE(b.converged);
    per_frame.push_back(w.scored);
  }
  EXPECT_LT(per_frame[0], 20000u);
  EXPECT_LT(per_frame[1], 20000u);
}

TEST(ParticleFilter, BadOptionsNameTheirField) {
  TrackerOptions o;
  o.particles = 3;
  EXPECT_NE(testing::ErrorOf([&] { ValidateTrackerOptions(o); }).find("`particles`"), std::string::npos);
  o = TrackerOptions{};
  o.temperature = 0;
  EXPECT_NE(testing::ErrorOf([&] { ValidateTrackerOptions(o); }).find("`temperature`"), std::string::npos);
  o = TrackerOptions{};
  o.reseed_share = 2;
  EXPECT_NE(testing::ErrorOf([&] { ValidateTrackerOptions(o); }).find("`reseed_share`"), std::string::npos);
  // The quantile a drive tracker narrows the supports to once converged.
  ParticleFilter filter(Options(35.0), 128, 128, kTile, kMpp);
  EXPECT_NE(testing::ErrorOf([&] { filter.set_support_heading_quantile(0.0); }).find("`support_heading_quantile`"),
            std::string::npos);
  filter.set_support_heading_quantile(0.99);
}

TEST(ParticleFilter, OdometryFromVelocitiesAveragesTheTwoFrames) {
  const Odometry o = OdometryFromVelocities(10, 0, 0.1, 12, 1, 0.3, 0.5);
  EXPECT_DOUBLE_EQ(o.forward_m, 5.5);
  EXPECT_DOUBLE_EQ(o.left_m, 0.25);
  EXPECT_NEAR(o.turn_deg, RadToDeg(0.1), 1e-12);
  EXPECT_NEAR(o.turn_uncertainty_deg, RadToDeg(0.05), 1e-12);  // the rate changed by 0.2 rad/s over 0.5 s
  EXPECT_EQ(OdometryFromVelocities(10, 0, 0, 10, 0, 0, -1).forward_m, 0.0);  // time went backwards: no motion
}

}  // namespace
}  // namespace ecml::track
