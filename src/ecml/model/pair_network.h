#pragma once
/// PairNetwork: the interface of the networks that score a lidar ⊕ satellite pair as one input,
/// ECML-CT's CCT and ECML-CNN (the classifier baseline is ECML-CNN's network). EnergyNet reaches
/// both through it, and the split first conv (split_first_conv.h) needs nothing else.
#include <torch/torch.h>

namespace ecml::model {

class PairNetwork {
 public:
  virtual ~PairNetwork() = default;
  /// input [B, Cl + 3, d, d], normalised -> [B] scores.
  virtual torch::Tensor forward(const torch::Tensor& input) = 0;
  /// The conv over the 4-channel input that opens the network.
  virtual torch::nn::Conv2d& first_conv() = 0;
  /// The network after the first conv: `conv1_out` is first_conv()(input), before its ReLU.
  virtual torch::Tensor forward_from_first_conv(const torch::Tensor& conv1_out) = 0;
};

}  // namespace ecml::model
