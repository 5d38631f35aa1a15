#pragma once
/// An ensemble of energy models (models/README.md, session 9): several models trained apart miss
/// different poses, and pooling their energies beats each of them on places no training touched.
///   members = {{model, renderer, temperature}, ...}
///   energy = EnsemblePoseEnergy(members, scan, map)   E(pose) = (1/K) sum_k E_k(pose) / T_k
///   result = SearchEnergies(energy, grid, options); posterior at temperature 1
/// Dividing each member's energy by its own posterior temperature puts every member on the
/// scale its own softmax sees, so the pooled posterior at temperature 1 is the normalised product
/// of the members' posteriors to the power 1/K (log-linear pooling).
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/point_cloud.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/model/energy_model.h"
#include "ecml/search/localize.h"
#include "ecml/search/search.h"

namespace ecml::search {

/// One model of an ensemble: the model (eval mode), the renderer of its own BEV input, and the
/// temperature its energies are divided by (normally its model file's).
struct EnsembleMember {
  model::EnergyModel* model = nullptr;
  const bev::BevRenderer* renderer = nullptr;
  double temperature = 1.0;
  std::string name;  ///< for messages: the model file, say
};

/// Throws ecml::Error naming the member when the members do not score the same poses: every
/// member needs the first one's tile size (the pose grid) and resolution (the map's pixels).
/// Their BEV inputs may differ: each renders the scan itself.
void CheckEnsembleMembers(const std::vector<EnsembleMember>& members);

/// The pooled energy of candidate poses over one map, (1/K) sum_k E_k / T_k. Each member scores
/// through its own ModelPoseEnergy (a dense member computes every pose per heading once).
class EnsemblePoseEnergy {
 public:
  /// rgb [3, H, W] in [0, 1] at the members' resolution. Throws ecml::Error as
  /// CheckEnsembleMembers and ModelPoseEnergy do.
  EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud, const torch::Tensor& rgb,
                     int batch_size = 256);
  /// The same over a map file's pixels (its resolution checked against the renderers').
  EnsemblePoseEnergy(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                     const geo::SatelliteMap& map, int batch_size = 256);

  std::vector<float> operator()(const std::vector<GridPose>& poses);

 private:
  std::vector<std::unique_ptr<ModelPoseEnergy>> energies_;
  std::vector<float> scale_;  // 1 / (K T_k)
};

/// Localize (localize.h) with an ensemble's pooled energy; the caller takes the posterior at
/// temperature 1. Throws ecml::Error as Localize and CheckEnsembleMembers do.
SearchResult LocalizeEnsemble(const std::vector<EnsembleMember>& members, const PointCloud& cloud,
                              const geo::SatelliteMap& map, const SearchOptions& options);

}  // namespace ecml::search
