#include "ecml/model/siamese.h"

#include <algorithm>
#include <cmath>

#include "ecml/core/pose.h"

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

/// `x` [B, C, H, W] scaled to unit length along C at every pixel, as F::normalize(x, dim 1) (a
/// length below 1e-12 counts as 1e-12), much cheaper on the CPU: LibTorch 1.13's norm reduces
/// across the strided channel axis slowly (BM_TurnTemplates: 1.06 -> 0.39 ms a turned template).
torch::Tensor UnitAlongChannels(const torch::Tensor& x) {
  return x * x.square().sum(1, /*keepdim=*/true).clamp_min(1e-24).rsqrt();
}

}  // namespace

SiameseImpl::SiameseImpl(SiameseOptions options_) : options(options_) { reset(); }

void SiameseImpl::reset() {
  lidar_tower = register_module("lidar_tower", Tower(options.lidar_channels(), options));
  sat_tower = register_module("sat_tower", Tower(3, options));
  log_scale = register_parameter("log_scale", torch::full({1}, std::log(options.init_scale())));
  if (options.geometry_head() > 0)
    geometry = register_module("geometry", torch::nn::Conv2d(torch::nn::Conv2dOptions(options.embed(), 1, 1)));
}

torch::Tensor SiameseImpl::GeometryLogits(const torch::Tensor& sat) {
  TORCH_CHECK(!geometry.is_empty(), "Siamese: GeometryLogits needs geometry_head 1");
  return geometry->forward(sat_tower->forward(sat)).to(torch::kFloat);
}

torch::Tensor SiameseImpl::SatFeatures(const torch::Tensor& sat, int64_t tile_px) {
  const int64_t h = sat.size(2), w = sat.size(3);
  if (tile_px <= 0 || (h <= tile_px && w <= tile_px))
    return UnitAlongChannels(sat_tower->forward(sat).to(torch::kFloat));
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
  return UnitAlongChannels(out);
}

torch::Tensor SiameseImpl::LidarTemplates(const torch::Tensor& lidar) {
  const double area = static_cast<double>(lidar.size(2) * lidar.size(3));
  auto unit = UnitAlongChannels(lidar_tower->forward(lidar).to(torch::kFloat));
  return unit * (log_scale.exp() / area);
}

torch::Tensor SiameseImpl::TurnTemplates(const torch::Tensor& templates, const std::vector<double>& turns_deg) {
  TORCH_CHECK(templates.dim() == 4 && templates.size(0) == 1, "TurnTemplates: templates [1, C, D, D] expected, got ",
              templates.sizes());
  const double area = static_cast<double>(templates.size(2) * templates.size(3));
  auto turned = UnitAlongChannels(TurnImages(templates.to(torch::kFloat), turns_deg)) *
                (log_scale.exp() / area);
  for (std::size_t t = 0; t < turns_deg.size(); ++t)  // a turn of 0 is no turn at all: the template itself
    if (turns_deg[t] == 0.0) turned[static_cast<int64_t>(t)] = templates[0].to(torch::kFloat);
  return turned;
}

torch::Tensor SiameseImpl::forward(const torch::Tensor& x) {
  const int64_t cl = options.lidar_channels();
  TORCH_CHECK(x.dim() == 4 && x.size(1) == cl + 3, "Siamese: [B, ", cl + 3, ", d, d] expected, got ", x.sizes());
  return ScorePairs(x.narrow(1, 0, cl), x.narrow(1, cl, 3));
}

torch::Tensor SiameseImpl::ScorePairs(const torch::Tensor& lidar, const torch::Tensor& sat) {
  TORCH_CHECK(lidar.dim() == 4 && sat.dim() == 4 && lidar.size(0) == sat.size(0) &&
                  lidar.size(1) == options.lidar_channels() && sat.size(1) == 3,
              "Siamese: lidar [B, ", options.lidar_channels(), ", D, D] and sat [B, 3, d, d] expected, got ",
              lidar.sizes(), " and ", sat.sizes());
  return CentreScores(LidarTemplates(lidar), SatFeatures(sat));  // a tile-sized map has one position
}

