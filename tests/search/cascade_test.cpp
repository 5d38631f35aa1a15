// The cascade search on synthetic energies: a blurred proposal energy (its wells wider and
// shifted by a pixel or two) and a sharp scorer with the true optimum. The cascade must find the
// scorer's exhaustive optimum while the scorer sees a small share of the grid, keep its
// proposals distinct, and account for every pose it scored.
#include "ecml/search/cascade.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <tuple>

#include "ecml/core/error.h"
#include "synthetic_energy.h"

namespace ecml::search {
namespace {

using testing::SyntheticEnergy;
using testing::Well;

TEST(CascadeSearch, FindsTheScorersExhaustiveOptimumFromBlurredProposals) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int trial = 0; trial < 30; ++trial) {
    const PoseGrid grid(80, 72, 8, HeadingRange{unit(rng) * 360.0 - 180.0, 10.0});
    const double tx = grid.x_min() + unit(rng) * (grid.num_x() - 1), ty = grid.y_min() + unit(rng) * (grid.num_y() - 1);
    const double th = grid.HeadingDeg(0) + unit(rng) * (grid.num_headings() - 1);
    double dx = 0, dy = 0;  // a distractor well, far from the truth
    do {
      dx = grid.x_min() + unit(rng) * (grid.num_x() - 1), dy = grid.y_min() + unit(rng) * (grid.num_y() - 1);
    } while (std::hypot(dx - tx, dy - ty) < 20);
    SyntheticEnergy scorer, proposal;
    scorer.seed = proposal.seed = static_cast<std::uint64_t>(trial) + 1;
    scorer.noise = 0.02;
    proposal.noise = 0.01;
    scorer.wells = {Well{tx, ty, th, 1.0, 2.0, 2.0}, Well{dx, dy, th, 0.5, 2.0, 2.0}};
    // The proposal energy ranks a distractor first, and puts the truth 2 px and 1 deg off.
    proposal.wells = {Well{tx + 2, ty - 1, th + 1, 0.8, 5.0, 6.0}, Well{dx, dy, th, 0.9, 5.0, 6.0}};

    SearchOptions exhaustive;
    exhaustive.method = SearchMethod::kExhaustive;
    const SearchResult ex = SearchEnergies(scorer.Fn(), grid, exhaustive);
    CascadeOptions c;
    c.proposal_weight = 0;  // the scorer alone answers
    c.pose = CascadePose::kRefined;
    c.proposals = 4;
    c.radius_px = 4;
    c.radius_deg = 2;
    c.nms_px = 6;
    const CascadeResult cr = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
    EXPECT_EQ(cr.result.best.x_px, ex.best.x_px) << "trial " << trial;
    EXPECT_EQ(cr.result.best.y_px, ex.best.y_px) << "trial " << trial;
    EXPECT_NEAR(cr.result.best.heading_rad, ex.best.heading_rad, 1e-12) << "trial " << trial;
    ASSERT_EQ(cr.stages.size(), 2u);
    EXPECT_EQ(cr.stages[0].pairs, grid.size());
    EXPECT_EQ(cr.stages[1].pairs, cr.result.scored.size());
    EXPECT_LE(cr.result.scored.size(), static_cast<std::size_t>(4 * 9 * 9 * 5));
    EXPECT_LT(cr.result.scored.size() * 20, grid.size());
    EXPECT_EQ(cr.result.pairs_scored, grid.size() + cr.result.scored.size());
    EXPECT_GT(cr.coverage, 0.0);
    EXPECT_LE(cr.coverage, 1.0 + 1e-9);
    // Each scored pose once; proposals distinct.
    std::set<std::tuple<int, int, double>> unique;
    for (const ScoredPose& s : cr.result.scored) unique.insert({s.x_px, s.y_px, s.heading_deg});
    EXPECT_EQ(unique.size(), cr.result.scored.size());
    ASSERT_EQ(cr.proposals.size(), 4u);
    for (std::size_t a = 0; a < cr.proposals.size(); ++a)
      for (std::size_t b = a + 1; b < cr.proposals.size(); ++b)
        EXPECT_GE(std::hypot(cr.proposals[a].x_px - cr.proposals[b].x_px, cr.proposals[a].y_px - cr.proposals[b].y_px),
                  6.0);
  }
}

TEST(CascadeSearch, CoverageIsTheProposalMassOnTheRefinedPoses) {
  // One sharp proposal well: at a low temperature nearly all its mass is in the refined block;
  // at a very high one the mass is uniform and coverage is the refined share of the grid.
  const PoseGrid grid(40, 40, 8, HeadingRange{0.0, 2.0});
  SyntheticEnergy proposal, scorer;
  proposal.wells = {Well{20, 20, 0, 5.0, 1.0, 1.0}};
  scorer.wells = proposal.wells;
  CascadeOptions c;
  c.proposals = 1;
  c.radius_px = 2;
  c.radius_deg = 1;
  c.proposal_temperature = 0.05;
  CascadeResult cr = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_GT(cr.coverage, 0.99);
  c.proposal_temperature = 1e6;
  cr = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_NEAR(cr.coverage, static_cast<double>(cr.result.scored.size()) / grid.size(), 1e-4);
  EXPECT_EQ(cr.result.scored.size(), 5u * 5u * 3u);
}

