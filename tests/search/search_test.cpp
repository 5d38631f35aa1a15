#include "ecml/search/search.h"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>
#include <string>
#include <tuple>

#include "ecml/core/error.h"
#include "ecml/search/search_kind.h"
#include "synthetic_energy.h"

namespace ecml::search {
namespace {

using testing::SyntheticEnergy;
using testing::Well;

/// The brute-force optimum over the grid.
std::tuple<int, int, int, float> BruteForceOptimum(const SyntheticEnergy& e, const PoseGrid& grid) {
  std::tuple<int, int, int, float> best{0, 0, 0, 1e30f};
  for (int h = 0; h < grid.num_headings(); ++h)
    for (int y = grid.y_min(); y <= grid.y_max(); ++y)
      for (int x = grid.x_min(); x <= grid.x_max(); ++x) {
        const float v = e.At(x, y, grid.HeadingDeg(h));
        if (v < std::get<3>(best)) best = {x, y, h, v};
      }
  return best;
}

std::set<std::tuple<int, int, double>> UniquePoses(const SearchResult& r) {
  std::set<std::tuple<int, int, double>> poses;
  for (const ScoredPose& s : r.scored) poses.insert({s.x_px, s.y_px, s.heading_deg});
  return poses;
}

TEST(SearchEnergies, ExhaustiveScoresEveryPoseOnceAndFindsTheBruteForceOptimum) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{20.3, 11.7, 33.0, 1.0, 4.0, 5.0}};
  e.noise = 0.05;
  const PoseGrid grid(40, 30, 8, HeadingRange{30.0, 10.0});
  SearchOptions options;
  options.method = SearchMethod::kExhaustive;
  options.batch_size = 97;
  const SearchResult r = SearchEnergies(e.Fn(), grid, options);
  EXPECT_EQ(r.pairs_scored, grid.size());
  EXPECT_EQ(r.grid_size, grid.size());
  EXPECT_EQ(UniquePoses(r).size(), grid.size());
  const auto [bx, by, bh, bv] = BruteForceOptimum(e, grid);
  EXPECT_EQ(r.best.x_px, bx);
  EXPECT_EQ(r.best.y_px, by);
  EXPECT_NEAR(RadToDeg(r.best.heading_rad), grid.HeadingDeg(bh), 1e-9);
  EXPECT_EQ(r.energy, bv);
  EXPECT_EQ(r.scored[r.best_index].energy, bv);
  for (const ScoredPose& s : r.scored) EXPECT_EQ(s.weight, 1.0f);
}

TEST(SearchEnergies, ProgressIsReportedPerStageUpToItsTotalAndDrawsNothingItself) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{20.3, 11.7, 33.0, 1.0, 4.0, 5.0}};
  const PoseGrid grid(40, 30, 8, HeadingRange{30.0, 10.0});
  for (SearchMethod method : {SearchMethod::kExhaustive, SearchMethod::kTwoStage}) {
    std::vector<std::string> stages;
    std::map<std::string, std::pair<std::size_t, std::size_t>> last;  // stage -> (done, total)
    std::size_t calls = 0;
    SearchOptions options;
    options.method = method;
    options.batch_size = 97;
    options.progress = [&](const std::string& stage, std::size_t done, std::size_t total) {
      if (stages.empty() || stages.back() != stage) stages.push_back(stage);
      EXPECT_GE(done, last[stage].first) << stage;  // never backwards
      EXPECT_LE(done, total) << stage;
      last[stage] = {done, total};
      ++calls;
    };
    ::testing::internal::CaptureStderr();
    const SearchResult r = SearchEnergies(e.Fn(), grid, options);
    EXPECT_EQ(::testing::internal::GetCapturedStderr(), "");  // the caller draws, not the library
    std::size_t scored = 0;
    for (const auto& [stage, dt] : last) {
      EXPECT_EQ(dt.first, dt.second) << stage << " ended short of its total";
      scored += dt.first;
    }
    EXPECT_EQ(scored, r.pairs_scored);
    EXPECT_GT(calls, 2u);
    if (method == SearchMethod::kExhaustive)
      EXPECT_EQ(stages, std::vector<std::string>{"exhaustive search"});
    else
      EXPECT_EQ(stages, (std::vector<std::string>{"coarse search", "refinement"}));
  }
}

