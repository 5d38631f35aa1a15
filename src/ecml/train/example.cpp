#include "ecml/train/example.h"

#include <algorithm>
#include <atomic>
#include <numeric>

#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/model/image_tensor.h"
#include "ecml/train/augment.h"

namespace ecml::train {

std::uint64_t MixSeed(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  auto splitmix = [](std::uint64_t x) {
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
  };
  return splitmix(splitmix(splitmix(seed) ^ a) ^ (b * 0xD6E8FEB86659FD93ull));
}

torch::Tensor Example::true_tile() const {
  const int64_t r = dense_radius_px, d = tile_px();
  return window.slice(1, r, r + d).slice(2, r, r + d);
}

torch::Tensor Example::random_tile_centres() const {
  const int64_t d = tile_px(), p = (random_tiles.size(-1) - d) / 2;
  return p == 0 ? random_tiles : random_tiles.slice(2, p, p + d).slice(3, p, p + d);
}

torch::Tensor Example::candidate_mask() const {
  if (!dense_valid.defined()) return {};
  return torch::cat({dense_valid, torch::ones({random_tiles.size(0)}, torch::kBool)});
}

ExampleFactory::ExampleFactory(const TrainingData& data, const TrainConfig& config)
    : data_(data),
      config_(config),
      renderer_(BevOptionsFromConfig(config)),
      sampler_(CandidateOptions{config.model.tile_px, config.candidates.dense_radius_px, config.candidates.random,
                                config.candidates.random_min_distance_px, config.candidates.on_route,
                                config.candidates.mined,
                                config.candidates.mask_off_map}),
      route_(data.maps.size()) {
  for (const TrainFrame& f : data_.train) route_[static_cast<std::size_t>(f.map_index)].push_back({f.cx, f.cy});
}

std::int64_t ExampleFactory::steps_per_epoch() const {
  return std::max<std::int64_t>(1, static_cast<std::int64_t>(data_.train.size()) / config_.optim.batch_frames);
}

Batch ExampleFactory::MakeBatch(std::int64_t step, int shard, int shards, const MinedNegatives* mined) const {
  ECML_CHECK(shards >= 1 && shard >= 0 && shard < shards, "shard ", shard, " of ", shards);
  const std::int64_t per_epoch = steps_per_epoch();
  const std::int64_t epoch = step / per_epoch, within = step % per_epoch;
  std::vector<std::size_t> order(data_.train.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 shuffle_rng(MixSeed(config_.schedule.seed, 1, static_cast<std::uint64_t>(epoch)));
  std::shuffle(order.begin(), order.end(), shuffle_rng);
  const std::uint64_t step_seed = MixSeed(config_.schedule.seed, 2, static_cast<std::uint64_t>(step));
  Batch batch;
  batch.step = step;
  batch.global_examples = config_.optim.batch_frames;
  for (int i = shard; i < config_.optim.batch_frames; i += shards) {
    // Each example has its own stream, so that any shard makes exactly its part of the batch.
    std::mt19937_64 rng(MixSeed(step_seed, 3, static_cast<std::uint64_t>(i)));
    const std::size_t k = static_cast<std::size_t>(within * config_.optim.batch_frames + i) % order.size();
    // A frame that cannot make an example (a scan with no point above the BEV's height threshold,
    // e.g. open desert) is replaced by the next one of the epoch's order: deterministic, so a
    // resumed run sees the same batches.
    for (std::size_t tries = 0;; ++tries) {
      const std::size_t f = order[(k + tries) % order.size()];
      const TrainFrame& frame = data_.train[f];
      const bool has_mined = mined && !mined->empty() && f < mined->per_frame.size();
      try {
        batch.examples.push_back(MakeExample(frame, rng, has_mined ? &mined->per_frame[f] : nullptr));
        batch.examples.back().index = i;
        break;
      } catch (const Error& e) {
        if (tries + 1 >= order.size()) throw;
        static std::atomic<int> warned{0};
        if (warned.fetch_add(1) < 10)
          log::Warn(frame.scan_path, ": skipped in training: ", e.what());
      }
    }
  }
  return batch;
}

Example ExampleFactory::MakeExample(const TrainFrame& frame, std::mt19937_64& rng,
                                    const std::vector<CandidateSet::Centre>* mined) const {
  const geo::SatelliteMap& map = *data_.maps[static_cast<std::size_t>(frame.map_index)];
  const double noise_deg = config_.data.heading_noise_deg;
  const double noise = std::uniform_real_distribution<double>(-1.0, 1.0)(rng) * noise_deg;
  const CandidateSet set =
      sampler_.Sample(map, frame.cx, frame.cy, rng, &route_[static_cast<std::size_t>(frame.map_index)], mined);
  const JointTransform transform = JointTransform::Random(config_.augment, rng);
  const ColourJitter jitter = ColourJitter::Random(config_.augment, rng);
  // Drawn only when on, so that configs without map randomization keep their random stream.
  const TrainConfig::Augment& a = config_.augment;
  const bool degrade = a.gamma > 0 || a.channel_gain > 0 || a.blur_px > 0 || a.noise > 0;
  const MapDegradation degradation = degrade ? MapDegradation::Random(a, rng) : MapDegradation{};

  Example ex;
  ex.dense_radius_px = set.dense_radius_px;
  ex.scan_path = frame.scan_path;
  ex.lidar = transform.Apply(model::ImageToTensor(RenderFrameBev(frame, renderer_, DegToRad(noise))));
  torch::Tensor window = model::ImageToTensor(set.dense_valid.empty() ? map.Crop(set.truth_cx, set.truth_cy, set.window_px)
                                                                       : map.CropPadded(set.truth_cx, set.truth_cy, set.window_px));
  // Random tiles with the context a larger BEV sees (model.bev_px), as the dense grid has it.
  const int d = std::max(config_.model.tile_px, config_.model.bev_px);  // the random tiles' side
  std::vector<torch::Tensor> tiles;
  tiles.reserve(set.random.size());
  for (const auto& c : set.random) tiles.push_back(model::ImageToTensor(map.CropPadded(c.cx, c.cy, d)));
  torch::Tensor random = tiles.empty() ? torch::zeros({0, 3, d, d}) : torch::stack(tiles);
  // The jitter's pivot: the mean of the true tile's surroundings that are on the map (the filler
  // off the map is their mean colour already).
  const double pivot = window.mean().item<double>();
  ex.window = transform.Apply(jitter.Apply(window, pivot));
  const int context = (d - config_.model.tile_px) / 2;
  if (context > 0) {
    const Image grown = map.CropPadded(set.truth_cx, set.truth_cy, set.window_px + 2 * context);
    ex.context_window = transform.Apply(jitter.Apply(model::ImageToTensor(grown), pivot));
  }
  if (!set.dense_valid.empty()) {
    // The mask is the dense grid's image: it turns and flips with the window.
    const int side = 2 * set.dense_radius_px + 1;
    torch::Tensor valid = torch::empty({side * side}, torch::kBool);
    for (int i = 0; i < side * side; ++i) valid[i] = static_cast<bool>(set.dense_valid[static_cast<std::size_t>(i)]);
    ex.dense_valid = transform.Apply(valid.reshape({1, side, side})).reshape({side * side});
  }
  ex.random_tiles = transform.Apply(jitter.Apply(random, pivot));
  const auto map_index = static_cast<std::size_t>(frame.map_index);
  if (map_index < data_.occupancy.size() && data_.occupancy[map_index]) {
    const geo::SatelliteMap& occupancy = *data_.occupancy[map_index];
    const Image cut = set.dense_valid.empty() ? occupancy.Crop(set.truth_cx, set.truth_cy, set.window_px)
                                              : occupancy.CropPadded(set.truth_cx, set.truth_cy, set.window_px);
    ex.occupancy = transform.Apply(model::ImageToTensor(cut).narrow(0, 0, 1))[0];
  }
  if (degrade) {
    ex.window = degradation.Apply(ex.window);
    if (ex.context_window.defined()) ex.context_window = degradation.Apply(ex.context_window);
    ex.random_tiles = degradation.Apply(ex.random_tiles);
  }
  return ex;
}

}  // namespace ecml::train
