#include "ecml/train/augment.h"

#include <algorithm>
#include <cmath>

namespace ecml::train {

torch::Tensor JointTransform::Apply(const torch::Tensor& image) const {
  const int64_t h = image.dim() - 2, w = image.dim() - 1;
  torch::Tensor out = flip ? image.flip({w}) : image;
  if (rot90 % 4 != 0) out = torch::rot90(out, rot90 % 4, {h, w});
  return out.contiguous();
}

JointTransform JointTransform::Random(const TrainConfig::Augment& options, std::mt19937_64& rng) {
  JointTransform t;
  // Draw both always, so the random stream does not depend on which augmentations are on.
  const int k = std::uniform_int_distribution<int>(0, 3)(rng);
  const bool f = std::uniform_int_distribution<int>(0, 1)(rng) == 1;
  if (options.rotate90) t.rot90 = k;
  if (options.flip) t.flip = f;
  return t;
}

torch::Tensor ColourJitter::Apply(const torch::Tensor& rgb, double pivot) const {
  const int64_t c = rgb.dim() - 3;
  torch::Tensor grey = rgb.mean(c, /*keepdim=*/true);
  torch::Tensor out = grey + (rgb - grey) * saturation;
  out = (out - pivot) * contrast + pivot + brightness;
  return out.clamp(0.0, 1.0);
}

ColourJitter ColourJitter::Random(const TrainConfig::Augment& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  ColourJitter j;
  const double b = u(rng), c = u(rng), s = u(rng);
  j.brightness = options.brightness * b;
  j.contrast = 1.0 + options.contrast * c;
  j.saturation = 1.0 + options.saturation * s;
  return j;
}

torch::Tensor MapDegradation::Apply(const torch::Tensor& rgb) const {
  if (rgb.numel() == 0) return rgb;
  const auto sizes = rgb.sizes().vec();
  const int64_t h = sizes[sizes.size() - 2], w = sizes.back();
  torch::Tensor out = rgb.reshape({-1, 3, h, w}).to(torch::kFloat);
  if (gamma != 1) out = out.clamp_min(0).pow(gamma);
  out = out * torch::tensor({gain[0], gain[1], gain[2]}, torch::kFloat).view({1, 3, 1, 1});
  if (blur_sigma_px > 0.05) {
    const int radius = std::max(1, static_cast<int>(std::ceil(2.5 * blur_sigma_px)));
    auto x = torch::arange(-radius, radius + 1, torch::kFloat);
    auto k = torch::exp(-0.5 * (x / blur_sigma_px).pow(2));
    k = k / k.sum();
    namespace F = torch::nn::functional;
    const int r = std::min({radius, static_cast<int>(h) - 1, static_cast<int>(w) - 1});
    if (r >= 1) {
      k = k.narrow(0, radius - r, 2 * r + 1);
      k = k / k.sum();
      out = F::pad(out, F::PadFuncOptions({r, r, 0, 0}).mode(torch::kReflect));
      out = F::conv2d(out, k.view({1, 1, 1, -1}).repeat({3, 1, 1, 1}), F::Conv2dFuncOptions().groups(3));
      out = F::pad(out, F::PadFuncOptions({0, 0, r, r}).mode(torch::kReflect));
      out = F::conv2d(out, k.view({1, 1, -1, 1}).repeat({3, 1, 1, 1}), F::Conv2dFuncOptions().groups(3));
    }
  }
  if (noise_sigma > 0) {
    auto gen = at::detail::createCPUGenerator(noise_seed);
    out = out + torch::randn(out.sizes(), gen, torch::TensorOptions().dtype(torch::kFloat)) * noise_sigma;
  }
  return out.clamp(0.0, 1.0).reshape(sizes).to(rgb.scalar_type());
}

MapDegradation MapDegradation::Random(const TrainConfig::Augment& options, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), unit(0.0, 1.0);
  // Draw all always, so the random stream does not depend on which are on.
  const double g = u(rng), c0 = u(rng), c1 = u(rng), c2 = u(rng), b = unit(rng), n = unit(rng);
  const std::uint64_t seed = rng();
  MapDegradation d;
  d.gamma = std::exp(g * std::log1p(options.gamma));
  d.gain[0] = 1 + options.channel_gain * c0;
  d.gain[1] = 1 + options.channel_gain * c1;
  d.gain[2] = 1 + options.channel_gain * c2;
  d.blur_sigma_px = options.blur_px * b;
  d.noise_sigma = options.noise * n;
  d.noise_seed = seed;
  return d;
}

}  // namespace ecml::train
