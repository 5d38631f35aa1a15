#pragma once
/// Training examples: one frame's BEV, its candidate window (the dense grid) and its random
/// tiles, augmented; and the deterministic batch of any optimiser step (seed, step) -> batch,
/// which is what makes --resume reproduce an uninterrupted run.
#include <torch/torch.h>

#include <cstdint>
#include <random>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/train/candidate_sampler.h"
#include "ecml/train/dataset.h"
#include "ecml/train/hard_negatives.h"
#include "ecml/train/train_config.h"

namespace ecml::train {

struct Example {
  torch::Tensor lidar;         ///< [Cl, d, d] BEV in [0, 1]
  torch::Tensor window;        ///< [3, d + 2r, d + 2r]: the dense candidates; the truth is at offset (r, r)
  /// [M, 3, c, c] random distant tiles, c = d, or the BEV's side when it is larger (model.bev_px:
  /// the tile with the context the lidar template sees; past the map's border the mean colour).
  torch::Tensor random_tiles;
  int dense_radius_px = 0;     ///< r
  /// With a BEV larger than the tile (model.bev_px = d + 2p): the window grown by p on each side
  /// [3, d + 2r + 2p], what the dense scores read, so that every dense position's template lies
  /// on real map as a position inside a test map does (past the map's border: the mean colour).
  /// Cut exactly to the template, the plain window would have the truth alone meet no zero
  /// features, a mark a model can learn instead of the map. Undefined without context.
  torch::Tensor context_window;
  /// [(2r+1)^2] bool, row-major like the dense grid: the dense tiles that are candidates (on the
  /// map); undefined when all are. The window's pixels off the map are filler.
  torch::Tensor dense_valid;
  /// [d + 2r, d + 2r] above-ground occupancy in [0, 1] of the window's pixels (the map's
  /// occupancy.tif, turned and flipped with the window); undefined when the map has none.
  torch::Tensor occupancy;
  std::string scan_path;       ///< the frame's scan (named when its loss goes wrong)
  int index = 0;               ///< place in its step's batch (all shards together)

  /// d (the BEV may be larger: model.bev_px).
  int tile_px() const { return static_cast<int>(window.size(-1)) - 2 * dense_radius_px; }
  int candidates() const { return (2 * dense_radius_px + 1) * (2 * dense_radius_px + 1) + static_cast<int>(random_tiles.size(0)); }
  /// [candidates()] bool: which candidates count (the dense mask, then the random tiles); undefined when all do.
  torch::Tensor candidate_mask() const;
  /// The true tile [3, d, d] (the centre of the window).
  torch::Tensor true_tile() const;
  /// The random tiles themselves [M, 3, d, d] (their centres when they carry context).
  torch::Tensor random_tile_centres() const;
};

struct Batch {
  std::int64_t step = 0;
  std::vector<Example> examples;  ///< this shard's part of the step's batch
  int global_examples = 0;        ///< examples of the whole step, all shards together
};

/// Builds the batches of a training run.
class ExampleFactory {
 public:
  ExampleFactory(const TrainingData& data, const TrainConfig& config);

  std::int64_t steps_per_epoch() const;
  /// The batch of optimiser step `step`: frames in a per-epoch permutation, candidates and
  /// augmentation of example i from an RNG seeded by (seed, step, i) alone. With `shards` > 1
  /// only the examples i = shard, shard + shards, ... (a distributed sampler: the ranks of a
  /// group together make exactly the batch of one process). `mined`: the hard negatives of the
  /// training frames (candidates.mined draws from them; null or empty: none mined yet).
  Batch MakeBatch(std::int64_t step, int shard = 0, int shards = 1, const MinedNegatives* mined = nullptr) const;
  /// One augmented example of `frame`, its mined negatives `mined` (may be null).
  Example MakeExample(const TrainFrame& frame, std::mt19937_64& rng,
                      const std::vector<CandidateSet::Centre>* mined = nullptr) const;

 private:
  const TrainingData& data_;
  const TrainConfig config_;
  bev::BevRenderer renderer_;
  CandidateSampler sampler_;
  std::vector<std::vector<CandidateSet::Centre>> route_;  ///< per map: tile centres of its training frames
};

/// A 64-bit seed mixing a run seed with stream/index numbers (SplitMix64).
std::uint64_t MixSeed(std::uint64_t seed, std::uint64_t a, std::uint64_t b = 0);

}  // namespace ecml::train
