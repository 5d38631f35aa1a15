#include "ecml/search/cascade.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_set>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

double CascadeConfidence(const CascadeResult& cascade, double mpp, double proposal_temperature) {
  SearchResult dense;
  dense.scored = cascade.proposed;
  const MapPose& b = cascade.result.best;
  const double best_deg = RadToDeg(b.heading_rad);
  bool found = false;
  for (std::size_t i = 0; i < dense.scored.size() && !found; ++i) {
    const ScoredPose& s = dense.scored[i];
    if (s.x_px == b.x_px && s.y_px == b.y_px && std::abs(WrapDeg(s.heading_deg - best_deg)) < 1e-6) {
      dense.best_index = i;
      found = true;
    }
  }
  ECML_CHECK(found, "the cascade's best pose is not among its proposal poses");
  dense.best = b;
  return ComputePosterior(dense, mpp, proposal_temperature).confidence;
}

void ValidateCascadeOptions(const CascadeOptions& options) {
  if (options.proposals < 1) Fail("cascade proposals ", options.proposals, ": must be >= 1");
  if (options.radius_px < 0) Fail("cascade radius ", options.radius_px, " px: must be >= 0");
  if (options.radius_deg < 0) Fail("cascade radius ", options.radius_deg, " deg: must be >= 0");
  if (options.nms_px < 0) Fail("cascade suppression radius ", options.nms_px, " px: must be >= 0");
  if (!(options.proposal_temperature > 0) || !std::isfinite(options.proposal_temperature))
    Fail("cascade proposal temperature ", options.proposal_temperature, ": must be a positive number");
}

std::vector<std::size_t> DistinctMinima(const std::vector<GridPose>& poses, const std::vector<float>& energies,
                                        int count, int nms_px) {
  ECML_CHECK(poses.size() == energies.size(), poses.size(), " poses, ", energies.size(), " energies");
  std::vector<std::size_t> order(poses.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&energies](std::size_t a, std::size_t b) { return energies[a] < energies[b]; });
  std::vector<std::size_t> kept;
  const double r2 = static_cast<double>(nms_px) * nms_px;
  for (std::size_t i : order) {
    if (static_cast<int>(kept.size()) >= count) break;
    bool distinct = true;
    for (std::size_t k : kept) {
      const double dx = poses[i].x_px - poses[k].x_px, dy = poses[i].y_px - poses[k].y_px;
      if (dx * dx + dy * dy < r2) {
        distinct = false;
        break;
      }
    }
    if (distinct) kept.push_back(i);
  }
  return kept;
}

CascadeResult CascadeSearch(const PoseEnergyFn& proposal, const PoseEnergyFn& scorer, const PoseGrid& grid,
                            const SearchOptions& options, const CascadeOptions& cascade) {
  ValidateSearchOptions(options);
  ValidateCascadeOptions(cascade);
  const auto start = std::chrono::steady_clock::now();
  CascadeResult out;

  // Stage 1: the proposal energy over every pose of the grid.
  std::vector<GridPose> all;
  all.reserve(grid.size());
  for (int h = 0; h < grid.num_headings(); ++h)
    for (int y = grid.y_min(); y <= grid.y_max(); ++y)
      for (int x = grid.x_min(); x <= grid.x_max(); ++x) all.push_back(grid.Pose(x, y, h));
  std::vector<ScoredPose>& proposed = out.proposed;
  proposed.reserve(all.size());
  ScorePoses(proposal, all, std::max<int>(options.batch_size, static_cast<int>(std::min<std::size_t>(all.size(), 1 << 16))),
             &proposed);
  std::vector<float> energies(proposed.size());
  for (std::size_t i = 0; i < proposed.size(); ++i) energies[i] = proposed[i].energy;
  out.stages.push_back({"proposal", all.size(), SecondsSince(start)});

  // The N distinct minima and their neighbourhoods (each pose once).
  const auto refine_start = std::chrono::steady_clock::now();
  const std::vector<std::size_t> minima = DistinctMinima(all, energies, cascade.proposals, cascade.nms_px);
  std::unordered_set<std::uint64_t> seen;
  std::vector<GridPose> neighbourhood;
  for (std::size_t i : minima) {
    const GridPose& seed = all[i];
    out.proposals.push_back(seed);
    for (int dh = -cascade.radius_deg; dh <= cascade.radius_deg; ++dh) {
      const int h = grid.WrapHeadingIndex(seed.heading_index + dh);
      if (h < 0) continue;
      for (int y = seed.y_px - cascade.radius_px; y <= seed.y_px + cascade.radius_px; ++y)
        for (int x = seed.x_px - cascade.radius_px; x <= seed.x_px + cascade.radius_px; ++x)
          if (grid.ContainsPosition(x, y) && seen.insert(grid.Key(x, y, h)).second)
            neighbourhood.push_back(grid.Pose(x, y, h));
    }
  }
  std::sort(neighbourhood.begin(), neighbourhood.end(), [](const GridPose& a, const GridPose& b) {
    return std::tie(a.heading_index, a.y_px, a.x_px) < std::tie(b.heading_index, b.y_px, b.x_px);
  });
  // How much of the proposal posterior the scorer looks at.
  const std::vector<double> p = BoltzmannProbabilities(proposed, cascade.proposal_temperature);
  for (std::size_t i = 0; i < all.size(); ++i)
    if (seen.count(grid.Key(all[i].x_px, all[i].y_px, all[i].heading_index))) out.coverage += p[i];

  // Stage 2: the scorer on the neighbourhoods.
  SearchResult& r = out.result;
  {
    StageProgress bar(options, "cascade refinement", neighbourhood.size());
    ScorePoses(scorer, neighbourhood, options.batch_size, &r.scored, &bar);
  }
  out.stages.push_back({"refine", neighbourhood.size(), SecondsSince(refine_start)});
  SetBest(&r);
  r.pairs_scored = all.size() + r.scored.size();
  r.grid_size = grid.size();
  r.seconds = SecondsSince(start);
  return out;
}

}  // namespace ecml::search
