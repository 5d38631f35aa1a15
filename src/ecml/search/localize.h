#pragma once
/// Localize: one lidar scan against a satellite map with a learned energy (paper Sec. III-D):
///   grid = PoseGrid(map, tile, headings, roi)         the candidate poses
///   energy = ModelPoseEnergy(model, renderer, scan)   E(pose) = -score(BEV(heading), tile(x, y))
///   result = SearchEnergies(energy, grid, options)    exhaustive or two-stage
#include <torch/torch.h>

#include <map>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/point_cloud.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/model/energy_model.h"
#include "ecml/search/search.h"

namespace ecml::search {

/// The learned energy of candidate poses. The BEV is rendered once per heading (points rotated,
/// exact) and cached; for each heading the poses of a batch are scored with
/// EnergyModel::ScoreWindow over the smallest map window holding their tiles, so that a model
/// can share work (its first conv) between overlapping tiles. The model should be in eval mode.
class ModelPoseEnergy {
 public:
  /// Throws ecml::Error when the map's resolution differs from the renderer's, the renderer
  /// does not produce the model's input, or no point of the scan passes the height threshold.
  ModelPoseEnergy(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                  const geo::SatelliteMap& map, int batch_size = 256);

  /// Energies (= -score) of `poses`.
  std::vector<float> operator()(const std::vector<GridPose>& poses);

  /// The BEV [Cl, d, d] at `heading_deg` (cached by heading).
  const torch::Tensor& Bev(double heading_deg);

 private:
  model::EnergyModel& model_;
  const bev::BevRenderer& renderer_;
  const PointCloud& cloud_;
  const int batch_size_;
  torch::Tensor map_;  // [3, H, W] on the model's device
  std::map<double, torch::Tensor> bevs_;
};

/// Searches `map` for the pose of `cloud`. Throws ecml::Error for user errors (map smaller than
/// one tile, resolution mismatch, empty scan, bad options).
SearchResult Localize(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                      const geo::SatelliteMap& map, const SearchOptions& options);

/// An Image (C x H x W floats) as a tensor [C, H, W] (a copy).
torch::Tensor ImageToTensor(const Image& image);

}  // namespace ecml::search
