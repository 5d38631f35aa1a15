#include "ecml/train/checkpoint.h"

#include <cstring>

#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"
#include "ecml/model/model_file.h"

namespace ecml::train {
namespace {

void PutBlock(std::string& out, const std::string& block) {
  const std::uint64_t n = block.size();
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((n >> (8 * i)) & 0xFFu));
  out += block;
}

std::string GetBlock(const std::string& in, std::size_t& pos, const std::string& path, const char* what) {
  if (pos + 8 > in.size()) Fail("checkpoint ", path, ": truncated before the ", what);
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[pos + static_cast<std::size_t>(i)])) << (8 * i);
  pos += 8;
  if (n > in.size() - pos) Fail("checkpoint ", path, ": the ", what, " runs past the end of the file");
  std::string block = in.substr(pos, n);
  pos += n;
  return block;
}

}  // namespace

std::string CheckpointPayload(model::EnergyNet& net, torch::optim::Optimizer& optimizer, const CheckpointState& state,
                              WeightAverage* average) {
  nlohmann::json header;
  header["step"] = state.step;
  header["elapsed_s"] = state.elapsed_s;
  header["best_val"] = state.best_val;
  header["has_best"] = state.has_best;
  header["config"] = state.config;
  header["config_yaml"] = state.config_yaml;
  header["extra"] = state.extra;
  header["spec"] = model::ToJson(net.spec());
  if (average) header["average_updates"] = average->updates();
  const torch::Tensor rng = at::detail::getDefaultCPUGenerator().get_state().contiguous();
  std::string rng_bytes(static_cast<const char*>(rng.data_ptr()), static_cast<std::size_t>(rng.numel()));
  std::string payload;
  PutBlock(payload, header.dump());
  PutBlock(payload, model::SerializeModule(net.module()));
  PutBlock(payload, model::SerializeOptimizer(optimizer));
  PutBlock(payload, rng_bytes);
  if (average) PutBlock(payload, average->Serialize());  // optional: checkpoints before it end here
  return payload;
}

void SaveCheckpoint(const std::string& path, model::EnergyNet& net, torch::optim::Optimizer& optimizer,
                    const CheckpointState& state, WeightAverage* average) {
  WriteCheckedFile(path, kCheckpointMagic, CheckpointPayload(net, optimizer, state, average));
}

LoadedCheckpoint LoadCheckpoint(const std::string& path) {
  return ParseCheckpointPayload(ReadCheckedFile(path, kCheckpointMagic), path);
}

LoadedCheckpoint ParseCheckpointPayload(const std::string& payload, const std::string& path) {
  std::size_t pos = 0;
  LoadedCheckpoint out;
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(GetBlock(payload, pos, path, "header"));
    out.state.step = header.at("step").get<std::int64_t>();
    out.state.elapsed_s = header.at("elapsed_s").get<double>();
    out.state.best_val = header.at("best_val").get<double>();
    out.state.has_best = header.at("has_best").get<bool>();
    out.state.config = header.at("config");
    out.state.config_yaml = header.at("config_yaml").get<std::string>();
    out.state.extra = header.at("extra");
    out.average_updates = header.value("average_updates", std::int64_t{0});
  } catch (const nlohmann::json::exception& e) {
    Fail("checkpoint ", path, ": bad header (", e.what(), ")");
  }
  out.spec = model::ModelSpecFromJson(header.at("spec"), "checkpoint " + path);
  out.module_bytes = GetBlock(payload, pos, path, "weights");
  out.optimizer_bytes = GetBlock(payload, pos, path, "optimizer state");
  out.rng_bytes = GetBlock(payload, pos, path, "RNG state");
  if (header.contains("average_updates")) out.average_bytes = GetBlock(payload, pos, path, "weight average");
  if (pos != payload.size()) Fail("checkpoint ", path, ": ", payload.size() - pos, " bytes after the last block");
  return out;
}

void RestoreCheckpoint(const LoadedCheckpoint& loaded, model::EnergyNet& net, torch::optim::Optimizer& optimizer,
                       const std::string& source) {
  model::DeserializeModule(net.module(), loaded.module_bytes, source, net.device());
  model::DeserializeOptimizer(optimizer, loaded.optimizer_bytes, source);
  net.set_spec(loaded.spec, source);
  auto generator = at::detail::getDefaultCPUGenerator();
  const torch::Tensor current = generator.get_state();
  if (static_cast<std::size_t>(current.numel()) != loaded.rng_bytes.size())
    Fail("checkpoint ", source, ": RNG state of ", loaded.rng_bytes.size(), " bytes, expected ", current.numel());
  torch::Tensor state = torch::empty({current.numel()}, torch::kUInt8);
  std::memcpy(state.data_ptr(), loaded.rng_bytes.data(), loaded.rng_bytes.size());
  generator.set_state(state);
}

}  // namespace ecml::train
