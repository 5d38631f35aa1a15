#pragma once
/// Hard negatives mined from the model's own energy surface: for every training
/// frame, the places of its map that the current dense model scores highest outside the frame's
/// own neighbourhood: the look-alikes it confuses with the truth. Training draws some of its
/// distant candidates from them (candidates.mined), and mines again every candidates.mine_every
/// steps, so the negatives follow the model's confusions as it learns.
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/model/energy_net.h"
#include "ecml/train/candidate_sampler.h"
#include "ecml/train/dataset.h"
#include "ecml/train/train_config.h"

namespace ecml::train {

/// The mined tile centres of one mining pass, per training frame (indexed like TrainingData::train).
struct MinedNegatives {
  std::int64_t step = -1;  ///< the optimiser step whose weights mined them; -1: none yet
  std::vector<std::vector<CandidateSet::Centre>> per_frame;

  bool empty() const { return step < 0; }
  /// {"step": S, "frames": [[cx, cy, cx, cy, ...], ...]}: kept in checkpoints, so that a resumed
  /// run draws the same negatives as an uninterrupted one.
  nlohmann::json ToJson() const;
  /// Reads ToJson's form; throws ecml::Error naming `source` when it is malformed or holds
  /// another number of frames than `frames`.
  static MinedNegatives FromJson(const nlohmann::json& j, std::size_t frames, const std::string& source);
};

/// The `count` highest local maxima of dense scores [H - d + 1, W - d + 1] (top-left indexed, as
/// EnergyNet::ScoreAllPositions returns them) as tile centres (x + d/2, y + d/2): best first, each
/// at least `min_distance_px` (Chebyshev) from the truth centre (truth_cx, truth_cy), and each at
/// least `separation_px` from every one taken before it (non-maximum suppression). Fewer when
/// the map has no more such positions.
std::vector<CandidateSet::Centre> PeakCentres(const torch::Tensor& scores, int tile_px, int truth_cx, int truth_cy,
                                              int min_distance_px, int separation_px, int count);

/// One mining pass with `net` (a dense model: features once per map, the frame's BEV at its
/// true heading against every position) over `data.train`: per frame the
/// config.candidates.mine_pool best peaks at least the random tiles' distance from the truth,
/// config.candidates.mine_separation_px apart. A frame without BEV points gets none. The net is
/// put in eval mode and back; no gradient. Throws ecml::Error when the net is not dense.
MinedNegatives MineHardNegatives(model::EnergyNet& net, const TrainingData& data, const TrainConfig& config,
                                 std::int64_t step, bool progress);

}  // namespace ecml::train