TEST(CascadeConfidence, IsTheProposalMassNearTheCascadesBestPose) {
  // A sharp proposal well at (20, 20); the scorer puts its optimum there too, or 10 px away.
  const PoseGrid grid(40, 40, 8, HeadingRange{0.0, 2.0});
  SyntheticEnergy proposal, agreeing, disagreeing;
  proposal.wells = {Well{20, 20, 0, 5.0, 1.0, 1.0}, Well{30, 20, 0, 4.9, 1.0, 1.0}};
  agreeing.wells = {Well{20, 20, 0, 1.0, 1.0, 1.0}};
  disagreeing.wells = {Well{30, 20, 0, 1.0, 1.0, 1.0}};
  CascadeOptions c;
  c.proposals = 2;
  c.nms_px = 4;
  const CascadeResult a = CascadeSearch(proposal.Fn(), agreeing.Fn(), grid, SearchOptions{}, c);
  const CascadeResult d = CascadeSearch(proposal.Fn(), disagreeing.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(a.result.best.x_px, 20);
  EXPECT_EQ(d.result.best.x_px, 30);
  // At a low temperature nearly all proposal mass sits at the deeper well, 20 px: 1.83 m/px puts
  // the other well 18 m away, outside the 5 m confidence radius.
  EXPECT_GT(CascadeConfidence(a, 1.83, 0.05), 0.8);
  EXPECT_LT(CascadeConfidence(d, 1.83, 0.05), 0.2);
  const double both = CascadeConfidence(a, 1.83, 0.05) + CascadeConfidence(d, 1.83, 0.05);
  EXPECT_LE(both, 1.0 + 1e-9);
}

TEST(CascadeSearch, InvalidOptionsAndNonFiniteEnergiesAreErrors) {
  const PoseGrid grid(20, 20, 8, HeadingRange{0.0, 1.0});
  SyntheticEnergy e;
  e.wells = {Well{10, 10, 0}};
  const auto bad = [&](auto mutate) {
    CascadeOptions c;
    mutate(c);
    EXPECT_THROW(CascadeSearch(e.Fn(), e.Fn(), grid, SearchOptions{}, c), Error);
  };
  bad([](CascadeOptions& c) { c.proposals = 0; });
  bad([](CascadeOptions& c) { c.radius_px = -1; });
  bad([](CascadeOptions& c) { c.radius_deg = -1; });
  bad([](CascadeOptions& c) { c.nms_px = -1; });
  bad([](CascadeOptions& c) { c.proposal_temperature = 0; });
  bad([](CascadeOptions& c) { c.scorer_temperature = 0; });
  bad([](CascadeOptions& c) { c.proposal_weight = -1; });
  const PoseEnergyFn nan = [](const std::vector<GridPose>& p) {
    return std::vector<float>(p.size(), std::numeric_limits<float>::quiet_NaN());
  };
  EXPECT_THROW(CascadeSearch(nan, e.Fn(), grid, SearchOptions{}, CascadeOptions{}), Error);
  EXPECT_THROW(CascadeSearch(e.Fn(), nan, grid, SearchOptions{}, CascadeOptions{}), Error);
}

// Pooled refinement: each refined pose's energy is E_s / T_s + w E_p / T_p. Two proposals, the
// scorer preferring the proposal energy's second well: alone it picks that one; pooled with a
// weight that makes the proposal energy dominate, the first. The same poses are refined.
TEST(CascadeSearch, PoolingWeighsTheProposalEnergyIntoTheRefinedPoses) {
  const PoseGrid grid(60, 40, 8, HeadingRange{0.0, 2.0});
  SyntheticEnergy proposal, scorer;
  proposal.wells = {Well{15, 20, 0, 3.0, 2.0, 2.0}, Well{45, 20, 0, 2.0, 2.0, 2.0}};
  scorer.wells = {Well{15, 20, 0, 1.0, 2.0, 2.0}, Well{45, 20, 0, 1.5, 2.0, 2.0}};
  CascadeOptions c;
  c.proposal_weight = 0;
  c.pose = CascadePose::kRefined;
  c.proposals = 2;
  c.proposal_temperature = 0.5;
  c.scorer_temperature = 2.0;
  const CascadeResult alone = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(alone.result.best.x_px, 45);
  c.proposal_weight = 1.0;
  const CascadeResult pooled = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(pooled.result.best.x_px, 15);
  EXPECT_EQ(pooled.result.best.y_px, 20);
  ASSERT_EQ(pooled.result.scored.size(), alone.result.scored.size());
  std::vector<GridPose> poses;
  for (const ScoredPose& s : pooled.result.scored)
    poses.push_back(grid.Pose(s.x_px, s.y_px, static_cast<int>(std::lround(s.heading_deg - grid.HeadingDeg(0)))));
  const std::vector<float> e_s = scorer.Fn()(poses), e_p = proposal.Fn()(poses);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    EXPECT_EQ(pooled.result.scored[k].x_px, alone.result.scored[k].x_px);
    EXPECT_NEAR(pooled.result.scored[k].energy, e_s[k] / 2.0 + e_p[k] / 0.5, 1e-4) << k;
  }
}

