#pragma once
/// Evaluation of a trained model on drives it has not seen, under the paper protocol
/// (Sec. IV: waypoints spread over the drives, a map of map_px around each at a random offset,
/// heading prior with uniform ±noise, two-stage search): `ecml train --evaluate-only`.
#include <string>

#include <nlohmann/json.hpp>

#include "ecml/search/cascade.h"
#include "ecml/train/train_config.h"
#include "ecml/train/validation.h"

namespace ecml::train {

struct EvaluateOptions {
  std::string model_path;  ///< model file (.ecml)
  int waypoints = 100;     ///< frames evaluated, spread evenly over all drives' frames
  bool progress = true;
  std::string proposal_model_path;  ///< validation.search cascade: the dense proposal model
  /// validation.search cascade: dense models pooled with proposal_model_path's proposals.
  std::vector<std::string> proposal_ensemble_paths;
  int proposal_test_time_turns = 1;  ///< validation.search cascade: views of each proposal model (1, 2, 4)
  search::CascadeOptions cascade;   ///< validation.search cascade: N, r, suppression
  /// Model files pooled with model_path's (an ensemble, validation.h): the same tile size,
  /// resolution and BEV input; exhaustive or two-stage search.
  std::vector<std::string> ensemble_paths;
};

/// Localizes `waypoints` frames of config.data.sources with the model; config.validation sets
/// the protocol (map_px, heading_noise_deg, search). Returns the report and its JSON.
nlohmann::json EvaluateModel(const TrainConfig& config, const EvaluateOptions& options, ValidationReport* report = nullptr);

}  // namespace ecml::train
