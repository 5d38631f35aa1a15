#include "ecml/search/cascade.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <unordered_set>
#include <utility>

#include "ecml/core/enum_names.h"
#include "ecml/core/error.h"

namespace ecml {
template <>
struct EnumNames<search::CascadePose> {
  static const std::vector<std::pair<search::CascadePose, std::string>>& Table() {
    static const std::vector<std::pair<search::CascadePose, std::string>> table{
        {search::CascadePose::kRefined, "refined"}, {search::CascadePose::kProposal, "proposal"}};
    return table;
  }
};
}  // namespace ecml

namespace ecml::search {
namespace {

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// The grid's heading index of a scored pose (the cascade's grids step 1 degree).
int HeadingIndex(const PoseGrid& grid, const ScoredPose& s) {
  return static_cast<int>(std::lround(s.heading_deg - grid.HeadingDeg(0)));
}

/// E_scorer / T_s + w E_proposal / T_p on each refined pose (CascadeOptions::proposal_weight).
/// `proposed` is in grid order (Key); a pose that is not among them (a large grid keeps only its
/// lowest proposal energies) takes the highest kept one, which is no higher than its own.
void PoolWithProposals(const PoseGrid& grid, const std::vector<ScoredPose>& proposed, const CascadeOptions& cascade,
                       std::vector<ScoredPose>* refined) {
  const auto key = [&grid](const ScoredPose& s) {
    return grid.Key(s.x_px, s.y_px, HeadingIndex(grid, s));
  };
  std::vector<std::uint64_t> keys;
  keys.reserve(proposed.size());
  float highest = -std::numeric_limits<float>::infinity();
  for (const ScoredPose& s : proposed) keys.push_back(key(s)), highest = std::max(highest, s.energy);
  for (ScoredPose& s : *refined) {
    const auto it = std::lower_bound(keys.begin(), keys.end(), key(s));
    const float e_p = it != keys.end() && *it == key(s) ? proposed[static_cast<std::size_t>(it - keys.begin())].energy
                                                        : highest;
    s.energy = static_cast<float>(static_cast<double>(s.energy) / cascade.scorer_temperature +
                                  cascade.proposal_weight * static_cast<double>(e_p) / cascade.proposal_temperature);
  }
}

/// CascadeResult::proposal_mass and chosen_proposal from the refined poses' posterior (at
/// RefinedPosteriorTemperature), each pose counted for its nearest proposal in position (the
/// first on ties); with CascadePose::kProposal the answer becomes the chosen proposal's own pose,
/// which is among the refined poses (the centre of its neighbourhood).
void WeighProposals(const PoseGrid& grid, const CascadeOptions& cascade, CascadeResult* out) {
  SearchResult& r = out->result;
  const std::vector<GridPose>& proposals = out->proposals;
  ECML_CHECK(!proposals.empty() && !r.scored.empty(), "the cascade has no proposals");
  const double t = RefinedPosteriorTemperature(cascade);
  const double e_min = static_cast<double>(r.energy);  // the lowest refined energy (SetBest)
  std::vector<double> mass(proposals.size(), 0.0);
  double z = 0.0;
  for (const ScoredPose& s : r.scored) {
    std::size_t nearest = 0;
    double d_nearest = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < proposals.size(); ++k) {
      const double dx = s.x_px - proposals[k].x_px, dy = s.y_px - proposals[k].y_px;
      if (dx * dx + dy * dy < d_nearest) d_nearest = dx * dx + dy * dy, nearest = k;
    }
    const double w = static_cast<double>(s.weight) * std::exp(-(static_cast<double>(s.energy) - e_min) / t);
    mass[nearest] += w;
    z += w;
  }
  for (double& m : mass) m /= z;
  out->chosen_proposal = static_cast<std::size_t>(std::max_element(mass.begin(), mass.end()) - mass.begin());
  out->proposal_mass = std::move(mass);
  if (cascade.pose != CascadePose::kProposal) return;
  const GridPose& p = proposals[out->chosen_proposal];
  for (std::size_t i = 0; i < r.scored.size(); ++i) {
    const ScoredPose& s = r.scored[i];
    if (s.x_px == p.x_px && s.y_px == p.y_px && HeadingIndex(grid, s) == p.heading_index) {
      SetBestAt(&r, i);
      return;
    }
  }
  Fail("the cascade did not refine its proposal at (", p.x_px, ", ", p.y_px, ") heading ", p.heading_deg, " deg");
}

}  // namespace

