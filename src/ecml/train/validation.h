#pragma once
/// Validation on held-out frames (paper Sec. IV protocol, small maps allowed for speed):
/// one-shot localization on a map cropped around the truth at a random offset with a noisy
/// heading prior, and the SSIM/PSNR of the predicted tile of the training objective.
#include <cstdint>
#include <string>
#include <vector>

#include "ecml/model/energy_net.h"
#include "ecml/search/cascade.h"
#include "ecml/train/dataset.h"
#include "ecml/train/train_config.h"

namespace ecml::train {

/// One frame's one-shot localization.
struct LocalizationOutcome {
  std::string scan_path;       ///< the frame's scan
  double error_px = 0;         ///< position error of the best pose, pixels
  double error_x_px = 0;       ///< |east error| of the best pose, pixels
  double error_y_px = 0;       ///< |south error| of the best pose, pixels
  double error_deg = 0;        ///< |heading error|, degrees
  double random_error_px = 0;  ///< mean position error of a uniformly random pose of the same grid
  double confidence = 0;       ///< posterior mass near the best pose (search::Posterior::confidence)
  double seconds = 0;          ///< wall time of the search (BEVs and scores included)
  int map_px = 0;              ///< side of the cropped search map, pixels
  double x_px = 0, y_px = 0;   ///< the best pose's tile centre on the cropped map
  double truth_x_px = 0, truth_y_px = 0;  ///< the truth on the cropped map
  /// Scores of every position at the true heading, and the index of the truth position (for
  /// the temperature fit); filled when asked for.
  std::vector<float> truth_heading_scores;
  int truth_index = -1;
};

struct ValidationReport {
  int frames = 0;
  int skipped = 0;  ///< frames that could not be localized (no BEV points), not in the statistics
  double mean_error_px = 0, median_error_px = 0, mean_error_deg = 0;
  double mean_error_x_px = 0, mean_error_y_px = 0;  ///< mean |east| and |south| errors, pixels
  double median_error_deg = 0;
  double within_3_px = 0, within_5_px = 0, within_10_px = 0;  ///< shares (0..1) with error_px <= 3, 5, 10
  double mean_random_error_px = 0;  ///< what random localization gets on the same maps
  double mean_confidence = 0;
  int confident_count = 0;              ///< frames with confidence >= kConfidentAt
  double confident_within_10_px = -1;   ///< share of those within 10 px; -1 when there are none
  double median_seconds_per_query = 0;  ///< median search wall time per frame
  double loss = 0;                  ///< training objective on the held-out frames (no augmentation)
  double ssim = 0, psnr_db = 0;     ///< predicted tile vs true tile
  double seconds = 0;
  std::vector<LocalizationOutcome> outcomes;
};

/// The cascade's proposal model for config.validation.search == "cascade" (search/cascade.h):
/// it proposes, the evaluated net refines.
struct CascadeProposal {
  model::EnergyNet* net = nullptr;  ///< a dense model (siamese), in eval mode
  /// Dense models pooled with `net` (an ensemble's members: the proposals of the shipped pair,
  /// say). Every model is seen at test_time_turns quarter turns, each view's energy over its
  /// model's temperature, so the pooled proposal posterior is at temperature 1.
  std::vector<model::EnergyNet*> pooled_with;
  int test_time_turns = 1;
  search::CascadeOptions options;  ///< its proposal_temperature is set from the models
};

/// Other models pooled with the evaluated one (an ensemble, localize/ensemble.h): the search scores
/// the mean of the members' temperature-scaled energies, (1/K) sum_k E_k / T_k, and the posterior
/// is taken at temperature 1 (log-linear pooling of the members' posteriors). The members score
/// the evaluated net's tiles (same size and resolution), each from its own BEV, in eval mode.
using EnsembleMembers = std::vector<model::EnergyNet*>;

/// A fix counts as confident (for ValidationReport::confident_*) from this confidence on.
inline constexpr double kConfidentAt = 0.5;

/// The paper protocol's draw for one frame (seeded by (seed, index)): a side_px map (map_px, or
/// less on a smaller map) of the frame's map at top-left (x0, y0) holding the truth tile at a
/// uniformly random searchable position, and the compass error U[-1, 1] * heading_noise_deg.
/// Training-time validation and `ecml eval` both draw through this, so they see the same maps.
struct ProtocolDraw {
  int x0 = 0, y0 = 0, side_px = 0;
  double heading_noise_deg = 0;  ///< prior = truth + this
};
ProtocolDraw DrawProtocolMap(const geo::SatelliteMap& map, const TrainFrame& frame, int tile_px, int map_px,
                             double heading_noise_deg, std::uint64_t seed, std::uint64_t index);

/// Mean distance of the grid's positions from the truth: the error of a uniformly random pose.
double RandomErrorPx(const search::PoseGrid& grid, double truth_x_px, double truth_y_px);

/// Localizes `frame` on its val map (seeded by (seed, index)) with localize::ModelPoseEnergy;
/// with_truth_scores adds the exhaustive position scores at the true heading.
LocalizationOutcome LocalizeOneShot(model::EnergyNet& net, const TrainingData& data, const TrainFrame& frame,
                                    const TrainConfig& config, std::uint64_t index, bool with_truth_scores,
                                    const CascadeProposal* proposal = nullptr, const EnsembleMembers* ensemble = nullptr);

/// Fills the localization statistics of `report` (frames, errors, shares, confidence,
/// calibration, timing) from report.outcomes; the objective fields are left alone.
void SummarizeOutcomes(ValidationReport& report);

/// Evaluates the net (in eval mode; its train mode is restored) on `frames`.
ValidationReport Validate(model::EnergyNet& net, const TrainingData& data, const std::vector<TrainFrame>& frames,
                          const TrainConfig& config, bool with_truth_scores, bool progress,
                          bool with_objective = true, const CascadeProposal* proposal = nullptr,
                          const EnsembleMembers* ensemble = nullptr);

/// Maximum-likelihood Boltzmann temperature of the true positions over the frames' exhaustive
/// position energies at the true heading (search::FitTemperature); 1 when no frame has them.
double FitTemperatureMl(const std::vector<LocalizationOutcome>& outcomes);

}  // namespace ecml::train
