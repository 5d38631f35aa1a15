#pragma once
/// Training checkpoints: model weights, optimizer state, step, RNG state, effective config and
/// the model spec (normalisation included), in one checksummed file written atomically
/// (core/checked_file.h, magic "ECMLCKPT1"). The checksum is verified before anything loads.
#include <torch/torch.h>

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "ecml/model/energy_net.h"
#include "ecml/train/weight_average.h"

namespace ecml::train {

inline constexpr const char* kCheckpointMagic = "ECMLCKPT1";

/// What a checkpoint holds besides the weights.
struct CheckpointState {
  std::int64_t step = 0;         ///< optimiser steps done
  double elapsed_s = 0;          ///< training wall time so far
  double best_val = 0;           ///< best validation metric so far (lower is better)
  bool has_best = false;
  nlohmann::json config;         ///< effective TrainConfig (JSON)
  std::string config_yaml;       ///< the same as YAML
  nlohmann::json extra = nlohmann::json::object();  ///< free-form (validation history, ...)
};

/// Writes net (spec + weights), optimizer, state and, when given, the weight average to `path`.
void SaveCheckpoint(const std::string& path, model::EnergyNet& net, torch::optim::Optimizer& optimizer,
                    const CheckpointState& state, WeightAverage* average = nullptr);

/// A checkpoint read back: its spec and bytes, to be applied with RestoreCheckpoint.
struct LoadedCheckpoint {
  CheckpointState state;
  model::ModelSpec spec;
  std::string module_bytes, optimizer_bytes, rng_bytes;
  std::string average_bytes;         ///< the weight average's weights; empty when it had none
  std::int64_t average_updates = 0;  ///< its update count
};

/// What SaveCheckpoint writes inside its checked file (for sharing a state in memory).
std::string CheckpointPayload(model::EnergyNet& net, torch::optim::Optimizer& optimizer, const CheckpointState& state,
                              WeightAverage* average = nullptr);

/// Reads and verifies `path`; throws ecml::Error naming the file when it is missing, corrupt,
/// truncated or not a checkpoint.
LoadedCheckpoint LoadCheckpoint(const std::string& path);
/// A CheckpointPayload read back; `source` names it in errors.
LoadedCheckpoint ParseCheckpointPayload(const std::string& payload, const std::string& source);

/// Loads weights, optimizer state and the CPU RNG state into a net built from `loaded.spec`.
void RestoreCheckpoint(const LoadedCheckpoint& loaded, model::EnergyNet& net, torch::optim::Optimizer& optimizer,
                       const std::string& source);

}  // namespace ecml::train