CascadePose ParseCascadePose(const std::string& name) { return ParseName<CascadePose>(name, "cascade pose"); }

std::string CascadePoseName(CascadePose pose) { return NameOf(pose); }

double CascadeConfidence(const CascadeResult& cascade, double mpp, double proposal_temperature) {
  const std::vector<ScoredPose>& proposed = cascade.proposed;
  ECML_CHECK(!proposed.empty() && !cascade.result.scored.empty(), "the cascade has no poses");
  // The grid's own heading of the best pose (a whole degree), not one back from radians.
  const ScoredPose& b = cascade.result.scored.at(cascade.result.best_index);
  return MassNear(proposed, cascade.proposed_sums, b.x_px, b.y_px, b.heading_deg, mpp, proposal_temperature);
}

CascadeOptions WithPooledProposals(CascadeOptions cascade, double scorer_temperature) {
  cascade.proposal_temperature = 1.0;
  cascade.scorer_temperature = scorer_temperature;
  return cascade;
}

double RefinedPosteriorTemperature(const CascadeOptions& cascade) {
  return cascade.proposal_weight > 0 ? 1.0 : cascade.scorer_temperature;
}

void ValidateCascadeOptions(const CascadeOptions& options) {
  if (options.proposals < 1) Fail("cascade proposals ", options.proposals, ": must be >= 1");
  if (options.radius_px < 0) Fail("cascade radius ", options.radius_px, " px: must be >= 0");
  if (options.radius_deg < 0) Fail("cascade radius ", options.radius_deg, " deg: must be >= 0");
  if (options.nms_px < 0) Fail("cascade suppression radius ", options.nms_px, " px: must be >= 0");
  if (!(options.proposal_temperature > 0) || !std::isfinite(options.proposal_temperature))
    Fail("cascade proposal temperature ", options.proposal_temperature, ": must be a positive number");
  if (!(options.scorer_temperature > 0) || !std::isfinite(options.scorer_temperature))
    Fail("cascade scorer temperature ", options.scorer_temperature, ": must be a positive number");
  if (!(options.proposal_weight >= 0) || !std::isfinite(options.proposal_weight))
    Fail("cascade `proposal_weight` ", options.proposal_weight, ": must be 0 or more");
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
  // Heading by heading, every position of the grid at once.
  const ProposalStageFn stage = [&](const WindowVisitFn& visit) {
    std::vector<GridPose> heading_poses;
    std::vector<ScoredPose> scored;
    const std::size_t positions = static_cast<std::size_t>(grid.num_x()) * static_cast<std::size_t>(grid.num_y());
    const int batch = std::max<int>(options.batch_size, static_cast<int>(std::min<std::size_t>(positions, 1 << 16)));
    std::vector<float> energies;
    for (int h = 0; h < grid.num_headings(); ++h) {
      grid.HeadingPoses(h, &heading_poses);
      scored.clear();
      ScorePoses(proposal, heading_poses, batch, &scored);
      energies.resize(scored.size());
      for (std::size_t i = 0; i < scored.size(); ++i) energies[i] = scored[i].energy;
      visit(h, grid.x_min(), grid.y_min(), grid.num_x(), grid.num_y(), energies.data());
    }
  };
  return CascadeSearch(stage, scorer, grid, options, cascade);
}

