#include "ecml/search/search.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <unordered_set>
#include <utility>

#include "ecml/core/error.h"

namespace ecml::search {
namespace {

/// Every pose of the grid, heading by heading.
void ExhaustiveSearch(const PoseEnergyFn& energy, const PoseGrid& grid, const SearchOptions& options,
                      std::vector<ScoredPose>* scored) {
  StageProgress bar(options, "exhaustive search", grid.size());
  scored->reserve(grid.size());
  std::vector<GridPose> heading_poses;
  for (int h = 0; h < grid.num_headings(); ++h) {
    grid.HeadingPoses(h, &heading_poses);
    ScorePoses(energy, heading_poses, options.batch_size, scored, &bar);
  }
}

/// The coarse lattice along one axis: first, first + stride, ... <= last.
std::vector<int> Lattice(int first, int last, int stride) {
  std::vector<int> points;
  for (int v = first; v <= last; v += stride) points.push_back(v);
  return points;
}

/// For every value of an axis, the index of the nearest lattice point (ties: the lower one).
std::vector<int> NearestLatticeIndex(int num_values, const std::vector<int>& lattice,
                                     const std::function<int(int, int)>& distance) {
  std::vector<int> nearest(static_cast<std::size_t>(num_values), 0);
  for (int v = 0; v < num_values; ++v) {
    int best = 0;
    for (int j = 1; j < static_cast<int>(lattice.size()); ++j)
      if (distance(v, lattice[static_cast<std::size_t>(j)]) <
          distance(v, lattice[static_cast<std::size_t>(best)]))
        best = j;
    nearest[static_cast<std::size_t>(v)] = best;
  }
  return nearest;
}

/// The coarse lattice of the two-stage search (offsets from the grid's first x, y, heading)
/// and, per axis, the coarse cell of every value.
struct CoarseLattice {
  std::vector<int> xs, ys, hs;
  std::vector<int> cell_x, cell_y, cell_h;
  std::size_t Index(int jx, int jy, int jh) const {
    return (static_cast<std::size_t>(jh) * ys.size() + static_cast<std::size_t>(jy)) * xs.size() +
           static_cast<std::size_t>(jx);
  }
  std::size_t CellOf(int x_off, int y_off, int h) const {
    return Index(cell_x[static_cast<std::size_t>(x_off)], cell_y[static_cast<std::size_t>(y_off)],
                 cell_h[static_cast<std::size_t>(h)]);
  }
};

CoarseLattice MakeCoarseLattice(const PoseGrid& grid, int m, int n) {
  CoarseLattice lattice;
  lattice.xs = Lattice(0, grid.num_x() - 1, m);
  lattice.ys = Lattice(0, grid.num_y() - 1, m);
  // Headings: aligned on the prior so that the prior itself is a coarse heading.
  lattice.hs = Lattice(grid.prior_index() % n, grid.num_headings() - 1, n);
  const auto linear = [](int a, int b) { return std::abs(a - b); };
  const auto angular = [&grid](int a, int b) { return grid.HeadingIndexDistance(a, b); };
  lattice.cell_x = NearestLatticeIndex(grid.num_x(), lattice.xs, linear);
  lattice.cell_y = NearestLatticeIndex(grid.num_y(), lattice.ys, linear);
  lattice.cell_h = NearestLatticeIndex(grid.num_headings(), lattice.hs, angular);
  return lattice;
}

/// Candidates of `grid` within +-radius_px and +-radius_deg of `seed`, not in `seen` (added).
std::vector<GridPose> Neighbourhood(const PoseGrid& grid, const ScoredPose& seed, int seed_heading,
                                    int radius_px, int radius_deg,
                                    std::unordered_set<std::uint64_t>* seen) {
  std::vector<GridPose> poses;
  for (int dh = -radius_deg; dh <= radius_deg; ++dh) {
    const int h = grid.WrapHeadingIndex(seed_heading + dh);
    if (h < 0) continue;
    for (int y = seed.y_px - radius_px; y <= seed.y_px + radius_px; ++y)
      for (int x = seed.x_px - radius_px; x <= seed.x_px + radius_px; ++x) {
        if (!grid.ContainsPosition(x, y)) continue;
        if (!seen->insert(grid.Key(x, y, h)).second) continue;
        poses.push_back(grid.Pose(x, y, h));
      }
  }
  std::sort(poses.begin(), poses.end(), [](const GridPose& a, const GridPose& b) {
    return std::tie(a.heading_index, a.y_px, a.x_px) < std::tie(b.heading_index, b.y_px, b.x_px);
  });
  return poses;
}

/// Paper Sec. III-D: coarse stage, top k, refinement around them.
void TwoStageSearch(const PoseEnergyFn& energy, const PoseGrid& grid, const SearchOptions& options,
                    std::vector<ScoredPose>* scored) {
  const int m = options.stride_px, n = options.stride_deg;
  const int radius_px = options.refine_px >= 0 ? options.refine_px : m - 1;
  const int radius_deg = options.refine_deg >= 0 ? options.refine_deg : n - 1;
  const CoarseLattice lattice = MakeCoarseLattice(grid, m, n);

  // Stage 1: the coarse lattice over the whole grid.
  std::vector<GridPose> coarse;
  std::vector<int> coarse_heading;  // heading index of every coarse pose
  for (int h : lattice.hs)
    for (int y : lattice.ys)
      for (int x : lattice.xs) {
        coarse.push_back(grid.Pose(grid.x_min() + x, grid.y_min() + y, h));
        coarse_heading.push_back(h);
      }
  {
    StageProgress bar(options, "coarse search", coarse.size());
    ScorePoses(energy, coarse, options.batch_size, scored, &bar);
  }
  const std::size_t num_coarse = scored->size();

  // The k lowest energies (ties: the earlier pose).
  std::vector<std::size_t> order(num_coarse);
  std::iota(order.begin(), order.end(), std::size_t{0});
  const std::size_t k = std::min(num_coarse, static_cast<std::size_t>(options.top_k));
  std::partial_sort(order.begin(), order.begin() + static_cast<std::ptrdiff_t>(k), order.end(),
                    [scored](std::size_t a, std::size_t b) {
                      return std::make_pair((*scored)[a].energy, a) < std::make_pair((*scored)[b].energy, b);
                    });

  // Stage 2: every unscored pose at 1 px / 1 deg around each of the k seeds.
  std::unordered_set<std::uint64_t> seen;
  for (const GridPose& p : coarse) seen.insert(grid.Key(p.x_px, p.y_px, p.heading_index));
  std::vector<std::vector<GridPose>> refine;
  std::size_t num_refine = 0;
  for (std::size_t i = 0; i < k; ++i) {
    const std::size_t seed = order[i];
    refine.push_back(
        Neighbourhood(grid, (*scored)[seed], coarse_heading[seed], radius_px, radius_deg, &seen));
    num_refine += refine.back().size();
  }
  {
    StageProgress bar(options, "refinement", num_refine);
    for (const auto& poses : refine) ScorePoses(energy, poses, options.batch_size, scored, &bar);
  }

  // Weights: a coarse pose stands for the unscored candidates of its cell.
  const auto cell_sizes = [](const std::vector<int>& cells, std::size_t num_lattice) {
    std::vector<double> sizes(num_lattice, 0.0);
    for (int j : cells) sizes[static_cast<std::size_t>(j)] += 1.0;
    return sizes;
  };
  const auto size_x = cell_sizes(lattice.cell_x, lattice.xs.size());
  const auto size_y = cell_sizes(lattice.cell_y, lattice.ys.size());
  const auto size_h = cell_sizes(lattice.cell_h, lattice.hs.size());
  for (std::size_t jh = 0; jh < lattice.hs.size(); ++jh)
    for (std::size_t jy = 0; jy < lattice.ys.size(); ++jy)
      for (std::size_t jx = 0; jx < lattice.xs.size(); ++jx)
        (*scored)[lattice.Index(static_cast<int>(jx), static_cast<int>(jy), static_cast<int>(jh))].weight =
            static_cast<float>(size_x[jx] * size_y[jy] * size_h[jh]);
  std::size_t index = num_coarse;
  for (const auto& poses : refine)
    for (const GridPose& p : poses) {
      (*scored)[lattice.CellOf(p.x_px - grid.x_min(), p.y_px - grid.y_min(), p.heading_index)].weight -= 1.0f;
      ++index;
    }
  ECML_CHECK(index == scored->size(), "refined poses miscounted");
}

}  // namespace

StageProgress::StageProgress(const SearchOptions& options, std::string stage, std::size_t total)
    : report_(options.progress), stage_(std::move(stage)), total_(total) {}

void StageProgress::Add(std::size_t n) {
  done_ += n;
  if (report_) report_(stage_, done_, total_);
}

void ScorePoses(const PoseEnergyFn& energy, const std::vector<GridPose>& poses, int batch,
                std::vector<ScoredPose>* scored, StageProgress* progress) {
  std::vector<GridPose> chunk;
  for (std::size_t begin = 0; begin < poses.size(); begin += static_cast<std::size_t>(batch)) {
    const std::size_t end = std::min(poses.size(), begin + static_cast<std::size_t>(batch));
    chunk.assign(poses.begin() + static_cast<std::ptrdiff_t>(begin),
                 poses.begin() + static_cast<std::ptrdiff_t>(end));
    const std::vector<float> energies = energy(chunk);
    ECML_CHECK(energies.size() == chunk.size(), "energy function returned ", energies.size(),
               " energies for ", chunk.size(), " poses");
    for (std::size_t i = 0; i < chunk.size(); ++i) {
      if (!std::isfinite(energies[i]))
        Fail("the energy model returned a non-finite energy (", energies[i], ") at x ",
             chunk[i].x_px, " px, y ", chunk[i].y_px, " px, heading ", chunk[i].heading_deg,
             " deg: the model file is probably broken");
      scored->push_back(
          ScoredPose{chunk[i].x_px, chunk[i].y_px, chunk[i].heading_deg, energies[i], 1.0f});
    }
    if (progress) progress->Add(chunk.size());
  }
}

void SetBest(SearchResult* result) {
  ECML_CHECK(!result->scored.empty(), "no pose scored");
  std::size_t best = 0;
  for (std::size_t i = 1; i < result->scored.size(); ++i)
    if (result->scored[i].energy < result->scored[best].energy) best = i;
  SetBestAt(result, best);
}

void SetBestAt(SearchResult* result, std::size_t index) {
  const ScoredPose& b = result->scored.at(index);
  result->best = MapPose{static_cast<double>(b.x_px), static_cast<double>(b.y_px), DegToRad(b.heading_deg)};
  result->energy = b.energy;
  result->best_index = index;
}

std::string SearchMethodName(SearchMethod method) {
  return method == SearchMethod::kExhaustive ? "exhaustive" : "two-stage";
}

void ValidateSearchOptions(const SearchOptions& options) {
  if (options.stride_px < 1) Fail("search stride ", options.stride_px, " px: must be >= 1");
  if (options.stride_deg < 1) Fail("search stride ", options.stride_deg, " deg: must be >= 1");
  if (options.top_k < 1) Fail("search top-k ", options.top_k, ": must be >= 1");
  if (options.refine_px < -1) Fail("refinement radius ", options.refine_px, " px: must be >= 0 (or -1: stride - 1)");
  if (options.refine_deg < -1) Fail("refinement radius ", options.refine_deg, " deg: must be >= 0 (or -1: stride - 1)");
  if (options.batch_size < 1) Fail("batch size ", options.batch_size, ": must be >= 1");
  if (!(options.posterior_temperature > 0) || !std::isfinite(options.posterior_temperature))
    Fail("posterior temperature ", options.posterior_temperature, ": must be a positive number");
  if (options.window_positions < 0) Fail("window of ", options.window_positions, " positions: must be >= 0 (0: one window)");
}

SearchResult SearchEnergies(const PoseEnergyFn& energy, const PoseGrid& grid,
                            const SearchOptions& options) {
  ValidateSearchOptions(options);
  const auto start = std::chrono::steady_clock::now();
  SearchResult result;
  if (options.method == SearchMethod::kExhaustive)
    ExhaustiveSearch(energy, grid, options, &result.scored);
  else
    TwoStageSearch(energy, grid, options, &result.scored);
  SetBest(&result);
  result.pairs_scored = result.scored.size();
  result.grid_size = grid.size();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ecml::search