TEST(SearchEnergies, BatchesRespectTheBatchSizeAndComeSortedByHeadingRowColumn) {
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{10, 10, 0}};
  const PoseGrid grid(30, 30, 8, HeadingRange{0.0, 4.0});
  for (SearchMethod method : {SearchMethod::kExhaustive, SearchMethod::kTwoStage}) {
    SearchOptions options;
    options.method = method;
    options.batch_size = 50;
    std::size_t calls = 0;
    SearchEnergies(
        [&](const std::vector<GridPose>& batch) {
          ++calls;
          EXPECT_LE(batch.size(), 50u);
          EXPECT_FALSE(batch.empty());
          for (std::size_t i = 1; i < batch.size(); ++i)
            EXPECT_LT(std::tie(batch[i - 1].heading_index, batch[i - 1].y_px, batch[i - 1].x_px),
                      std::tie(batch[i].heading_index, batch[i].y_px, batch[i].x_px));
          for (const GridPose& p : batch) EXPECT_DOUBLE_EQ(p.heading_deg, grid.HeadingDeg(p.heading_index));
          return e.Fn()(batch);
        },
        grid, options);
    EXPECT_GT(calls, 1u);
  }
}

// The paper's claim (Sec. III-D), checked against brute force on many seeded scenes: with a
// clear peak (a smooth basin plus noise), the two-stage search returns the exhaustive optimum.
TEST(SearchEnergies, TwoStageFindsTheExhaustiveOptimumOnClearPeaks) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int trials = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int d = 8;
    const int w = 24 + static_cast<int>(unit(rng) * 40), h = 24 + static_cast<int>(unit(rng) * 40);
    const bool full_circle = trial % 4 == 0;
    const double prior = unit(rng) * 360.0 - 180.0;
    const HeadingRange headings = full_circle ? HeadingRange{std::nullopt, 10.0} : HeadingRange{prior, 10.0};
    const PoseGrid grid(w, h, d, headings);
    SyntheticEnergy e;
    e.seed = static_cast<std::uint64_t>(trial) + 1;
    e.noise = 0.03;
    // The true pose, anywhere on the grid (also on its borders); a weaker distractor well.
    const double tx = grid.x_min() + unit(rng) * (grid.num_x() - 1);
    const double ty = grid.y_min() + unit(rng) * (grid.num_y() - 1);
    const double th = full_circle ? unit(rng) * 360.0 : prior + (unit(rng) * 20.0 - 10.0);
    e.wells = std::vector<Well>{Well{tx, ty, th, 1.0, 3.0 + unit(rng) * 3.0, 3.0 + unit(rng) * 3.0},
               Well{grid.x_min() + unit(rng) * grid.num_x(), grid.y_min() + unit(rng) * grid.num_y(),
                    th + 40.0, 0.6, 3.0, 4.0}};

    SearchOptions exhaustive;
    exhaustive.method = SearchMethod::kExhaustive;
    SearchOptions two_stage;  // paper defaults: m = 3, n = 2, k = 10
    const SearchResult ex = SearchEnergies(e.Fn(), grid, exhaustive);
    const SearchResult ts = SearchEnergies(e.Fn(), grid, two_stage);
    EXPECT_EQ(ts.best.x_px, ex.best.x_px) << "trial " << trial;
    EXPECT_EQ(ts.best.y_px, ex.best.y_px) << "trial " << trial;
    EXPECT_NEAR(ts.best.heading_rad, ex.best.heading_rad, 1e-12) << "trial " << trial;
    EXPECT_EQ(ts.energy, ex.energy) << "trial " << trial;
    EXPECT_LT(ts.pairs_scored * 4, ex.pairs_scored) << "trial " << trial;
    ++trials;
  }
  EXPECT_EQ(trials, 40);
}

