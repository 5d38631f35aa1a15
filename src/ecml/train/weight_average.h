#pragma once
/// An exponential moving average of a network's weights (Polyak averaging): a second network of
/// the same spec whose weights follow the trained one's, w_avg <- d w_avg + (1 - d) w after every
/// optimiser step, with the warm-up decay d = min(decay, (1 + n) / (10 + n)) after n updates.
/// The average is the model validated and shipped when training asks for it (optim.ema_decay):
/// it smooths the step-to-step wandering that moves single held-out waypoints between modes.
#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ecml/model/energy_net.h"

namespace ecml::train {

/// The parameters, then the buffers: everything a network's weights are.
std::vector<torch::Tensor> WeightTensors(model::EnergyNet& net);
/// Copies the weights of `from` into `to`; throws ecml::Error naming `what` when their networks differ.
void CopyWeights(model::EnergyNet& from, model::EnergyNet& to, const std::string& what);

class WeightAverage {
 public:
  /// Starts at `net`'s weights (spec, precision and device too); decay in [0, 1).
  WeightAverage(model::EnergyNet& net, double decay);

  /// One optimiser step of `net` (the same architecture) folded into the average.
  void Update(model::EnergyNet& net);

  /// The averaged network (eval mode).
  model::EnergyNet& net() { return *net_; }
  std::int64_t updates() const { return updates_; }
  double decay() const { return decay_; }
  /// The decay the next update uses.
  double CurrentDecay() const;

  /// The averaged weights as bytes, and back (from a checkpoint; `source` names it in errors).
  std::string Serialize();
  void Restore(const std::string& bytes, std::int64_t updates, const std::string& source);

 private:
  std::shared_ptr<model::EnergyNet> net_;
  double decay_;
  std::int64_t updates_ = 0;
};

}  // namespace ecml::train
