#pragma once
/// Trainer: the self-supervised training loop of `ecml train` (paper Sec. III-C) — data,
/// normalisation, Adam over the expected-tile loss, a background batch loader, checkpoints
/// (last few + best, atomic, checksummed), exact --resume, validation each epoch, the
/// posterior temperature fit, and the final model file.
#include <cstdint>
#include <memory>
#include <functional>
#include <string>

#include "ecml/model/energy_net.h"
#include "ecml/model/model_spec.h"
#include "ecml/train/distributed.h"
#include "ecml/train/train_config.h"
#include "ecml/train/validation.h"

namespace ecml::train {

struct TrainRunOptions {
  bool resume = false;         ///< continue from the newest OUT/ckpt_*.ckpt
  /// Warm start (when not resuming): a model file whose weights and normalisation the new run
  /// starts from, with a fresh optimiser at step 0. Its architecture and input (tile, resolution,
  /// BEV channels and heights) must be the config's. Training then accumulates across sessions
  /// from a shipped model.ecml even where only its checkpoint of an earlier step was kept.
  std::string init_from;
  bool progress = true;        ///< progress bar on stderr
  bool final_validation = true;  ///< validate + fit the temperature after the last step
  std::string command_line;    ///< recorded in the model spec's info
  /// Fault injection for tests: called with each step's mean loss before the optimiser step (it
  /// may change it, e.g. to NaN, to exercise the non-finite-loss stop).
  std::function<void(std::int64_t step, double& loss)> loss_hook;
  /// Data-parallel group (torchrun's conventions): every rank makes its shard of each step's
  /// batch, gradients are summed over the group, rank 0 alone validates and writes the output
  /// folder. A group trains the same trajectory as one process with the same config, whatever
  /// its size (so a group may resume with another size).
  DistOptions dist;
  /// Called by every rank with its final weights (tests compare the ranks).
  std::function<void(model::EnergyNet& net)> on_finish;
};

struct TrainSummary {
  std::int64_t start_step = 0, steps_done = 0, total_steps = 0, steps_per_epoch = 0;
  double seconds = 0;          ///< wall time of this session's steps
  double pairs_per_second = 0; ///< candidate pairs (forward + backward) per second
  double seconds_per_epoch = 0;
  bool stopped_by_time_limit = false;
  int train_frames = 0, val_frames = 0;
  ValidationReport final_validation;
  double temperature = 1.0;
  std::string model_path;      ///< OUT/model.ecml (rank 0 only)
  int rank = 0, world_size = 1;
};

/// Trains as configured into config.out_dir. Throws ecml::Error for bad data or options.
TrainSummary Train(const TrainConfig& config, const TrainRunOptions& options);

/// Newest checkpoint in `dir` ("" when none).
std::string LatestCheckpoint(const std::string& dir);

}  // namespace ecml::train
