#include "ecml/train/weight_average.h"

#include <algorithm>

#include "ecml/core/error.h"
#include "ecml/model/model_file.h"

namespace ecml::train {

std::vector<torch::Tensor> WeightTensors(model::EnergyNet& net) {
  std::vector<torch::Tensor> tensors = net.parameters();
  for (const auto& b : net.module().buffers()) tensors.push_back(b);
  return tensors;
}

void CopyWeights(model::EnergyNet& from, model::EnergyNet& to, const std::string& what) {
  torch::NoGradGuard no_grad;
  const auto a = WeightTensors(from), b = WeightTensors(to);
  if (a.size() != b.size()) Fail(what, ": the networks do not match (", a.size(), " and ", b.size(), " weight tensors)");
  for (std::size_t i = 0; i < a.size(); ++i) b[i].copy_(a[i]);
}

WeightAverage::WeightAverage(model::EnergyNet& net, double decay)
    : net_(model::CreateEnergyNet(net.spec(), net.device())), decay_(decay) {
  if (!(decay >= 0 && decay < 1)) Fail("weight average: the decay must be in [0, 1), got ", decay);
  net_->set_precision(net.precision());
  CopyWeights(net, *net_, "weight average");
  net_->train(false);
}

double WeightAverage::CurrentDecay() const {
  const double n = static_cast<double>(updates_);
  return std::min(decay_, (1.0 + n) / (10.0 + n));
}

void WeightAverage::Update(model::EnergyNet& net) {
  torch::NoGradGuard no_grad;
  const double d = CurrentDecay();
  const auto from = WeightTensors(net), to = WeightTensors(*net_);
  ECML_CHECK(from.size() == to.size(), "weight average: ", from.size(), " weight tensors, the average has ", to.size());
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (to[i].is_floating_point())
      to[i].mul_(d).add_(from[i].detach().to(to[i].dtype()), 1.0 - d);
    else
      to[i].copy_(from[i]);  // counters and indices are not averaged
  }
  ++updates_;
}

std::string WeightAverage::Serialize() { return model::SerializeModule(net_->module()); }

void WeightAverage::Restore(const std::string& bytes, std::int64_t updates, const std::string& source) {
  if (updates < 0) Fail(source, ": the weight average has a negative update count (", updates, ")");
  model::DeserializeModule(net_->module(), bytes, source + " (weight average)", net_->device());
  updates_ = updates;
  net_->train(false);
}

}  // namespace ecml::train