TEST(SearchEnergies, TwoStageScoresEachPoseOnceAndItsWeightsCoverTheGrid) {
  for (const HeadingRange& headings : {HeadingRange{15.0, 10.0}, HeadingRange{std::nullopt, 0.0},
                                       HeadingRange{15.0, 7.0}}) {
    SyntheticEnergy e;
    e.wells = std::vector<Well>{Well{20, 20, 15}, Well{40, 30, 200}};
    e.noise = 0.1;
    const PoseGrid grid(64, 48, 16, headings);
    for (int m : {1, 2, 3, 4}) {
      for (int n : {1, 2, 3, 7}) {
        SearchOptions options;
        options.stride_px = m;
        options.stride_deg = n;
        options.top_k = 5;
        const SearchResult r = SearchEnergies(e.Fn(), grid, options);
        EXPECT_EQ(UniquePoses(r).size(), r.scored.size()) << "m " << m << " n " << n;
        // The coarse lattice: ceil(nx / m) * ceil(ny / m) * coarse headings.
        const std::size_t cx = static_cast<std::size_t>((grid.num_x() + m - 1) / m);
        const std::size_t cy = static_cast<std::size_t>((grid.num_y() + m - 1) / m);
        const std::size_t max_refine = 5u * static_cast<std::size_t>((2 * m - 1) * (2 * m - 1) * (2 * n - 1));
        EXPECT_GE(r.pairs_scored, cx * cy);
        EXPECT_LE(r.pairs_scored, cx * cy * static_cast<std::size_t>((grid.num_headings() + n - 1) / n + 1) + max_refine);
        double weights = 0;
        for (const ScoredPose& s : r.scored) {
          EXPECT_GE(s.weight, 1.0f);
          weights += s.weight;
        }
        EXPECT_DOUBLE_EQ(weights, static_cast<double>(grid.size())) << "m " << m << " n " << n;
        for (const ScoredPose& s : r.scored) EXPECT_GE(s.energy, r.energy);
      }
    }
  }
}

TEST(SearchEnergies, TwoStageRefinesAroundTheTopKAtOnePixel) {
  // One well: the refinement fills every pose within +-(m-1) px, +-(n-1) deg of the best seed.
  SyntheticEnergy e;
  e.wells = std::vector<Well>{Well{30, 30, 0, 1.0, 5.0, 5.0}};
  const PoseGrid grid(64, 64, 8, HeadingRange{0.0, 10.0});
  SearchOptions options;
  options.top_k = 1;
  const SearchResult r = SearchEnergies(e.Fn(), grid, options);
  const auto poses = UniquePoses(r);
  // The best coarse pose is (29 or 32, ...) on the lattice from x_min = 4 at stride 3: (31, 31, 0).
  for (int dx = -2; dx <= 2; ++dx)
    for (int dy = -2; dy <= 2; ++dy)
      for (int dh = -1; dh <= 1; ++dh) EXPECT_EQ(poses.count({31 + dx, 31 + dy, 0.0 + dh}), 1u);
  EXPECT_EQ(r.best.x_px, 30);
  EXPECT_EQ(r.best.y_px, 30);
  EXPECT_EQ(r.best.heading_rad, 0.0);
}

TEST(SearchEnergies, NonFiniteEnergyIsAnError) {
  const PoseGrid grid(20, 20, 8, HeadingRange{0.0, 1.0});
  try {
    SearchEnergies([](const std::vector<GridPose>& b) { return std::vector<float>(b.size(), NAN); }, grid, {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite energy"), std::string::npos) << e.what();
  }
}

TEST(SearchEnergies, InvalidOptionsAreErrors) {
  const PoseGrid grid(20, 20, 8, HeadingRange{0.0, 1.0});
  SyntheticEnergy e;
  SearchOptions o;
  o.stride_px = 0;
  try {
    SearchEnergies(e.Fn(), grid, o);
    FAIL() << "no error";
  } catch (const Error& err) {
    EXPECT_STREQ(err.what(), "search stride 0 px: must be >= 1");
  }
  o = {};
  o.top_k = 0;
  EXPECT_THROW(SearchEnergies(e.Fn(), grid, o), Error);
  o = {};
  o.batch_size = 0;
  EXPECT_THROW(SearchEnergies(e.Fn(), grid, o), Error);
  EXPECT_EQ(e.calls, 0);
}

// The searches a user names: one table for localize, validation, eval and Python.
TEST(SearchKind, ParsesItsNames) {
  EXPECT_EQ(SearchMethodName(SearchMethod::kTwoStage), "two-stage");
  EXPECT_EQ(SearchMethodName(SearchMethod::kExhaustive), "exhaustive");
  EXPECT_EQ(ParseName<SearchKind>("two-stage", "search"), SearchKind::kTwoStage);
  EXPECT_EQ(ParseName<SearchKind>("cascade", "search"), SearchKind::kCascade);
  EXPECT_EQ(NameOf(SearchKind::kExhaustive), "exhaustive");
  EXPECT_EQ(ParseName<PrecisionChoice>("bf16", "precision"), PrecisionChoice::kBf16);
  try {
    ParseName<SearchKind>("greedy", "`search`");
    FAIL() << "no error";
  } catch (const Error& err) {
    EXPECT_STREQ(err.what(), "`search`: 'greedy' is not 'two-stage', 'exhaustive' or 'cascade'");
  }
}

}  // namespace
}  // namespace ecml::search
