#pragma once
/// The cascade search: a cheap proposal energy scores every pose of the grid (a dense
/// model does that in one pass per heading), its best N distinct poses (non-maximum suppression
/// over position) are kept, and the scorer energy (the CCT) scores their +-radius_px,
/// +-radius_deg neighbourhoods at 1 px and 1 deg. The result's `scored` holds the scorer's poses
/// only: the posterior of Eq. 3 is over them, and `coverage` (the proposal energy's own Boltzmann
/// mass on those neighbourhoods) says how much of the proposal posterior they hold.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "ecml/search/posterior.h"
#include "ecml/search/search.h"

namespace ecml::search {

/// Which pose the cascade answers with (CascadeOptions::pose).
enum class CascadePose {
  kRefined,   ///< the refined pose of the lowest (pooled) energy
  /// The proposal whose neighbourhood holds the most refined posterior mass, at the proposal's own
  /// pose: the scorer picks the hypothesis, the proposal energy places it.
  kProposal,
};

struct CascadeOptions {
  int proposals = 6;          ///< N: distinct proposal poses whose neighbourhoods the scorer scores
  int radius_px = 3;          ///< r: neighbourhood radius, pixels (at 1 px)
  int radius_deg = 1;         ///< neighbourhood radius, degrees (at 1 deg)
  int nms_px = 6;             ///< proposals closer than this (any heading) are one proposal
  double proposal_temperature = 1.0;  ///< temperature of the proposal energy for `coverage`
  /// Pooling (log-linear, as an ensemble's): with a weight w > 0 each refined pose's energy is
  /// E_scorer / scorer_temperature + w E_proposal / proposal_temperature, and its posterior is at
  /// temperature 1; 0: the scorer's energy alone (its posterior at its own temperature).
  /// The defaults (w = 1, CascadePose::kProposal) are the held-out protocol's best (the model notes in CHANGELOG.md):
  /// no worse than the proposal energy alone on any held-out place.
  double proposal_weight = 1.0;
  double scorer_temperature = 1.0;  ///< the scorer's temperature, for proposal_weight > 0
  CascadePose pose = CascadePose::kProposal;
};

/// "refined" | "proposal"; throws ecml::Error naming the value otherwise.
CascadePose ParseCascadePose(const std::string& name);
std::string CascadePoseName(CascadePose pose);

/// Pairs and seconds of one stage.
struct SearchStage {
  std::string name;       ///< "proposal" | "refine"
  std::size_t pairs = 0;  ///< poses scored
  double seconds = 0;
};

struct CascadeResult {
  /// The scorer's poses; best = the lowest refined energy, or the chosen proposal's pose
  /// (CascadePose::kProposal).
  SearchResult result;
  std::vector<SearchStage> stages;   ///< proposal, refine
  std::vector<GridPose> proposals;   ///< the N distinct proposal poses, best first
  /// The refined posterior's mass on each proposal's neighbourhood (each refined pose counted for
  /// its nearest proposal), in the order of `proposals`; they sum to 1.
  std::vector<double> proposal_mass;
  std::size_t chosen_proposal = 0;   ///< the proposal with the most mass
  /// The poses of the grid with their proposal energy: every pose, in grid order (Key), or the
  /// lowest options.max_kept_poses of them on a larger grid.
  std::vector<ScoredPose> proposed;
  /// The proposal posterior's sums over every pose (at proposal_temperature).
  std::optional<PosteriorSums> proposed_sums;
  double coverage = 0;  ///< proposal posterior mass (at proposal_temperature) on the refined poses
};

/// The cascade's confidence: the proposal posterior's mass (at cascade.proposal_temperature, which
/// the cascade's proposal model has fitted) near the cascade's best pose, as ComputePosterior
/// measures it. The scorer's own posterior covers only the refined poses, so its confidence
/// says nothing about the rest of the map.
double CascadeConfidence(const CascadeResult& cascade, double mpp, double proposal_temperature);

/// `cascade` for proposals pooled from several views, each view's energy over its own temperature
/// (so the pooled proposal posterior is at temperature 1), refined by a scorer at
/// `scorer_temperature` (its model file's).
CascadeOptions WithPooledProposals(CascadeOptions cascade, double scorer_temperature);

/// The temperature of the refined poses' posterior: 1 when they pool the proposals' energy
/// (proposal_weight > 0: every term is already over its own temperature), else the scorer's.
double RefinedPosteriorTemperature(const CascadeOptions& cascade);

/// Throws ecml::Error naming the option when `options` is invalid.
void ValidateCascadeOptions(const CascadeOptions& options);

/// The N lowest-energy poses of `poses` (energies in the same order) such that no two are
/// closer than nms_px in position; best first.
std::vector<std::size_t> DistinctMinima(const std::vector<GridPose>& poses, const std::vector<float>& energies,
                                        int count, int nms_px);

/// Runs the cascade. `proposal` is called on every pose of the grid (heading by heading, in
/// batches of options.batch_size); `scorer` on the neighbourhoods. Throws ecml::Error for
/// invalid options or a non-finite energy.
CascadeResult CascadeSearch(const PoseEnergyFn& proposal, const PoseEnergyFn& scorer, const PoseGrid& grid,
                            const SearchOptions& options, const CascadeOptions& cascade);

/// The proposal energies of one heading over a window of the grid's positions x0 .. x0 + w - 1,
/// y0 .. y0 + h - 1 (map pixel corners), row by row.
using WindowVisitFn = std::function<void(int heading_index, int x0, int y0, int w, int h, const float* energies)>;
/// Scores every pose of the grid once with the proposal energy, handing the energies to `visit`
/// window by window (each window's headings in increasing order), as
/// EnsemblePoseEnergy::ScoreWindows does.
using ProposalStageFn = std::function<void(const WindowVisitFn& visit)>;
/// The cascade with a proposal stage that scores the grid window by window: the proposals, their
/// posterior's sums and the lowest options.max_kept_poses energies are gathered as the windows
/// come, so that memory does not grow with the poses of the grid.
CascadeResult CascadeSearch(const ProposalStageFn& proposal, const PoseEnergyFn& scorer, const PoseGrid& grid,
                            const SearchOptions& options, const CascadeOptions& cascade);

}  // namespace ecml::search
