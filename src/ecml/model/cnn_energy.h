#pragma once
/// ECML-CNN (paper Sec. IV, the convolutional baseline): strided down-convolutions, then ResNet
/// blocks; the score is the mean of the last feature map over H, W and C.
#include <torch/torch.h>

#include <vector>

#include "ecml/model/pair_network.h"

namespace ecml::model {

struct CnnEnergyOptions {
  TORCH_ARG(int64_t, in_channels) = 4;    ///< lidar channels + 3 (RGB)
  TORCH_ARG(int64_t, image_size) = 64;    ///< d
  TORCH_ARG(int64_t, base_channels) = 32; ///< width of the first down-conv, doubled per down-conv
  TORCH_ARG(int64_t, num_down) = 3;       ///< 4x4 convs, stride 2, pad 1, each + ReLU
  TORCH_ARG(int64_t, num_blocks) = 6;     ///< ResNet blocks (3x3 conv, ReLU, 3x3 conv, + skip)
  /// ReLU after the last block too. Its output is >= 0, so once every unit is dead the score is
  /// a constant 0 with no gradient: we saw training collapse so with the cross-entropy
  /// objective and hard negatives. false: the score is the mean of the last block's linear output.
  TORCH_ARG(bool, final_relu) = true;

 public:
  /// Output channels of each down-conv: base, 2 base, 4 base, ...
  std::vector<int64_t> down_widths() const;
};

/// x + conv(relu(conv(x))), then ReLU (unless relu_out is false). [B, C, h, w] -> [B, C, h, w].
class CnnResBlockImpl : public torch::nn::Cloneable<CnnResBlockImpl> {
 public:
  explicit CnnResBlockImpl(int64_t channels, bool relu_out = true);
  void reset() override;
  torch::Tensor forward(const torch::Tensor& x);

  int64_t channels;
  bool relu_out;
  torch::nn::Conv2d conv1{nullptr}, conv2{nullptr};
};
TORCH_MODULE(CnnResBlock);

class CnnEnergyImpl : public torch::nn::Cloneable<CnnEnergyImpl>, public PairNetwork {
 public:
  explicit CnnEnergyImpl(CnnEnergyOptions options = {});
  void reset() override;

  torch::Tensor forward(const torch::Tensor& x) override;  // [B, C, d, d] -> [B]
  /// The network after the first conv (conv1_out = first_conv()(x), before its ReLU) -> [B].
  torch::Tensor forward_from_first_conv(const torch::Tensor& conv1_out) override;
  torch::nn::Conv2d& first_conv() override { return down[0]; }

  CnnEnergyOptions options;
  std::vector<torch::nn::Conv2d> down;
  torch::nn::Sequential blocks{nullptr};
};
TORCH_MODULE(CnnEnergy);

}  // namespace ecml::model
