#pragma once
/// The learned energy E(I_L, I_S) = -score(I_L ⊕ I_S) (paper Eq. 1-2) behind one interface that
/// scores pairs in batches, so that search, training, evaluation and faster backends (shared
/// first conv, bf16, proposal energies) all plug in the same way.
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

namespace ecml::model {

class EnergyModel {
 public:
  virtual ~EnergyModel() = default;

  /// lidar [B, Cl, d, d] (BEV as rendered, values in [0, 1]), sat [B, 3, d, d] (RGB in [0, 1])
  /// -> scores [B]; higher = better match; energy = -score. Normalisation happens inside.
  virtual torch::Tensor Score(const torch::Tensor& lidar, const torch::Tensor& sat) = 0;

  /// One BEV against many tiles of one satellite window: lidar [Cl, d, d], window [3, H, W],
  /// top_left [N, 2] (int64 x, y of each tile's top-left pixel in the window) -> scores [N].
  /// The default crops and calls Score in chunks of `batch`; models may override it to share
  /// work between overlapping tiles (the first conv is linear over the channel concatenation).
  virtual torch::Tensor ScoreWindow(const torch::Tensor& lidar, const torch::Tensor& window,
                                    const torch::Tensor& top_left, int batch = 256);

  /// Dense (two-tower) models score every position of a map at once: E(x, y) is a correlation
  /// of satellite features with a lidar template (OrienterNet-style). Default: not dense.
  virtual bool dense() const { return false; }
  /// Features of a whole satellite map [3, H, W] (RGB in [0, 1]) for ScoreAllPositions; computed
  /// once per map. Throws unless dense().
  virtual torch::Tensor MapFeatures(const torch::Tensor& map);
  /// Scores of every tile position for each BEV: lidar [T, Cl, D, D] (D = lidar_px()) and
  /// features of an H x W map -> [T, H - d + 1, W - d + 1]; element [t, y, x] scores the tile
  /// whose top-left pixel is (x, y), the BEV centred on that tile. Throws unless dense().
  virtual torch::Tensor ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& features);
  /// `features` (from MapFeatures) will not be scored against again: whatever the model keeps for
  /// them can go now rather than at its next call (EnergyNet: their spectrum). Default: nothing kept.
  virtual void ForgetMapFeatures(const torch::Tensor& features) { (void)features; }
  /// Dense models: how many pixels around a map pixel its features see (MapFeatures of a crop
  /// with this margin gives the whole map's features inside the margin, so a large map can be
  /// scored in windows); -1 (the default): features that depend on the whole map.
  virtual int map_feature_radius() const { return -1; }
  /// The largest angle, in degrees, by which a dense model turns one heading's lidar template to
  /// score the headings near it (TurnableTemplate, ScoreTurnedTemplate); 0 (the default): every heading's BEV
  /// goes through the lidar tower.
  virtual double template_turn_deg() const { return 0.0; }
  /// The lidar template of the BEV `lidar` [1, Cl, D, D] drawn at some heading h (what the lidar
  /// tower makes of it; callers keep it for ScoreTurnedTemplate). Throws unless template_turn_deg() > 0.
  virtual torch::Tensor TurnableTemplate(const torch::Tensor& lidar);
  /// ScoreAllPositions of the BEVs at headings h + turns_deg[t], t = 0..T-1, from the template of
  /// the BEV at h turned by each angle (at most template_turn_deg()) instead of each heading's BEV
  /// through the lidar tower -> [T, H - d + 1, W - d + 1].
  virtual torch::Tensor ScoreTurnedTemplate(const torch::Tensor& lidar_template, const std::vector<double>& turns_deg,
                                            const torch::Tensor& features);

  virtual int tile_px() const = 0;         ///< d
  /// D: the BEV's side. d for every pair model; a dense model's lidar template may be larger
  /// than the tile (it then sees the map around the tile too, see ModelSpec::bev_px).
  virtual int lidar_px() const { return tile_px(); }
  virtual int lidar_channels() const = 0;  ///< Cl
  virtual torch::Device device() const = 0;
};

}  // namespace ecml::model
