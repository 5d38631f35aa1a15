#pragma once
/// The dense two-tower energy (the paper's Siamese baseline, done densely as OrienterNet does
/// for cameras): a fully convolutional satellite tower turns a whole map into per-pixel
/// features F [C, H, W]; a lidar tower turns the BEV into a template K [C, d, d]; the score of
/// the tile whose top-left pixel is (x, y) is the correlation
///   s(x, y) = exp(log_scale) / d^2 * sum_{c, i, j} F[c, y + i, x + j] K[c, i, j],
/// with F and K unit vectors along C at every pixel (a scaled mean cosine similarity). Every
/// position of a map is scored at once by one FFT correlation per heading. With a BEV larger than
/// the tile (ModelSpec::bev_px, D = d + 2p) the template is D x D, centred on the tile, and meets
/// the map around it too (ScoreWithContext).
#include <torch/torch.h>

#include <vector>

namespace ecml::model {

struct SiameseOptions {
  TORCH_ARG(int64_t, lidar_channels) = 1;  ///< Cl: BEV channels
  TORCH_ARG(int64_t, image_size) = 64;     ///< d: template side, pixels
  TORCH_ARG(int64_t, hidden) = 32;         ///< width of each tower's 3x3 convs
  TORCH_ARG(int64_t, embed) = 16;          ///< C: feature channels correlated
  /// 3x3 convs per tower, dilations 1, 2, 4, ...: receptive field 1 + 2 (2^layers - 1) px.
  TORCH_ARG(int64_t, layers) = 4;
  TORCH_ARG(double, init_scale) = 10.0;    ///< initial exp(log_scale)
  /// 1: a 1x1 conv on the satellite tower's features predicts each map pixel's above-ground
  /// occupancy (a training-only auxiliary task, GeometryLogits); 0: none. Scores never use it.
  TORCH_ARG(int64_t, geometry_head) = 0;
};

class SiameseImpl : public torch::nn::Cloneable<SiameseImpl> {
 public:
  explicit SiameseImpl(SiameseOptions options = {});
  void reset() override;

  /// Normalised input [B, Cl + 3, d, d] (lidar, then RGB) -> pair scores [B].
  torch::Tensor forward(const torch::Tensor& x);
  /// Normalised BEVs [B, Cl, D, D] and tiles [B, 3, d, d], D >= d -> pair scores [B]: the
  /// templates' centre d x d against the tiles' features (CentreScores).
  torch::Tensor ScorePairs(const torch::Tensor& lidar, const torch::Tensor& sat);
  /// Normalised RGB [B, 3, H, W] -> unit features [B, C, H, W]. Maps larger than `tile_px`
  /// (0: never) are computed in tiles of that side with a margin of ReceptiveRadius(), which
  /// gives the same features (the towers are convolutions) in bounded memory (an im2col of one
  /// 32-channel 3x3 conv over a whole 768-px map is 680 MB).
  torch::Tensor SatFeatures(const torch::Tensor& sat, int64_t tile_px = 0);
  /// Normalised RGB [B, 3, H, W] -> [B, 1, H, W] logits of above-ground occupancy, from the
  /// satellite tower's features before they are made unit length. Needs geometry_head.
  torch::Tensor GeometryLogits(const torch::Tensor& sat);
  /// Pixels on each side that one output pixel of a tower sees: sum of the dilations.
  int64_t ReceptiveRadius() const { return (int64_t{1} << options.layers()) - 1; }
  /// Normalised BEVs [T, Cl, d, d] -> templates [T, C, d, d], unit vectors times scale / d^2.
  torch::Tensor LidarTemplates(const torch::Tensor& lidar);
  /// Templates [1, C, D, D] of a BEV drawn at heading h -> templates [T, C, D, D] for the BEVs at
  /// h + turns_deg[t], made by turning the template (TurnImages) instead of the BEV through the
  /// tower, then back to unit vectors times scale / D^2. A turn of 0 returns the template as is.
  /// An approximation (the tower is not rotation-equivariant); one tower pass serves many headings.
  torch::Tensor TurnTemplates(const torch::Tensor& templates, const std::vector<double>& turns_deg);

  SiameseOptions options;
  torch::nn::Sequential lidar_tower{nullptr}, sat_tower{nullptr};
  torch::nn::Conv2d geometry{nullptr};  ///< the occupancy head (geometry_head), else null
  torch::Tensor log_scale;
};
TORCH_MODULE(Siamese);

/// Images [1, C, D, D] -> [T, C, D, D], image t turned by turns_deg[t] about its centre the way
/// bev::BevRenderer's drawing turns with the heading: Render(h + a) is Render(h) turned by a
/// (counter-clockwise on the north-up image), up to resampling. Bilinear; pixels whose source
/// falls off the image take the nearest border pixel's value.
torch::Tensor TurnImages(const torch::Tensor& images, const std::vector<double>& turns_deg);

/// Templates [T, C, D, D] (from LidarTemplates) against the features of tiles [M, C, d, d],
/// D >= d, D - d even, T = M or T = 1 -> [M]: the template's centre d x d with each tile, scaled
/// by D^2 / d^2 so that it is the mean over the pixels that have features (as ScoreWithContext).
torch::Tensor CentreScores(const torch::Tensor& templates, const torch::Tensor& tile_features);

/// Valid cross-correlation by FFT: features [C, H, W], templates [T, C, h, w] ->
/// [T, H - h + 1, W - w + 1], out[t, y, x] = sum_{c,i,j} features[c, y+i, x+j] templates[t, c, i, j].
/// fp32, differentiable; templates are processed in groups that bound the spectra's memory.
torch::Tensor CorrelateValid(const torch::Tensor& features, const torch::Tensor& templates);

/// The features of a map in the frequency domain, on a fast FFT grid of at least H x W: what
/// CorrelateValid computes once per call, kept for the many headings of one map.
/// With `pad` > 0 the features are zero-padded by `pad` px on each side first (h, w are the
/// padded sizes): templates larger than the tile by 2 pad then give the tile's positions.
struct FeatureSpectrum {
  torch::Tensor spectrum;  ///< [C, fh, fw / 2 + 1] complex
  int64_t channels = 0, h = 0, w = 0, fh = 0, fw = 0, pad = 0;
};
FeatureSpectrum SpectrumOf(const torch::Tensor& features, int64_t pad = 0);
/// CorrelateValid(features, templates) with the features' spectrum computed beforehand.
torch::Tensor CorrelateValid(const FeatureSpectrum& features, const torch::Tensor& templates);

/// Dense scores of templates [T, C, D, D] centred on tiles of side d = D - 2 pad, over features
/// of an H x W map (spectrum padded by `pad`) -> [T, H - d + 1, W - d + 1]. Template pixels that
/// fall off the map meet zero features; each score is rescaled by D^2 / (pixels on the map), so
/// that it stays the mean over the pixels that have features, wherever the tile lies (without
/// context, pad 0, it is CorrelateValid itself).
torch::Tensor ScoreWithContext(const FeatureSpectrum& features, const torch::Tensor& templates);

/// The smallest n' >= n whose only prime factors are 2, 3 and 5 (fast FFT sizes).
int64_t FastFftSize(int64_t n);

}  // namespace ecml::model
