#include "ecml/model/siamese.h"

#include <algorithm>
#include <cmath>

namespace ecml::model {

namespace F = torch::nn::functional;
using torch::indexing::Slice;

namespace {

/// 3x3 convs with dilations 1, 2, 4, ... (each + ReLU), then a 1x1 conv to `embed` channels.
/// "Same" zero padding, so the output has the input's size.
torch::nn::Sequential Tower(int64_t in, const SiameseOptions& o) {
  torch::nn::Sequential tower;
  int64_t channels = in;
  for (int64_t l = 0; l < o.layers(); ++l) {
    const int64_t dilation = int64_t{1} << l;
    tower->push_back(torch::nn::Conv2d(
        torch::nn::Conv2dOptions(channels, o.hidden(), 3).padding(dilation).dilation(dilation)));
    tower->push_back(torch::nn::ReLU());
    channels = o.hidden();
  }
  tower->push_back(torch::nn::Conv2d(torch::nn::Conv2dOptions(channels, o.embed(), 1)));
  return tower;
}

}  // namespace

SiameseImpl::SiameseImpl(SiameseOptions options_) : options(options_) { reset(); }

void SiameseImpl::reset() {
  lidar_tower = register_module("lidar_tower", Tower(options.lidar_channels(), options));
  sat_tower = register_module("sat_tower", Tower(3, options));
  log_scale = register_parameter("log_scale", torch::full({1}, std::log(options.init_scale())));
}

torch::Tensor SiameseImpl::SatFeatures(const torch::Tensor& sat, int64_t tile_px) {
  const int64_t h = sat.size(2), w = sat.size(3);
  if (tile_px <= 0 || (h <= tile_px && w <= tile_px))
    return F::normalize(sat_tower->forward(sat).to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  // Each output tile [y0, y1) x [x0, x1) from its input grown by the receptive radius (clipped
  // at the map's edge, where the whole-map pass pads with zeros just the same).
  const int64_t r = ReceptiveRadius();
  torch::Tensor out;
  for (int64_t y0 = 0; y0 < h; y0 += tile_px) {
    for (int64_t x0 = 0; x0 < w; x0 += tile_px) {
      const int64_t y1 = std::min(h, y0 + tile_px), x1 = std::min(w, x0 + tile_px);
      const int64_t iy0 = std::max<int64_t>(0, y0 - r), ix0 = std::max<int64_t>(0, x0 - r);
      const int64_t iy1 = std::min(h, y1 + r), ix1 = std::min(w, x1 + r);
      auto part = sat_tower->forward(sat.index({Slice(), Slice(), Slice(iy0, iy1), Slice(ix0, ix1)})).to(torch::kFloat);
      if (!out.defined()) out = torch::empty({sat.size(0), part.size(1), h, w}, part.options());
      out.index_put_({Slice(), Slice(), Slice(y0, y1), Slice(x0, x1)},
                     part.index({Slice(), Slice(), Slice(y0 - iy0, y1 - iy0), Slice(x0 - ix0, x1 - ix0)}));
    }
  }
  return F::normalize(out, F::NormalizeFuncOptions().dim(1));
}

torch::Tensor SiameseImpl::LidarTemplates(const torch::Tensor& lidar) {
  const double area = static_cast<double>(lidar.size(2) * lidar.size(3));
  auto unit = F::normalize(lidar_tower->forward(lidar).to(torch::kFloat), F::NormalizeFuncOptions().dim(1));
  return unit * (log_scale.exp() / area);
}

torch::Tensor SiameseImpl::forward(const torch::Tensor& x) {
  const int64_t cl = options.lidar_channels();
  TORCH_CHECK(x.dim() == 4 && x.size(1) == cl + 3, "Siamese: [B, ", cl + 3, ", d, d] expected, got ", x.sizes());
  auto templates = LidarTemplates(x.narrow(1, 0, cl));
  auto features = SatFeatures(x.narrow(1, cl, 3));
  return (templates * features).sum({1, 2, 3});  // a tile-sized map has one position
}

int64_t FastFftSize(int64_t n) {
  for (int64_t m = std::max<int64_t>(n, 1);; ++m) {
    int64_t r = m;
    for (int64_t p : {2, 3, 5})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

FeatureSpectrum SpectrumOf(const torch::Tensor& features) {
  TORCH_CHECK(features.dim() == 3, "SpectrumOf: features [C, H, W] expected, got ", features.sizes());
  FeatureSpectrum s;
  s.channels = features.size(0);
  s.h = features.size(1);
  s.w = features.size(2);
  // Circular correlation on a grid of at least H x W: no valid output wraps around.
  s.fh = FastFftSize(s.h);
  s.fw = FastFftSize(s.w);
  s.spectrum = torch::fft::rfft2(features.to(torch::kFloat), std::vector<int64_t>{s.fh, s.fw},
                                 std::vector<int64_t>{-2, -1});  // [C, fh, fw/2+1]
  return s;
}

torch::Tensor CorrelateValid(const torch::Tensor& features, const torch::Tensor& templates) {
  TORCH_CHECK(features.dim() == 3 && templates.dim() == 4 && templates.size(1) == features.size(0),
              "CorrelateValid: features [C, H, W] and templates [T, C, h, w] expected, got ",
              features.sizes(), " and ", templates.sizes());
  return CorrelateValid(SpectrumOf(features), templates);
}

torch::Tensor CorrelateValid(const FeatureSpectrum& features, const torch::Tensor& templates) {
  TORCH_CHECK(templates.dim() == 4 && templates.size(1) == features.channels,
              "CorrelateValid: templates [T, ", features.channels, ", h, w] expected, got ", templates.sizes());
  const int64_t c = features.channels, h = features.h, w = features.w, fh = features.fh, fw = features.fw;
  const int64_t th = templates.size(2), tw = templates.size(3);
  TORCH_CHECK(th <= h && tw <= w, "CorrelateValid: template ", th, " x ", tw, " larger than the map ", h, " x ", w);
  const std::vector<int64_t> size{fh, fw}, dims{-2, -1};
  const torch::Tensor& spectrum = features.spectrum;
  // Spectra of a group: T' x C x fh x (fw/2+1) complex floats; keep each group near 128 MB.
  const int64_t per_template = c * fh * (fw / 2 + 1) * 8;
  const int64_t group = std::max<int64_t>(1, (int64_t{128} << 20) / std::max<int64_t>(1, per_template));
  std::vector<torch::Tensor> out;
  for (int64_t t0 = 0; t0 < templates.size(0); t0 += group) {
    auto k = templates.narrow(0, t0, std::min(group, templates.size(0) - t0)).to(torch::kFloat);
    auto k_spectrum = torch::fft::rfft2(k, size, dims);  // zero-padded to fh x fw
    auto product = (spectrum.unsqueeze(0) * k_spectrum.conj()).sum(1);
    auto corr = torch::fft::irfft2(product, size, dims);  // [T', fh, fw]
    out.push_back(corr.index({Slice(), Slice(0, h - th + 1), Slice(0, w - tw + 1)}));
  }
  return out.size() == 1 ? out[0] : torch::cat(out);
}

}  // namespace ecml::model
