#pragma once
/// Image similarity of a predicted tile to the true one, as the authors report them.
#include <torch/torch.h>

namespace ecml::train {

/// Peak signal-to-noise ratio in dB of images in [0, 1] ([C, H, W]); 100 dB when identical.
double Psnr(const torch::Tensor& a, const torch::Tensor& b);
/// Structural similarity (Wang et al. 2004: 11x11 Gaussian window, sigma 1.5, K1 0.01,
/// K2 0.03, L = 1), mean over channels and valid pixels ([C, H, W]).
double Ssim(const torch::Tensor& a, const torch::Tensor& b);

}  // namespace ecml::train
