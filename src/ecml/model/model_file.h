#pragma once
/// Model files: a ModelSpec (JSON) and the weights (a torch archive) inside ecml's checksummed
/// container (core/checked_file.h, magic "ECMLMODEL1"). A model file is all `ecml localize` needs.
#include <torch/torch.h>

#include <memory>
#include <string>

#include "ecml/model/energy_net.h"

namespace ecml::model {

inline constexpr const char* kModelFileMagic = "ECMLMODEL1";

/// Writes spec + weights atomically.
void SaveModelFile(const std::string& path, EnergyNet& net);
/// Reads, verifies the checksum, rebuilds the net on `device`, loads the weights; the net is in
/// eval mode. Throws ecml::Error naming the file when it is missing, corrupt or not a model file.
std::shared_ptr<EnergyNet> LoadModelFile(const std::string& path, torch::Device device);
/// Only the spec of a model file (cheap: no module is built).
ModelSpec ReadModelSpec(const std::string& path);

/// A module's parameters and buffers as bytes (torch::serialize::OutputArchive).
std::string SerializeModule(torch::nn::Module& module);
/// Loads bytes from SerializeModule into a module of the same structure; throws ecml::Error
/// naming `source` when they do not fit.
void DeserializeModule(torch::nn::Module& module, const std::string& bytes, const std::string& source,
                       torch::Device device = torch::kCPU);

/// Same for an optimizer's state (Adam moments, step counts), for training checkpoints.
std::string SerializeOptimizer(torch::optim::Optimizer& optimizer);
void DeserializeOptimizer(torch::optim::Optimizer& optimizer, const std::string& bytes,
                          const std::string& source);

}  // namespace ecml::model
