#pragma once
/// Input normalisation statistics from the training data itself (the authors' constants fit
/// only their data): per-channel mean and standard deviation over training BEVs (lidar
/// channels) and their true satellite tiles (R, G, B), stored in the model spec.
#include <vector>

#include "ecml/train/dataset.h"
#include "ecml/train/train_config.h"

namespace ecml::train {

struct Normalization {
  std::vector<float> mean, stdev;  ///< lidar channels, then R, G, B
};

/// Statistics over up to `max_frames` training frames spread evenly over the data set. A
/// channel that is constant gets stdev 1 (it carries no information to scale).
Normalization ComputeNormalization(const TrainingData& data, const TrainConfig& config, int max_frames);

}  // namespace ecml::train
