#pragma once
/// Augmentation of a lidar-satellite pair. A joint rotation by k * 90 deg and a flip, applied to
/// the BEV and to the candidate window alike (both centred on the same pixel corner), give a
/// new, consistent place; colour jitter changes only the satellite tiles.
#include <torch/torch.h>

#include <random>

#include "ecml/train/train_config.h"

namespace ecml::train {

/// Rotation by k * 90 deg (counter-clockwise in the image) after an optional horizontal flip.
struct JointTransform {
  int rot90 = 0;      ///< 0..3
  bool flip = false;  ///< mirror columns first

  /// [..., H, W] -> [..., H, W] (square images: W = H).
  torch::Tensor Apply(const torch::Tensor& image) const;
  static JointTransform Random(const TrainConfig::Augment& options, std::mt19937_64& rng);
};

/// Brightness, contrast and saturation changes, the same for every tile of one frame.
struct ColourJitter {
  double brightness = 0;  ///< added
  double contrast = 1;    ///< scale about `pivot`
  double saturation = 1;  ///< scale about the grey value
  /// [..., 3, H, W] in [0, 1] -> same shape, clamped to [0, 1]; pivot: the grey level contrast keeps.
  torch::Tensor Apply(const torch::Tensor& rgb, double pivot) const;
  static ColourJitter Random(const TrainConfig::Augment& options, std::mt19937_64& rng);
};

/// Map randomization: gamma, a colour cast, blur and sensor noise, the same for every tile of one
/// frame (the noise itself is drawn per pixel from the frame's seed).
struct MapDegradation {
  double gamma = 1;                 ///< image^gamma
  double gain[3] = {1, 1, 1};       ///< per-channel gain
  double blur_sigma_px = 0;         ///< Gaussian blur (0: none)
  double noise_sigma = 0;           ///< additive Gaussian noise (0: none)
  std::uint64_t noise_seed = 0;
  /// [..., 3, H, W] in [0, 1] -> same shape, clamped to [0, 1].
  torch::Tensor Apply(const torch::Tensor& rgb) const;
  static MapDegradation Random(const TrainConfig::Augment& options, std::mt19937_64& rng);
};

}  // namespace ecml::train
