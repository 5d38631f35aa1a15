#include "ecml/model/model_file.h"

#include <cstdint>
#include <cstring>
#include <sstream>

#include "ecml/core/checked_file.h"
#include "ecml/core/error.h"

namespace ecml::model {

namespace {

// Payload: [u64 json length][spec JSON][weights archive].
std::string Pack(const std::string& json, const std::string& weights) {
  std::string out(sizeof(std::uint64_t), '\0');
  const std::uint64_t n = json.size();
  std::memcpy(out.data(), &n, sizeof n);
  return out + json + weights;
}

void Unpack(const std::string& payload, const std::string& path, std::string& json, std::string& weights) {
  std::uint64_t n = 0;
  if (payload.size() < sizeof n) Fail("model file ", path, ": payload too short");
  std::memcpy(&n, payload.data(), sizeof n);
  if (n > payload.size() - sizeof n) Fail("model file ", path, ": bad spec length ", n);
  json = payload.substr(sizeof n, n);
  weights = payload.substr(sizeof n + n);
}

ModelSpec ParseSpec(const std::string& json, const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json);
  } catch (const nlohmann::json::exception& e) {
    Fail("model file ", path, ": spec is not valid JSON (", e.what(), ")");
  }
  return ModelSpecFromJson(j, "model file " + path);
}

}  // namespace

std::string SerializeModule(torch::nn::Module& module) {
  torch::serialize::OutputArchive archive;
  module.save(archive);
  std::ostringstream out;
  archive.save_to(out);
  return out.str();
}

void DeserializeModule(torch::nn::Module& module, const std::string& bytes, const std::string& source,
                       torch::Device device) {
  try {
    std::istringstream in(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(in, device);
    module.load(archive);
  } catch (const c10::Error& e) {
    Fail(source, ": weights do not fit the model (", e.what_without_backtrace(), ")");
  }
}

std::string SerializeOptimizer(torch::optim::Optimizer& optimizer) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  std::ostringstream out;
  archive.save_to(out);
  return out.str();
}

void DeserializeOptimizer(torch::optim::Optimizer& optimizer, const std::string& bytes,
                          const std::string& source) {
  try {
    std::istringstream in(bytes);
    torch::serialize::InputArchive archive;
    archive.load_from(in);
    optimizer.load(archive);
  } catch (const c10::Error& e) {
    Fail(source, ": optimizer state does not fit (", e.what_without_backtrace(), ")");
  }
}

void SaveModelFile(const std::string& path, EnergyNet& net) {
  const std::string json = ToJson(net.spec()).dump(2);
  WriteCheckedFile(path, kModelFileMagic, Pack(json, SerializeModule(net.module())));
}

ModelSpec ReadModelSpec(const std::string& path) {
  std::string json, weights;
  Unpack(ReadCheckedFile(path, kModelFileMagic), path, json, weights);
  return ParseSpec(json, path);
}

std::shared_ptr<EnergyNet> LoadModelFile(const std::string& path, torch::Device device) {
  std::string json, weights;
  Unpack(ReadCheckedFile(path, kModelFileMagic), path, json, weights);
  const ModelSpec spec = ParseSpec(json, path);
  std::shared_ptr<EnergyNet> net;
  try {
    net = CreateEnergyNet(spec, device);
  } catch (const Error& e) {
    Fail("model file ", path, ": ", e.what());
  }
  DeserializeModule(net->module(), weights, "model file " + path, device);
  net->train(false);
  return net;
}

}  // namespace ecml::model
