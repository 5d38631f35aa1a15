#pragma once
/// The posterior over poses: the Boltzmann distribution of paper Eq. 3 over the scored poses,
///   p(pose) = w exp(-E(pose) / T) / sum_i w_i exp(-E_i / T),
/// where w is the number of grid candidates a score stands for (ScoredPose::weight: 1 for
/// every pose of an exhaustive search; with the two-stage search an unrefined coarse pose stands
/// for its whole coarse cell, i.e. the unscored candidates are taken to have the energy of the
/// nearest coarse pose). T comes from the model file (fitted on validation data, FitTemperature).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "ecml/search/search.h"

namespace ecml::search {

struct PosteriorOptions {
  double confidence_radius_m = 5.0;     ///< confidence: mass within this distance of the optimum
  double confidence_heading_deg = 3.0;  ///< ... and within this heading difference
  double mode_radius_m = 10.0;          ///< hypotheses: poses this close belong to one mode
  double mode_heading_deg = 20.0;       ///< ... when their headings are this close too
  int max_hypotheses = 5;               ///< modes reported at most
  double min_hypothesis_mass = 0.01;    ///< modes with less probability are not reported
};

/// One distinct mode: its lowest-energy pose and the probability mass around it.
struct Hypothesis {
  double x_px = 0;  ///< map pixel corner (working grid)
  double y_px = 0;
  double heading_deg = 0;
  float energy = 0;
  double probability = 0;  ///< mass of the poses assigned to the mode
  std::size_t index = 0;   ///< its pose's index in the scored poses
};

struct Posterior {
  double temperature = 1;
  double confidence = 0;  ///< mass within confidence_radius_m and confidence_heading_deg of the optimum
  /// Covariance of the position, map metres, x east / y north: {ee, en, ne, nn} (row-major).
  std::array<double, 4> covariance_m2{0, 0, 0, 0};
  double mean_x_px = 0, mean_y_px = 0;  ///< posterior mean position (working pixels)
  double heading_std_deg = 0;  ///< circular standard deviation sqrt(-2 ln R) of the heading
  double entropy = 0;          ///< nats, of the distribution over grid candidates (uniform: ln N)
  /// The mass of the poses SearchResult::scored holds (1 unless the search kept only its lowest
  /// energies): the confidence and the hypotheses are over those poses, so each is short of its
  /// value over every pose by at most 1 - kept_mass (the confidence by far less: every pose left out
  /// has less probability than any kept one).
  double kept_mass = 1;
  /// Distinct modes by non-maximum suppression (lowest energy first), sorted by probability.
  std::vector<Hypothesis> hypotheses;
};

/// The posterior of `result` on a map of `mpp` metres per pixel at `temperature` (> 0). When the
/// search kept only its lowest energies (result.sums), the mean, covariance, heading spread and
/// entropy come from the sums over every pose, the confidence and the hypotheses from the poses
/// kept (Posterior::kept_mass); `temperature` must then be the one the sums were gathered at.
Posterior ComputePosterior(const SearchResult& result, double mpp, double temperature,
                           const PosteriorOptions& options = {});
/// The same over `scored` with scored[best_index] as the best pose (poses no SearchResult holds,
/// such as the cascade's proposal stage, without a copy of them).
Posterior ComputePosterior(const std::vector<ScoredPose>& scored, std::size_t best_index, double mpp,
                           double temperature, const PosteriorOptions& options = {});

/// The posterior of `result` with its pose at the posterior's mode: `result.best` (energy, index)
/// becomes the lowest-energy pose of the most probable hypothesis where that is another pose than
/// the lowest energy of all (a narrow well beside a wider basin that holds more mass), and the
/// confidence is then the mass about it. What a fix reports: the answer most likely right.
Posterior MoveBestToPosteriorMode(SearchResult& result, double mpp, double temperature,
                                  const PosteriorOptions& options = {});

/// Gathers a search over a grid too large to keep every pose in memory: PosteriorSums over every
/// pose added, and the `keep` lowest energies (ties: the lower PoseGrid::Key) as ScoredPose.
/// Memory: 16 bytes a kept pose, 1.5 x keep at most, whatever the grid.
class PosteriorStream {
 public:
  /// Throws ecml::Error unless temperature > 0 and keep >= 1.
  PosteriorStream(const PoseGrid& grid, double temperature, std::size_t keep);
  /// The energies of heading `heading_index` at the positions x0 .. x0 + w - 1, y0 .. y0 + h - 1
  /// (map pixel corners of the grid; `energies` row by row). Throws ecml::Error for a
  /// non-finite energy. Every pose of the grid is to be added once.
  void AddWindow(int heading_index, int x0, int y0, int w, int h, const float* energies);
  /// The search's result: `scored` the kept poses in grid order (Key), `best` the lowest of
  /// them, `sums` over every pose added; pairs_scored = poses added, grid_size.
  SearchResult Finish();

 private:
  struct Kept {
    float energy;
    std::uint64_t key;
  };
  void Prune();

  const PoseGrid& grid_;
  std::size_t keep_;
  PosteriorSums sums_;
  std::vector<Kept> kept_;
  float threshold_;  // a pose above it cannot be among the lowest `keep`
  bool pruned_ = false;
};

/// The posterior mass of `scored` at `temperature` within the confidence radius and heading of
/// the pose (x_px, y_px, heading_deg), which need not be among them: over the poses as given, or,
/// with `sums` of a search that kept only its lowest energies, normalised over every pose.
double MassNear(const std::vector<ScoredPose>& scored, const std::optional<PosteriorSums>& sums, double x_px,
                double y_px, double heading_deg, double mpp, double temperature, const PosteriorOptions& options = {});

/// Normalised probabilities p_i of Eq. 3 over `scored` (weights included), summing to 1.
std::vector<double> BoltzmannProbabilities(const std::vector<ScoredPose>& scored, double temperature);

}  // namespace ecml::search
