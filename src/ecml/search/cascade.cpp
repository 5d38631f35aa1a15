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
  const MapPose& b = cascade.result.best;
  const double best_deg = RadToDeg(b.heading_rad);
  const std::vector<ScoredPose>& proposed = cascade.proposed;
  for (std::size_t i = 0; i < proposed.size(); ++i) {
    const ScoredPose& s = proposed[i];
    if (s.x_px == b.x_px && s.y_px == b.y_px && std::abs(WrapDeg(s.heading_deg - best_deg)) < 1e-6)
      return ComputePosterior(proposed, i, mpp, proposal_temperature).confidence;
  }
  ECML_CHECK(false, "the cascade's best pose is not among its proposal poses");
  return 0.0;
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

  // Stage 1: the proposal energy over every pose of the grid, heading by heading: `proposed` in
  // heading, row, column order, so that proposed[i] is the pose whose grid.Key is i.
  std::vector<ScoredPose>& proposed = out.proposed;
  proposed.reserve(grid.size());
  const std::size_t positions = static_cast<std::size_t>(grid.num_x()) * static_cast<std::size_t>(grid.num_y());
  {
    std::vector<GridPose> heading_poses;
    const int batch = std::max<int>(options.batch_size, static_cast<int>(std::min<std::size_t>(positions, 1 << 16)));
    for (int h = 0; h < grid.num_headings(); ++h) {
      grid.HeadingPoses(h, &heading_poses);
      ScorePoses(proposal, heading_poses, batch, &proposed);
    }
  }
  out.stages.push_back({"proposal", proposed.size(), SecondsSince(start)});

  // The N distinct minima. A suppression radius of a pixel or more never keeps two headings of
  // one position, so each position's lowest energy (its first heading on ties) stands for it.
  const auto refine_start = std::chrono::steady_clock::now();
  std::vector<std::size_t> candidates;  // indices into `proposed`, increasing
  if (cascade.nms_px >= 1) {
    candidates.resize(positions);
    for (std::size_t i = 0; i < proposed.size(); ++i) {
      std::size_t& best = candidates[i % positions];
      if (i < positions || proposed[i].energy < proposed[best].energy) best = i;
    }
    std::sort(candidates.begin(), candidates.end());  // ties then fall as over every pose
  } else {
    candidates.resize(proposed.size());
    std::iota(candidates.begin(), candidates.end(), std::size_t{0});
  }
  std::vector<GridPose> candidate_poses;
  std::vector<float> candidate_energies;
  candidate_poses.reserve(candidates.size());
  candidate_energies.reserve(candidates.size());
  for (std::size_t i : candidates) {
    candidate_poses.push_back(grid.PoseAt(i));
    candidate_energies.push_back(proposed[i].energy);
  }
  const std::vector<std::size_t> minima =
      DistinctMinima(candidate_poses, candidate_energies, cascade.proposals, cascade.nms_px);
  std::unordered_set<std::uint64_t> seen;
  std::vector<GridPose> neighbourhood;
  for (std::size_t k : minima) {
    const GridPose& seed = candidate_poses[k];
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
  std::vector<GridPose>().swap(candidate_poses);
  std::vector<float>().swap(candidate_energies);
  std::sort(neighbourhood.begin(), neighbourhood.end(), [](const GridPose& a, const GridPose& b) {
    return std::tie(a.heading_index, a.y_px, a.x_px) < std::tie(b.heading_index, b.y_px, b.x_px);
  });
  // How much of the proposal posterior the scorer looks at: its Boltzmann mass on the
  // neighbourhoods, summed here rather than from a probability per pose.
  float e_min = proposed.front().energy;
  for (const ScoredPose& s : proposed) e_min = std::min(e_min, s.energy);
  double z = 0.0, covered = 0.0;
  for (std::size_t i = 0; i < proposed.size(); ++i) {
    const double w = static_cast<double>(proposed[i].weight) *
                     std::exp(-(static_cast<double>(proposed[i].energy) - static_cast<double>(e_min)) /
                              cascade.proposal_temperature);
    z += w;
    if (seen.count(static_cast<std::uint64_t>(i))) covered += w;
  }
  out.coverage = covered / z;

  // Stage 2: the scorer on the neighbourhoods.
  SearchResult& r = out.result;
  {
    StageProgress bar(options, "cascade refinement", neighbourhood.size());
    ScorePoses(scorer, neighbourhood, options.batch_size, &r.scored, &bar);
  }
  out.stages.push_back({"refine", neighbourhood.size(), SecondsSince(refine_start)});
  SetBest(&r);
  r.pairs_scored = proposed.size() + r.scored.size();
  r.grid_size = grid.size();
  r.seconds = SecondsSince(start);
  return out;
}

}  // namespace ecml::search
