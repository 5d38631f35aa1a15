#pragma once
/// Localize: one lidar scan against a satellite map with a learned energy (paper Sec. III-D). The
/// glue where the models (model/) meet the torch-free search (search/):
///   grid = PoseGrid(map, tile, headings, roi)         the candidate poses
///   energy = ModelPoseEnergy(model, renderer, scan)   E(pose) = -score(BEV(heading), tile(x, y))
///   result = SearchEnergies(energy, grid, options)    exhaustive or two-stage
#include <torch/torch.h>

#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/point_cloud.h"
#include "ecml/geo/satellite_map.h"
#include "ecml/model/energy_model.h"
#include "ecml/search/cascade.h"
#include "ecml/search/search.h"

namespace ecml::localize {

/// The learned energy of candidate poses. The BEV is rendered once per heading (points rotated,
/// exact) and cached; for each heading the poses of a batch are scored with
/// EnergyModel::ScoreWindow over the smallest map window holding their tiles, so that a model
/// can share work (its first conv) between overlapping tiles. A dense model (EnergyModel::dense)
/// instead computes the map's features once and, per heading, the energies of every position
/// in one pass (cached); poses are then looked up. The model should be in eval mode.
class ModelPoseEnergy {
 public:
  /// Throws ecml::Error when the map's resolution differs from the renderer's, the renderer
  /// does not produce the model's input, or no point of the scan passes the height threshold.
  ModelPoseEnergy(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                  const geo::SatelliteMap& map, int batch_size = 256);
  /// The BEV [Cl, d, d] of the scan at a heading in degrees, on the model's device.
  using BevSource = std::function<torch::Tensor(double heading_deg)>;
  /// The same over a map already in memory: rgb [3, H, W] in [0, 1], at the renderer's
  /// resolution (the caller checks it). Used by training-time validation on cropped maps.
  /// `bevs` gives the BEVs when set (an ensemble's turned and mirrored views share one render
  /// per heading this way; the source then checks the scan's points); otherwise `renderer`
  /// draws `cloud`.
  ModelPoseEnergy(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                  torch::Tensor rgb, int batch_size = 256, BevSource bevs = {});
  /// A dense model forgets this map's features (EnergyModel::ForgetMapFeatures).
  ~ModelPoseEnergy();
  ModelPoseEnergy(const ModelPoseEnergy&) = delete;
  ModelPoseEnergy& operator=(const ModelPoseEnergy&) = delete;

  /// Energies (= -score) of `poses`.
  std::vector<float> operator()(const std::vector<search::GridPose>& poses);

  /// The BEV [Cl, d, d] at `heading_deg` (cached by heading).
  const torch::Tensor& Bev(double heading_deg);

  /// Dense models: scores [H - d + 1, W - d + 1] of every tile top-left at `heading_deg` (cached).
  /// A model with template_turn_deg() R > 0 scores it from the BEV at the nearest multiple of
  /// 2 R degrees, its template turned by the difference (at most R).
  torch::Tensor DenseScores(double heading_deg);

  /// The dense scores kept: the headings last scored, up to this many bytes (a search asks for a
  /// heading's poses together, so a large map's query need not hold every heading at once), and
  /// always every heading of the call in progress. A heading dropped and asked again is scored
  /// again, to the same energies.
  static constexpr std::int64_t kDenseCacheBytes = std::int64_t{4} << 20;
  void set_dense_cache_bytes(std::int64_t bytes) { dense_cache_bytes_ = bytes; }

  /// The heading whose BEV goes through the lidar tower for `heading_deg` when templates turn by
  /// up to `turn_deg` (> 0): the nearest multiple of 2 turn_deg.
  static double TemplateAnchor(double heading_deg, double turn_deg);

  /// The turned templates go into (and come from) `templates` instead of this energy's own map:
  /// energies of one scan over several crops of a map then make each template once.
  void share_templates(std::map<double, torch::Tensor>* templates) { shared_templates_ = templates; }

 private:
  void CheckModelInput() const;
  /// Dense scores of the `headings` not scored yet from their anchors' templates (one tower pass
  /// per anchor, kept across calls: a search scores its poses in chunks).
  void ScoreHeadingsTurned(const std::vector<double>& headings);
  /// Keeps `scores` as the dense scores of `heading`, dropping the oldest headings beyond the
  /// cache's bytes that the call in progress does not ask for.
  void KeepDense(double heading, torch::Tensor scores);

  model::EnergyModel& model_;
  const bev::BevRenderer& renderer_;
  const PointCloud& cloud_;
  std::optional<bev::GroundPlane> plane_;  // fitted at the first render that needs it
  const int batch_size_;
  BevSource source_;
  torch::Tensor map_;  // [3, H, W] on the model's device
  std::map<double, torch::Tensor> bevs_;
  torch::Tensor features_;                     // dense models: MapFeatures(map_)
  std::map<double, torch::Tensor> dense_;      // dense models: heading -> scores (CPU, fp32)
  std::deque<double> dense_order_;             // dense_'s headings, oldest first
  std::int64_t dense_bytes_ = 0;               // dense_'s scores, bytes
  std::int64_t dense_cache_bytes_ = kDenseCacheBytes;
  std::set<double> in_use_;                    // the headings of the call in progress
  std::map<double, torch::Tensor> templates_;  // dense models turning templates: anchor -> its template
  std::map<double, torch::Tensor>* shared_templates_ = nullptr;  // share_templates: used instead of templates_
};

/// Throws ecml::Error naming the map when it is smaller than one tile_px x tile_px tile.
void CheckMapHoldsATile(const geo::SatelliteMap& map, int tile_px);

/// Searches `map` for the pose of `cloud`. Throws ecml::Error for user errors (map smaller than
/// one tile, resolution mismatch, empty scan, bad options).
search::SearchResult Localize(model::EnergyModel& model, const bev::BevRenderer& renderer, const PointCloud& cloud,
                      const geo::SatelliteMap& map, const search::SearchOptions& options);

/// The cascade (search/cascade.h) on `map`: `proposal` (a dense model: every pose in one pass per
/// heading) proposes, `scorer` (ECML-CT) refines. Each model renders the scan with its own
/// renderer (the caller sets cascade.proposal_temperature, normally the proposal model file's).
/// Throws ecml::Error as Localize
/// does, and when the two models do not share tile size and resolution.
search::CascadeResult LocalizeCascade(model::EnergyModel& proposal, const bev::BevRenderer& proposal_renderer,
                              model::EnergyModel& scorer, const bev::BevRenderer& scorer_renderer,
                              const PointCloud& cloud, const geo::SatelliteMap& map, const search::SearchOptions& options,
                              const search::CascadeOptions& cascade);

}  // namespace ecml::localize
