#include "ecml/train/augment.h"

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

}  // namespace ecml::train