torch::Tensor TurnImages(const torch::Tensor& images, const std::vector<double>& turns_deg) {
  TORCH_CHECK(images.dim() == 4 && images.size(0) == 1 && images.size(2) == images.size(3),
              "TurnImages: square images [1, C, D, D] expected, got ", images.sizes());
  TORCH_CHECK(!turns_deg.empty(), "TurnImages: no turn given");
  const auto n = static_cast<int64_t>(turns_deg.size());
  // grid_sample's normalised coordinates (align_corners false) are x_n = u / (D/2), y_n = -v / (D/2)
  // for east u and north v from the centre. The drawing at h + a puts the point drawn at (u, v)
  // at R(a) (u, v), so each output pixel reads the source at R(-a) (u, v):
  // x_s = cos a x_n - sin a y_n, y_s = sin a x_n + cos a y_n.
  auto theta = torch::zeros({n, 2, 3}, torch::kFloat);
  auto acc = theta.accessor<float, 3>();
  for (int64_t t = 0; t < n; ++t) {
    const double a = DegToRad(turns_deg[static_cast<std::size_t>(t)]);
    acc[t][0][0] = static_cast<float>(std::cos(a));
    acc[t][0][1] = static_cast<float>(-std::sin(a));
    acc[t][1][0] = static_cast<float>(std::sin(a));
    acc[t][1][1] = static_cast<float>(std::cos(a));
  }
  const auto source = images.expand({n, -1, -1, -1});
  const auto grid = F::affine_grid(theta.to(images.device(), images.scalar_type()), source.sizes(), false);
  return F::grid_sample(source, grid,
                        F::GridSampleFuncOptions().mode(torch::kBilinear).padding_mode(torch::kBorder).align_corners(false));
}

torch::Tensor CentreScores(const torch::Tensor& templates, const torch::Tensor& tile_features) {
  TORCH_CHECK(templates.dim() == 4 && tile_features.dim() == 4 && templates.size(1) == tile_features.size(1) &&
                  (templates.size(0) == 1 || templates.size(0) == tile_features.size(0)),
              "CentreScores: templates [T, C, D, D] and features [M, C, d, d] expected, got ", templates.sizes(),
              " and ", tile_features.sizes());
  const int64_t big = templates.size(2), d = tile_features.size(2);
  TORCH_CHECK(templates.size(3) == big && tile_features.size(3) == d && big >= d && (big - d) % 2 == 0,
              "CentreScores: square templates no smaller than the tiles, by an even number of pixels, expected; got ",
              templates.sizes(), " and ", tile_features.sizes());
  if (big == d) return (templates * tile_features).sum({1, 2, 3});
  const int64_t p = (big - d) / 2;
  auto centre = templates.narrow(2, p, d).narrow(3, p, d);
  const double rescale = static_cast<double>(big * big) / static_cast<double>(d * d);
  return (centre * tile_features).sum({1, 2, 3}) * rescale;
}

int64_t FastFftSize(int64_t n) {
  for (int64_t m = std::max<int64_t>(n, 1);; ++m) {
    int64_t r = m;
    for (int64_t p : {2, 3, 5})
      while (r % p == 0) r /= p;
    if (r == 1) return m;
  }
}

FeatureSpectrum SpectrumOf(const torch::Tensor& features, int64_t pad) {
  TORCH_CHECK(features.dim() == 3, "SpectrumOf: features [C, H, W] expected, got ", features.sizes());
  TORCH_CHECK(pad >= 0, "SpectrumOf: pad ", pad, " < 0");
  FeatureSpectrum s;
  s.channels = features.size(0);
  s.pad = pad;
  s.h = features.size(1) + 2 * pad;
  s.w = features.size(2) + 2 * pad;
  // Circular correlation on a grid of at least H x W: no valid output wraps around.
  s.fh = FastFftSize(s.h);
  s.fw = FastFftSize(s.w);
  auto f = features.to(torch::kFloat);
  if (pad > 0) f = F::pad(f.unsqueeze(0), F::PadFuncOptions({pad, pad, pad, pad}))[0];
  s.spectrum = torch::fft::rfft2(f, std::vector<int64_t>{s.fh, s.fw}, std::vector<int64_t>{-2, -1});  // [C, fh, fw/2+1]
  return s;
}

torch::Tensor ScoreWithContext(const FeatureSpectrum& features, const torch::Tensor& templates) {
  auto scores = CorrelateValid(features, templates);
  const int64_t p = features.pad;
  if (p == 0) return scores;
  const int64_t big = templates.size(2);
  TORCH_CHECK(templates.size(3) == big && big > 2 * p, "ScoreWithContext: square templates larger than 2 x ", p,
              " px expected, got ", templates.sizes());
  // Template pixels on the map along one axis, for the tile whose first pixel is t (the
  // template's is t - p): min(D, n + p - t) - max(0, p - t), n the map's side.
  auto on_map = [&](int64_t n_padded, int64_t count) {
    const int64_t n = n_padded - 2 * p;
    auto t = torch::arange(count, torch::TensorOptions().dtype(torch::kFloat).device(scores.device()));
    return (n + p - t).clamp_max(static_cast<double>(big)) - (p - t).clamp_min(0.0);
  };
  auto rows = on_map(features.h, scores.size(1)), cols = on_map(features.w, scores.size(2));
  auto rescale = static_cast<double>(big * big) / (rows.unsqueeze(1) * cols.unsqueeze(0));  // [H', W']
  return scores * rescale.unsqueeze(0);
}