CascadeResult CascadeSearch(const ProposalStageFn& proposal, const PoseEnergyFn& scorer, const PoseGrid& grid,
                            const SearchOptions& options, const CascadeOptions& cascade) {
  ValidateSearchOptions(options);
  ValidateCascadeOptions(cascade);
  const auto start = std::chrono::steady_clock::now();
  CascadeResult out;

  // Stage 1: the proposal energy over every pose of the grid, into the proposal posterior's sums
  // (the lowest energies kept) and each position's lowest energy over its headings (the first
  // heading on ties).
  const std::size_t positions = static_cast<std::size_t>(grid.num_x()) * static_cast<std::size_t>(grid.num_y());
  const std::size_t keep = options.max_kept_poses ? std::min(options.max_kept_poses, grid.size()) : grid.size();
  PosteriorStream stream(grid, cascade.proposal_temperature, keep);
  std::vector<float> position_energy(positions, std::numeric_limits<float>::infinity());
  std::vector<std::uint16_t> position_heading(positions, 0);
  proposal([&](int h, int x0, int y0, int w, int rows, const float* e) {
    stream.AddWindow(h, x0, y0, w, rows, e);
    for (int j = 0; j < rows; ++j)
      for (int i = 0; i < w; ++i) {
        const std::size_t p = static_cast<std::size_t>(y0 + j - grid.y_min()) * static_cast<std::size_t>(grid.num_x()) +
                              static_cast<std::size_t>(x0 + i - grid.x_min());
        const float v = e[static_cast<std::size_t>(j) * static_cast<std::size_t>(w) + static_cast<std::size_t>(i)];
        if (v < position_energy[p] || (v == position_energy[p] && h < position_heading[p])) {
          position_energy[p] = v;
          position_heading[p] = static_cast<std::uint16_t>(h);
        }
      }
  });
  SearchResult proposed = stream.Finish();
  out.stages.push_back({"proposal", proposed.pairs_scored, SecondsSince(start)});

  // The N distinct minima. A suppression radius of a pixel or more never keeps two headings of
  // one position, so each position's lowest energy (its first heading on ties) stands for it; the
  // candidates go in grid order (Key), so that ties fall as over every pose. Without suppression
  // every pose is a candidate: the lowest ones are those kept.
  const auto refine_start = std::chrono::steady_clock::now();
  const auto heading_index = [&grid](const ScoredPose& s) { return HeadingIndex(grid, s); };
  std::vector<GridPose> candidate_poses;
  std::vector<float> candidate_energies;
  if (cascade.nms_px >= 1) {
    std::vector<std::pair<std::uint64_t, std::size_t>> order(positions);  // (key, position)
    for (std::size_t p = 0; p < positions; ++p) {
      const int x = grid.x_min() + static_cast<int>(p % static_cast<std::size_t>(grid.num_x()));
      const int y = grid.y_min() + static_cast<int>(p / static_cast<std::size_t>(grid.num_x()));
      order[p] = {grid.Key(x, y, position_heading[p]), p};
    }
    std::sort(order.begin(), order.end());
    candidate_poses.reserve(positions);
    candidate_energies.reserve(positions);
    for (const auto& [key, p] : order) {
      candidate_poses.push_back(grid.PoseAt(static_cast<std::size_t>(key)));
      candidate_energies.push_back(position_energy[p]);
    }
  } else {
    for (const ScoredPose& s : proposed.scored) {
      candidate_poses.push_back(grid.Pose(s.x_px, s.y_px, heading_index(s)));
      candidate_energies.push_back(s.energy);
    }
  }
  std::vector<float>().swap(position_energy);
  std::vector<std::uint16_t>().swap(position_heading);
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
  // neighbourhoods, over the proposal poses kept (every pose, unless the grid has more than
  // options.max_kept_poses: each pose left out has less mass than any kept one).
  const std::vector<ScoredPose>& kept = proposed.scored;
  const PosteriorSums& sums = *proposed.sums;
  const bool all_kept = kept.size() == sums.poses;
  double z = 0.0, covered = 0.0;  // relative to the lowest energy (the sums' reference)
  for (const ScoredPose& s : kept) {
    const double w = static_cast<double>(s.weight) *
                     std::exp(-(static_cast<double>(s.energy) - sums.energy_ref) / cascade.proposal_temperature);
    z += w;
    if (seen.count(grid.Key(s.x_px, s.y_px, heading_index(s)))) covered += w;
  }
  out.coverage = std::min(1.0, covered / (all_kept ? z : sums.z));
  out.proposed_sums = sums;
  out.proposed = std::move(proposed.scored);

  // Stage 2: the scorer on the neighbourhoods.
  SearchResult& r = out.result;
  {
    StageProgress bar(options, "cascade refinement", neighbourhood.size());
    ScorePoses(scorer, neighbourhood, options.batch_size, &r.scored, &bar);
  }
  if (cascade.proposal_weight > 0) PoolWithProposals(grid, out.proposed, cascade, &r.scored);
  out.stages.push_back({"refine", neighbourhood.size(), SecondsSince(refine_start)});
  SetBest(&r);
  WeighProposals(grid, cascade, &out);
  r.pairs_scored = out.stages.front().pairs + r.scored.size();
  r.grid_size = grid.size();
  r.seconds = SecondsSince(start);
  return out;
}

}  // namespace ecml::search
