#pragma once
/// Pose search over a PoseGrid with any energy (paper Sec. III-D). Exhaustive: every candidate.
/// Two-stage: a coarse stage at stride m px and n deg over all positions, keep the top k, then
/// fill the gaps at 1 px and 1 deg around them (+-(m-1) px, +-(n-1) deg); no pose is scored
/// twice. The search only sees a PoseEnergyFn, so the learned model, a cheap proposal energy or
/// a synthetic test energy plug in the same way.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ecml/core/pose.h"
#include "ecml/search/pose_grid.h"

namespace ecml::search {

enum class SearchMethod { kExhaustive, kTwoStage };

/// How the grid is searched (the user's choices, cascade included, are SearchKind, search_kind.h).
/// "exhaustive" | "two-stage".
std::string SearchMethodName(SearchMethod method);

/// Progress of a search, for the caller to show (the library draws nothing): the stage
/// ("exhaustive search", "coarse search", "refinement", "cascade proposals", "cascade refinement"), the poses scored
/// in it so far and its total; called after every batch.
using SearchProgressFn = std::function<void(const std::string& stage, std::size_t done, std::size_t total)>;

struct SearchOptions {
  SearchMethod method = SearchMethod::kTwoStage;
  // Candidates.
  HeadingRange headings;          ///< heading prior and tolerance (default +-10 deg)
  std::optional<RegionPx> roi;    ///< tile centres searched (map pixel corners); none: all
  // Two-stage (paper Sec. III-D).
  int stride_px = 3;    ///< m: coarse stride over positions, pixels
  int stride_deg = 2;   ///< n: coarse stride over headings, degrees
  int top_k = 10;       ///< k: coarse poses whose neighbourhoods are refined
  int refine_px = -1;   ///< refinement radius, pixels (at 1 px); -1: m - 1
  int refine_deg = -1;  ///< refinement radius, degrees (at 1 deg); -1: n - 1
  // Scoring.
  int batch_size = 256;        ///< poses per energy call (and per model batch)
  SearchProgressFn progress;   ///< empty: silent
  // Memory that does not grow with the map (an exhaustive search of dense ensembles, SearchEnsemble).
  /// Poses kept in SearchResult::scored at most (0: every pose). A larger grid keeps its lowest
  /// energies, and the posterior's sums over every pose are gathered as they are scored
  /// (SearchResult::sums), at posterior_temperature.
  std::size_t max_kept_poses = std::size_t{1} << 21;
  double posterior_temperature = 1.0;  ///< the temperature the posterior will be taken at
  /// Maps whose grid has more positions a side than this are scored in windows of at most this
  /// many positions a side, each over its own crop of the map with the margin its features see
  /// (EnergyModel::map_feature_radius): the same energies, with features held for one window at a
  /// time. 0: one window.
  int window_positions = 768;
};

/// One scored candidate. `weight` is how many candidates of the grid the score stands for:
/// 1, except for coarse poses of the two-stage search whose cell (the candidates nearer to
/// them than to any other coarse pose) was not refined; those unscored candidates are taken
/// to have the coarse pose's energy. The weights of a search sum to the grid size (of the poses
/// kept, when SearchResult::sums is set).
struct ScoredPose {
  int x_px = 0;  ///< tile centre, map pixel corner
  int y_px = 0;
  double heading_deg = 0;
  float energy = 0;
  float weight = 1;
};

/// Sums over every pose of a search whose `scored` keeps only its lowest energies, at the
/// temperature T its posterior is taken at: with w_i = weight_i exp(-(E_i - energy_ref) / T),
/// z = sum w_i, and the w-weighted sums of x, y (pixel corners), x^2, x y, y^2, the cosine and sine
/// of the heading, and (E_i - energy_ref) / T.
struct PosteriorSums {
  double temperature = 1, energy_ref = 0;
  double z = 0, x = 0, y = 0, xx = 0, xy = 0, yy = 0, cos = 0, sin = 0, e = 0;
  std::size_t poses = 0;  ///< every pose summed
};

struct SearchResult {
  MapPose best;                     ///< the lowest-energy pose (pixel corner, heading)
  float energy = 0;                 ///< its energy
  std::size_t best_index = 0;       ///< its index in `scored`
  std::vector<ScoredPose> scored;   ///< every pose scored (the lowest energies, when `sums` is set)
  /// Set when `scored` keeps only the lowest energies (SearchOptions::max_kept_poses): the sums
  /// over every pose, which ComputePosterior reads for what needs them all.
  std::optional<PosteriorSums> sums;
  std::size_t pairs_scored = 0;     ///< energy evaluations (= scored.size() unless `sums` is set)
  std::size_t grid_size = 0;        ///< candidates in the grid
  double seconds = 0;               ///< wall time of the search
};

/// Energies of a batch of poses (same order). Batches never mix neighbourhoods of different
/// two-stage seeds and come sorted by heading, then row, then column.
using PoseEnergyFn = std::function<std::vector<float>(const std::vector<GridPose>& poses)>;

/// Runs the search of `options.method` over `grid`. Throws ecml::Error for invalid options or
/// a non-finite energy.
SearchResult SearchEnergies(const PoseEnergyFn& energy, const PoseGrid& grid,
                            const SearchOptions& options);

/// One stage's count for SearchOptions::progress: Add(n) reports n more poses scored.
class StageProgress {
 public:
  StageProgress(const SearchOptions& options, std::string stage, std::size_t total);
  void Add(std::size_t n);

 private:
  const SearchProgressFn& report_;
  std::string stage_;
  std::size_t done_ = 0, total_ = 0;
};

/// Scores `poses` in batches of `batch` and appends them (weight 1) to `scored`; counts them in
/// `progress` when given. Throws ecml::Error for a non-finite energy.
void ScorePoses(const PoseEnergyFn& energy, const std::vector<GridPose>& poses, int batch,
                std::vector<ScoredPose>* scored, StageProgress* progress = nullptr);

/// Sets result->best, energy and best_index to the lowest energy of result->scored (ties: the
/// first); result->scored must not be empty.
void SetBest(SearchResult* result);

/// Sets result->best, energy and best_index to result->scored[index].
void SetBestAt(SearchResult* result, std::size_t index);

/// Throws ecml::Error naming the option when `options` is invalid.
void ValidateSearchOptions(const SearchOptions& options);

}  // namespace ecml::search