// CascadePose::kProposal: the scorer picks the hypothesis by its posterior mass, the proposal
// energy places it. Near the first proposal the scorer's well is 2 px and 1 px off the proposal's
// own minimum: `refined` answers at the scorer's well, `proposal` at the proposal's pose. When the
// scorer prefers the second proposal, the answer is that proposal's pose (heading included).
TEST(CascadeSearch, ProposalPoseTakesTheChosenHypothesisAtTheProposalsOwnPose) {
  const PoseGrid grid(60, 40, 8, HeadingRange{0.0, 2.0});
  SyntheticEnergy proposal, scorer;
  proposal.wells = {Well{15, 20, 0, 3.0, 2.0, 2.0}, Well{45, 20, 1, 2.0, 2.0, 2.0}};
  scorer.wells = {Well{17, 19, 0, 2.0, 2.0, 2.0}, Well{45, 21, 1, 1.0, 2.0, 2.0}};
  CascadeOptions c;
  c.proposal_weight = 0;  // the scorer's energy alone picks
  c.pose = CascadePose::kRefined;
  c.proposals = 2;
  const CascadeResult refined = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(refined.result.best.x_px, 17);
  EXPECT_EQ(refined.result.best.y_px, 19);
  ASSERT_EQ(refined.proposals.size(), 2u);
  ASSERT_EQ(refined.proposal_mass.size(), 2u);
  EXPECT_NEAR(refined.proposal_mass[0] + refined.proposal_mass[1], 1.0, 1e-12);
  EXPECT_GT(refined.proposal_mass[0], 0.5);
  EXPECT_EQ(refined.chosen_proposal, 0u);

  c.pose = CascadePose::kProposal;
  const CascadeResult chosen = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(chosen.result.best.x_px, 15);
  EXPECT_EQ(chosen.result.best.y_px, 20);
  EXPECT_NEAR(chosen.result.best.heading_rad, 0.0, 1e-12);
  const ScoredPose& b = chosen.result.scored.at(chosen.result.best_index);
  EXPECT_EQ(b.x_px, 15);
  EXPECT_EQ(b.y_px, 20);
  EXPECT_EQ(chosen.result.energy, b.energy);
  EXPECT_EQ(chosen.result.scored.size(), refined.result.scored.size());  // the same poses refined
  EXPECT_EQ(chosen.proposal_mass, refined.proposal_mass);

  scorer.wells[1].depth = 4.0;  // the scorer now prefers the second proposal by far
  const CascadeResult second = CascadeSearch(proposal.Fn(), scorer.Fn(), grid, SearchOptions{}, c);
  EXPECT_EQ(second.chosen_proposal, 1u);
  EXPECT_GT(second.proposal_mass[1], 0.5);
  EXPECT_EQ(second.result.best.x_px, 45);
  EXPECT_EQ(second.result.best.y_px, 20);
  EXPECT_NEAR(second.result.best.heading_rad, DegToRad(1.0), 1e-12);

  EXPECT_EQ(ParseCascadePose("proposal"), CascadePose::kProposal);
  EXPECT_EQ(ParseCascadePose(CascadePoseName(CascadePose::kRefined)), CascadePose::kRefined);
  EXPECT_THROW(ParseCascadePose("best"), Error);
}

TEST(CascadeOptions, PooledProposalsAreAtOneAndTheRefinedPosteriorFollowsTheWeight) {
  CascadeOptions c;
  EXPECT_EQ(c.proposal_weight, 1.0);  // the defaults: pooled, the proposal's pose
  EXPECT_EQ(c.pose, CascadePose::kProposal);
  c.proposal_weight = 0;
  c.proposals = 4;
  c.proposal_temperature = 0.3;
  const CascadeOptions pooled = WithPooledProposals(c, 1.7);
  EXPECT_EQ(pooled.proposal_temperature, 1.0);
  EXPECT_EQ(pooled.scorer_temperature, 1.7);
  EXPECT_EQ(pooled.proposals, 4);
  // The scorer's energy alone: its own temperature; pooled with the proposals': 1.
  EXPECT_EQ(RefinedPosteriorTemperature(pooled), 1.7);
  CascadeOptions weighted = pooled;
  weighted.proposal_weight = 0.5;
  EXPECT_EQ(RefinedPosteriorTemperature(weighted), 1.0);
}

TEST(DistinctMinima, KeepsTheBestPosesApartInPosition) {
  const std::vector<GridPose> poses = {{0, 0, 0, 0}, {1, 0, 1, 1}, {10, 0, 0, 0}, {10, 3, 0, 0}, {30, 30, 0, 0}};
  const std::vector<float> energies = {-5, -4, -3, -2, -1};
  EXPECT_EQ(DistinctMinima(poses, energies, 3, 5), (std::vector<std::size_t>{0, 2, 4}));
  EXPECT_EQ(DistinctMinima(poses, energies, 2, 0), (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(DistinctMinima(poses, energies, 10, 5).size(), 3u);
}

}  // namespace
}  // namespace ecml::search