torch::Tensor CorrelateValid(const torch::Tensor& features, const torch::Tensor& templates) {
  TORCH_CHECK(features.dim() == 3 && templates.dim() == 4 && templates.size(1) == features.size(0),
              "CorrelateValid: features [C, H, W] and templates [T, C, h, w] expected, got ",
              features.sizes(), " and ", templates.sizes());
  return CorrelateValid(SpectrumOf(features), templates);
}

/// Bytes of template spectra CorrelateValid holds at once (at least one channel of one template).
constexpr int64_t kSpectraInFlightBytes = int64_t{32} << 20;

torch::Tensor CorrelateValid(const FeatureSpectrum& features, const torch::Tensor& templates) {
  TORCH_CHECK(templates.dim() == 4 && templates.size(1) == features.channels,
              "CorrelateValid: templates [T, ", features.channels, ", h, w] expected, got ", templates.sizes());
  const int64_t c = features.channels, h = features.h, w = features.w, fh = features.fh, fw = features.fw;
  const int64_t th = templates.size(2), tw = templates.size(3);
  TORCH_CHECK(th <= h && tw <= w, "CorrelateValid: template ", th, " x ", tw, " larger than the map ", h, " x ", w);
  const torch::Tensor& spectrum = features.spectrum;
  // Template spectra in flight: T' templates x C' channels of fh x (fw/2+1) complex floats, near
  // kSpectraInFlightBytes whatever the map's size: the products are summed over the channels
  // chunk by chunk (on a 768-px map one template's spectra alone are 38 MB per 16 channels).
  const int64_t per_plane = fh * (fw / 2 + 1) * 8;
  const int64_t planes = std::max<int64_t>(1, kSpectraInFlightBytes / per_plane);
  const int64_t group = std::clamp<int64_t>(planes / c, 1, templates.size(0));
  const int64_t chunks = (c + std::max<int64_t>(1, planes / group) - 1) / std::max<int64_t>(1, planes / group);
  const int64_t chunk = (c + chunks - 1) / chunks;  // channels per chunk, the chunks balanced
  const bool in_place = !torch::GradMode::is_enabled();
  std::vector<torch::Tensor> out;
  for (int64_t t0 = 0; t0 < templates.size(0); t0 += group) {
    auto k = templates.narrow(0, t0, std::min(group, templates.size(0) - t0)).to(torch::kFloat);
    torch::Tensor product;  // [T', fh, fw/2+1]: sum over channels of spectrum x conj(template spectrum)
    for (int64_t c0 = 0; c0 < c; c0 += chunk) {
      const int64_t n = std::min(chunk, c - c0);
      // rfft2 zero-padded to fh x fw, its row transforms over the template's th rows alone (the
      // padding rows transform to zeros): the same spectrum for th / fh of the row work.
      auto k_spectrum = torch::fft::fft(torch::fft::rfft(k.narrow(1, c0, n), fw, -1), fh, -2);  // [T', n, fh, F]
      // The sum over channels of conj(spectrum) x template spectrum. Without gradients, channel by
      // channel into one [T', fh, F] sum: on the CPU that is faster than one small
      // complex matrix product per frequency bin (bmm), which LibTorch 1.13 runs slowly for the
      // 1-4 templates a heading group has (BM_DenseParts/part:2).
      auto s_conj = spectrum.narrow(0, c0, n).conj();  // [n, fh, F]
      if (in_place) {
        for (int64_t j = 0; j < n; ++j) {
          auto part = k_spectrum.select(1, j) * s_conj[j];  // [T', fh, F]
          if (product.defined())
            product.add_(part);
          else
            product = part;
        }
      } else {
        auto part = (k_spectrum * s_conj.unsqueeze(0)).sum(1);
        product = product.defined() ? product + part : part;
      }
    }
    product = product.conj();  // spectrum x conj(template spectrum): the correlation's spectrum
    // irfft2 to [T', fh, fw], its row transforms over the h - th + 1 valid rows alone.
    auto rows = torch::fft::ifft(product, fh, -2).narrow(-2, 0, h - th + 1);
    auto corr = torch::fft::irfft(rows, fw, -1);  // [T', h - th + 1, fw]
    out.push_back(corr.index({Slice(), Slice(), Slice(0, w - tw + 1)}));
  }
  return out.size() == 1 ? out[0] : torch::cat(out);
}

}  // namespace ecml::model
