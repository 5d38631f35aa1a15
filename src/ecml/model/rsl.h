#pragma once
/// RSL-Net adapted as in the paper's comparison (ECML Sec. IV-B): a U-Net generator turns the
/// satellite image into a synthetic lidar BEV, trained with L1 against the BEVs of aligned pairs
/// (optim.loss generator-l1); a pose is scored by the normalised cross-correlation of the online
/// BEV, rotated to the candidate heading, with the generated BEV under the candidate tile.
///
/// The generator is fully convolutional, so a whole map is generated once (Generate) and every
/// position of it is scored at once (NccAllPositions: one FFT correlation per heading and two box
/// sums): RSL is a dense model, searched by the same code as the Siamese.
#include <torch/torch.h>

namespace ecml::model {

struct RslOptions {
  TORCH_ARG(int64_t, lidar_channels) = 1;  ///< Cl: BEV channels generated
  TORCH_ARG(int64_t, image_size) = 64;     ///< d: tile side, pixels
  TORCH_ARG(int64_t, base_channels) = 16;  ///< width of the U-Net's first level (doubles per level)
  TORCH_ARG(int64_t, levels) = 3;          ///< 2x down-samplings of the U-Net
  TORCH_ARG(double, scale) = 10.0;         ///< score = scale * NCC (the posterior temperature is fitted on top)
};

class RslImpl : public torch::nn::Cloneable<RslImpl> {
 public:
  explicit RslImpl(RslOptions options = {});
  void reset() override;

  /// Normalised RGB [B, 3, H, W] (any H, W) -> generated BEV [B, Cl, H, W] in (0, 1).
  torch::Tensor Generate(const torch::Tensor& sat);
  /// Normalised input [B, Cl + 3, d, d] (lidar, then RGB) -> scale * NCC(generated, lidar) [B].
  torch::Tensor forward(const torch::Tensor& x);
  /// lidar [T, Cl, d, d], generated [Cl, H, W] -> scale * NCC at every position [T, H - d + 1, W - d + 1].
  torch::Tensor ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& generated);

  RslOptions options;
  torch::nn::ModuleList down{nullptr}, up{nullptr};
  torch::nn::Sequential bottleneck{nullptr};
  torch::nn::Conv2d head{nullptr};
};
TORCH_MODULE(Rsl);

/// Normalised cross-correlation of each template [T, C, h, w] with every window of `image`
/// [C, H, W] -> [T, H - h + 1, W - w + 1] in [-1, 1], over channels and pixels together; a flat
/// window (RMS deviation below 0.01) or an empty template scores about 0. fp32, differentiable.
torch::Tensor NccAllPositions(const torch::Tensor& image, const torch::Tensor& templates);

}  // namespace ecml::model
