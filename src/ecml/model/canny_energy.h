#pragma once
/// The paper's Canny baseline (Sec. IV-B): nothing learned. Canny edges of the satellite image
/// and of the lidar BEV, matched by normalised cross-correlation,
///   score(x, y) = <E_L, E_S(x, y)> / (|E_L| |E_S(x, y)|),
/// where E are edge maps (dilated and smoothed by `blur_sigma_px` so that a 1-2 px offset still
/// overlaps). Dense: the map's edges are computed once, every position is one correlation
/// (OpenCV matchTemplate), so it plugs into the same search code as the learned models.
#include <torch/torch.h>

#include "ecml/core/defaults.h"
#include "ecml/model/energy_model.h"

namespace ecml::model {

struct CannyEnergyOptions {
  int tile_px = kDefaultTilePx; ///< d: BEV and tile side
  double blur_sigma_px = 1.0;  ///< Gaussian smoothing of the images before Canny and of the edges after
  double low_ratio = 0.66;     ///< Canny thresholds: ratio x the median grey level of the image...
  double high_ratio = 1.33;    ///< ... (the common automatic choice); BEVs use fixed 0.2 / 0.5
};

class CannyEnergy final : public EnergyModel {
 public:
  explicit CannyEnergy(CannyEnergyOptions options = {});

  /// Edges of each pair's BEV and tile, correlated at zero shift. [B, 1, d, d], [B, 3, d, d] -> [B].
  torch::Tensor Score(const torch::Tensor& lidar, const torch::Tensor& sat) override;
  bool dense() const override { return true; }
  /// The map's edge map [1, H, W] (smoothed), from its RGB [3, H, W].
  torch::Tensor MapFeatures(const torch::Tensor& map) override;
  /// BEVs [T, 1, d, d] against the edge map [1, H, W] -> [T, H - d + 1, W - d + 1].
  torch::Tensor ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& features) override;

  int tile_px() const override { return options_.tile_px; }
  int lidar_channels() const override { return 1; }
  torch::Device device() const override { return torch::kCPU; }

  /// Smoothed edges of a satellite image [3, H, W] in [0, 1] -> [1, H, W] in [0, 1].
  torch::Tensor SatelliteEdges(const torch::Tensor& rgb) const;
  /// Smoothed edges of a BEV [1, d, d] (occupancy in [0, 1]) -> [1, d, d] in [0, 1].
  torch::Tensor BevEdges(const torch::Tensor& bev) const;

 private:
  const CannyEnergyOptions options_;
};

}  // namespace ecml::model
