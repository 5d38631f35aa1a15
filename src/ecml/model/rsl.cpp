#include "ecml/model/rsl.h"

#include <algorithm>
#include <cmath>

#include "ecml/model/siamese.h"

namespace ecml::model {

namespace F = torch::nn::functional;
using torch::indexing::Slice;

namespace {

/// A window whose RMS deviation from its mean is below this is flat: its norm is floored there,
/// so it scores about 0 instead of amplifying the FFT's rounding (about 1e-4 on a 64-px window).
constexpr double kFlatWindow = 0.01;

/// Two 3x3 convs with ReLU, "same" padding.
torch::nn::Sequential DoubleConv(int64_t in, int64_t out) {
  return torch::nn::Sequential(torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3).padding(1)), torch::nn::ReLU(),
                               torch::nn::Conv2d(torch::nn::Conv2dOptions(out, out, 3).padding(1)), torch::nn::ReLU());
}

/// Sum of x [C, H, W] over every h x w window and all channels -> [H - h + 1, W - w + 1].
torch::Tensor BoxSum(const torch::Tensor& x, int64_t h, int64_t w) {
  auto mean = F::avg_pool2d(x.unsqueeze(0), F::AvgPool2dFuncOptions({h, w}).stride(1))[0];  // [C, H', W']
  return mean.sum(0) * static_cast<double>(h * w);
}

}  // namespace

RslImpl::RslImpl(RslOptions options_) : options(options_) { reset(); }

void RslImpl::reset() {
  down = register_module("down", torch::nn::ModuleList());
  up = register_module("up", torch::nn::ModuleList());
  int64_t in = 3;
  for (int64_t l = 0; l < options.levels(); ++l) {
    const int64_t c = options.base_channels() << l;
    down->push_back(DoubleConv(in, c));
    in = c;
  }
  const int64_t deepest = options.base_channels() << options.levels();
  bottleneck = register_module("bottleneck", DoubleConv(in, deepest));
  in = deepest;
  for (int64_t l = options.levels() - 1; l >= 0; --l) {
    const int64_t c = options.base_channels() << l;
    up->push_back(DoubleConv(in + c, c));  // upsampled deeper level, concatenated with the skip
    in = c;
  }
  head = register_module("head", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, options.lidar_channels(), 1)));
}

torch::Tensor RslImpl::Generate(const torch::Tensor& sat) {
  TORCH_CHECK(sat.dim() == 4 && sat.size(1) == 3, "Rsl::Generate: [B, 3, H, W] expected, got ", sat.sizes());
  const int64_t h = sat.size(2), w = sat.size(3), unit = int64_t{1} << options.levels();
  // Zero-pad (the mean colour, after normalisation) to a multiple of the deepest stride.
  const int64_t ph = (h + unit - 1) / unit * unit, pw = (w + unit - 1) / unit * unit;
  auto x = (ph == h && pw == w) ? sat : F::pad(sat, F::PadFuncOptions({0, pw - w, 0, ph - h}));
  std::vector<torch::Tensor> skips;
  for (const auto& level : *down) {
    x = level->as<torch::nn::Sequential>()->forward(x);
    skips.push_back(x);
    x = F::max_pool2d(x, F::MaxPool2dFuncOptions(2));
  }
  x = bottleneck->forward(x);
  for (const auto& level : *up) {
    const torch::Tensor& skip = skips.back();
    x = F::interpolate(x, F::InterpolateFuncOptions()
                              .size(std::vector<int64_t>{skip.size(2), skip.size(3)})
                              .mode(torch::kNearest));
    x = level->as<torch::nn::Sequential>()->forward(torch::cat({x, skip}, 1));
    skips.pop_back();
  }
  auto out = torch::sigmoid(head->forward(x).to(torch::kFloat));
  return out.index({Slice(), Slice(), Slice(0, h), Slice(0, w)});
}

torch::Tensor RslImpl::forward(const torch::Tensor& x) {
  const int64_t cl = options.lidar_channels();
  TORCH_CHECK(x.dim() == 4 && x.size(1) == cl + 3, "Rsl: [B, ", cl + 3, ", d, d] expected, got ", x.sizes());
  auto lidar = x.narrow(1, 0, cl).to(torch::kFloat).flatten(1);
  auto generated = Generate(x.narrow(1, cl, 3)).flatten(1);
  auto l = lidar - lidar.mean(1, true), g = generated - generated.mean(1, true);
  const double floor = kFlatWindow * std::sqrt(static_cast<double>(generated.size(1)));
  auto ncc = (l * g).sum(1) / (l.norm(2, 1).clamp_min(1e-6) * g.norm(2, 1).clamp_min(floor));
  return ncc * options.scale();
}

torch::Tensor RslImpl::ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& generated) {
  return NccAllPositions(generated, lidar.to(torch::kFloat)) * options.scale();
}

torch::Tensor NccAllPositions(const torch::Tensor& image, const torch::Tensor& templates) {
  TORCH_CHECK(image.dim() == 3 && templates.dim() == 4 && templates.size(1) == image.size(0),
              "NccAllPositions: image [C, H, W] and templates [T, C, h, w] expected, got ", image.sizes(), " and ",
              templates.sizes());
  const int64_t h = templates.size(2), w = templates.size(3);
  const double n = static_cast<double>(templates.size(1) * h * w);
  auto img = image.to(torch::kFloat);
  auto k = templates.to(torch::kFloat);
  k = k - k.mean({1, 2, 3}, true);                            // zero-mean templates: sum(K') = 0
  auto k_norm = k.flatten(1).norm(2, 1).view({-1, 1, 1});      // [T, 1, 1]
  auto numerator = CorrelateValid(img, k);                     // sum(I K') = sum((I - mean I) K')
  auto s1 = BoxSum(img, h, w), s2 = BoxSum(img * img, h, w);   // [H', W']
  auto window_norm = (s2 - s1 * s1 / n).clamp_min(0).sqrt();   // ||I - mean I|| per window
  const double floor = kFlatWindow * std::sqrt(n);
  return numerator / (k_norm.clamp_min(1e-6) * window_norm.clamp_min(floor).unsqueeze(0));
}

}  // namespace ecml::model
