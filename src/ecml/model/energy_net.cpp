#include "ecml/model/energy_net.h"

#include <ATen/autocast_mode.h>

#include <algorithm>
#include <cmath>
#include <type_traits>

#include "ecml/core/defaults.h"
#include "ecml/core/error.h"
#include "ecml/model/split_first_conv.h"

namespace ecml::model {

namespace F = torch::nn::functional;
using torch::indexing::Slice;

// ---------------------------------------------------------------------------------------------
// Architecture options from the spec.
namespace {

template <typename T>
T OptionValue(const nlohmann::json& j, const std::string& key, const std::string& arch) {
  T value{};
  try {
    value = j.get<T>();
  } catch (const nlohmann::json::exception&) {
    Fail("arch_options of '", arch, "': '", key, "' has the wrong type");
  }
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    // Widths and depths alike: refused before anything is allocated.
    const bool depth = key.find("layers") != std::string::npos || key == "levels" || key == "num_blocks" ||
                       key == "num_down" || key == "num_heads";
    const std::int64_t limit = depth ? kMaxDepth : kMaxWidth;
    if (value < 0 || static_cast<std::int64_t>(value) > limit)
      Fail("arch_options of '", arch, "': '", key, "' is ", value, ", outside 0..", limit);
  }
  return value;
}

}  // namespace

void CheckArchOptions(const ModelSpec& spec) {
  switch (spec.kind()) {
    case ModelKind::kCct: (void)CctOptionsForSpec(spec); return;
    case ModelKind::kCnn:
    case ModelKind::kClassifier: (void)CnnOptionsForSpec(spec); return;
    case ModelKind::kSiamese: (void)SiameseOptionsForSpec(spec); return;
    case ModelKind::kRsl: (void)RslOptionsForSpec(spec); return;
  }
}

CctOptions CctOptionsForSpec(const ModelSpec& spec) {
  CctOptions o = CctOptionsFor(spec.arch, spec.input_channels(), spec.tile_px);
  for (const auto& [key, value] : spec.arch_options.items()) {
    auto i64 = [&] { return OptionValue<int64_t>(value, key, spec.arch); };
    auto f64 = [&] { return OptionValue<double>(value, key, spec.arch); };
    if (key == "embed_dim") o.embed_dim(i64());
    else if (key == "conv_layers") o.conv_layers(i64());
    else if (key == "conv_channels") o.conv_channels(i64());
    else if (key == "kernel_size") o.kernel_size(i64());
    else if (key == "conv_stride") o.conv_stride(i64());
    else if (key == "conv_padding") o.conv_padding(i64());
    else if (key == "num_layers") o.num_layers(i64());
    else if (key == "num_heads") o.num_heads(i64());
    else if (key == "mlp_ratio") o.mlp_ratio(f64());
    else if (key == "attention_dropout") o.attention_dropout(f64());
    else if (key == "dropout") o.dropout(f64());
    else if (key == "stochastic_depth") o.stochastic_depth(f64());
    else if (key == "learnable_positional_embedding") o.learnable_positional_embedding(OptionValue<bool>(value, key, spec.arch));
    else Fail("arch_options of '", spec.arch, "': unknown option '", key, "'");
  }
  if (o.embed_dim() % o.num_heads() != 0)
    Fail("arch_options of '", spec.arch, "': embed_dim ", o.embed_dim(), " not divisible by num_heads ", o.num_heads());
  if (o.kernel_size() < 1 || o.conv_stride() < 1 || o.conv_padding() < 0 || o.conv_layers() < 1 ||
      o.num_layers() < 1 || o.sequence_length() < 1)
    Fail("arch_options of '", spec.arch, "': need kernel_size, conv_stride, conv_layers, num_layers >= 1 and a tokenizer that fits the tile");
  return o;
}

CnnEnergyOptions CnnOptionsForSpec(const ModelSpec& spec) {
  CnnEnergyOptions o;
  o.in_channels(spec.input_channels()).image_size(spec.tile_px);
  for (const auto& [key, value] : spec.arch_options.items()) {
    auto i64 = [&] { return OptionValue<int64_t>(value, key, spec.arch); };
    if (key == "base_channels") o.base_channels(i64());
    else if (key == "num_down") o.num_down(i64());
    else if (key == "num_blocks") o.num_blocks(i64());
    else if (key == "final_relu") o.final_relu(OptionValue<bool>(value, key, spec.arch));
    else Fail("arch_options of '", spec.arch, "': unknown option '", key, "'");
  }
  if (o.num_down() < 1 || o.base_channels() < 1 || o.num_blocks() < 0)
    Fail("arch_options of '", spec.arch, "': need num_down >= 1, base_channels >= 1, num_blocks >= 0");
  if ((spec.tile_px >> o.num_down()) < 1)
    Fail("arch_options of '", spec.arch, "': ", o.num_down(), " down-convs do not fit a ", spec.tile_px, "-px tile");
  return o;
}

SiameseOptions SiameseOptionsForSpec(const ModelSpec& spec) {
  SiameseOptions o;
  o.lidar_channels(spec.lidar_channels()).image_size(spec.tile_px);
  for (const auto& [key, value] : spec.arch_options.items()) {
    auto i64 = [&] { return OptionValue<int64_t>(value, key, spec.arch); };
    if (key == "hidden") o.hidden(i64());
    else if (key == "embed") o.embed(i64());
    else if (key == "layers") o.layers(i64());
    else if (key == "init_scale") o.init_scale(OptionValue<double>(value, key, spec.arch));
    else if (key == "geometry_head") o.geometry_head(i64());
    else Fail("arch_options of '", spec.arch, "': unknown option '", key, "'");
  }
  if (o.hidden() < 1 || o.embed() < 1 || o.layers() < 1 || o.layers() > 8 || !(o.init_scale() > 0) ||
      o.geometry_head() < 0 || o.geometry_head() > 1)
    Fail("arch_options of '", spec.arch,
         "': need hidden, embed >= 1, 1 <= layers <= 8, init_scale > 0, geometry_head 0 or 1");
  return o;
}

RslOptions RslOptionsForSpec(const ModelSpec& spec) {
  RslOptions o;
  o.lidar_channels(spec.lidar_channels()).image_size(spec.tile_px);
  for (const auto& [key, value] : spec.arch_options.items()) {
    if (key == "base_channels") o.base_channels(OptionValue<int64_t>(value, key, spec.arch));
    else if (key == "levels") o.levels(OptionValue<int64_t>(value, key, spec.arch));
    else if (key == "scale") o.scale(OptionValue<double>(value, key, spec.arch));
    else Fail("arch_options of '", spec.arch, "': unknown option '", key, "'");
  }
  if (o.base_channels() < 1 || o.levels() < 1 || o.levels() > 5 || !(o.scale() > 0))
    Fail("arch_options of '", spec.arch, "': need base_channels >= 1, 1 <= levels <= 5, scale > 0");
  return o;
}

// ---------------------------------------------------------------------------------------------
namespace {

/// Enables bf16 autocast for the scope on the device's backend; restores the previous state.
class Bf16Autocast {
 public:
  Bf16Autocast(bool on, torch::Device device) : on_(on), cuda_(device.is_cuda()) {
    if (!on_) return;
    if (cuda_) {
      was_enabled_ = at::autocast::is_enabled();
      was_dtype_ = at::autocast::get_autocast_gpu_dtype();
      at::autocast::set_enabled(true);
      at::autocast::set_autocast_gpu_dtype(torch::kBFloat16);
    } else {
      was_enabled_ = at::autocast::is_cpu_enabled();
      was_dtype_ = at::autocast::get_autocast_cpu_dtype();
      at::autocast::set_cpu_enabled(true);
      at::autocast::set_autocast_cpu_dtype(torch::kBFloat16);
    }
    at::autocast::increment_nesting();
  }
  ~Bf16Autocast() {
    if (!on_) return;
    if (at::autocast::decrement_nesting() == 0) at::autocast::clear_cache();
    if (cuda_) {
      at::autocast::set_enabled(was_enabled_);
      at::autocast::set_autocast_gpu_dtype(was_dtype_);
    } else {
      at::autocast::set_cpu_enabled(was_enabled_);
      at::autocast::set_autocast_cpu_dtype(was_dtype_);
    }
  }
  Bf16Autocast(const Bf16Autocast&) = delete;
  Bf16Autocast& operator=(const Bf16Autocast&) = delete;

 private:
  bool on_, cuda_, was_enabled_ = false;
  at::ScalarType was_dtype_ = torch::kBFloat16;
};

int DefaultChunk(const torch::Device& device) {
  return device.is_cpu() ? EnergyNet::kCpuChunk : EnergyNet::kGpuChunk;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

EnergyNet::EnergyNet(ModelSpec spec, torch::Device device) : spec_(std::move(spec)), device_(device) {
  ValidateModelSpec(spec_);
  switch (spec_.kind()) {
    case ModelKind::kCnn:
    case ModelKind::kClassifier:
      // The paper's classifier baseline is a ResNet over the lidar + satellite pair whose logit is
      // the score: ECML-CNN's network, trained with binary cross-entropy (optim.loss bce).
      cnn_ = CnnEnergy(CnnOptionsForSpec(spec_));
      module_ = cnn_.ptr();
      pair_ = cnn_.get();
      break;
    case ModelKind::kCct:
      cct_ = Cct(CctOptionsForSpec(spec_));
      module_ = cct_.ptr();
      pair_ = cct_.get();
      break;
    case ModelKind::kSiamese:
      siamese_ = Siamese(SiameseOptionsForSpec(spec_));
      module_ = siamese_.ptr();
      break;
    case ModelKind::kRsl:
      rsl_ = Rsl(RslOptionsForSpec(spec_));
      module_ = rsl_.ptr();
      break;
  }
  module_->to(device_);
  max_chunk_ = DefaultChunk(device_);
}

void EnergyNet::set_spec(const ModelSpec& spec, const std::string& source) {
  ValidateModelSpec(spec, source);
  const std::string difference = NetworkDifference(spec_, spec);
  if (!difference.empty()) Fail(source, ": describes another network than this one (", difference, ")");
  spec_ = spec;
}

void EnergyNet::set_max_chunk(int pairs) {
  if (pairs < 1) Fail("max chunk ", pairs, ": must be >= 1 pair");
  max_chunk_ = pairs;
}

void SetMountHeight(EnergyNet& net, double mount_height_m, const std::string& source) {
  ModelSpec spec = net.spec();
  spec.mount_height_m = mount_height_m;
  net.set_spec(spec, source);
}

std::shared_ptr<EnergyNet> CreateEnergyNet(const ModelSpec& spec, torch::Device device) {
  return std::make_shared<EnergyNet>(spec, device);
}

std::vector<torch::Tensor> EnergyNet::ShiftInvariantParameters(bool candidate_softmax) const {
  std::vector<torch::Tensor> out;
  if (cct_) {
    out.push_back(cct_->attention_pool->bias);
    if (candidate_softmax) {
      // The final norm's bias b reaches every candidate's score only as the same fc.w . b: the
      // pooling weights sum to one, and its pooling logits gain the same pool.w . b per token.
      out.push_back(cct_->norm->bias);
      out.push_back(cct_->fc->bias);
    }
  }
  return out;
}

int64_t EnergyNet::parameter_count() const {
  int64_t n = 0;
  for (const auto& p : module_->parameters()) n += p.numel();
  return n;
}

void EnergyNet::to(torch::Device device) {
  device_ = device;
  module_->to(device_);
  max_chunk_ = DefaultChunk(device_);
}

torch::Tensor EnergyNet::Forward(const torch::Tensor& input) {
  Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
  auto out = pair_ ? pair_->forward(input) : siamese_ ? siamese_->forward(input) : rsl_->forward(input);
  return out.to(torch::kFloat);
}

torch::Tensor EnergyNet::NormalizeChannels(const torch::Tensor& x, int64_t first_channel) const {
  auto xf = x.to(device_, torch::kFloat);
  if (spec_.mean.empty()) return xf;
  const int64_t c = x.size(1);
  auto opts = torch::TensorOptions().dtype(torch::kFloat).device(device_);
  auto mean = torch::tensor(spec_.mean, opts).narrow(0, first_channel, c).view({1, c, 1, 1});
  auto stdev = torch::tensor(spec_.stdev, opts).narrow(0, first_channel, c).view({1, c, 1, 1});
  return (xf - mean) / stdev;
}

torch::Tensor EnergyNet::NormalizeLidar(const torch::Tensor& lidar) const {
  TORCH_CHECK(lidar.dim() == 4 && lidar.size(1) == lidar_channels(), "NormalizeLidar: [B, ",
              lidar_channels(), ", h, w] expected, got ", lidar.sizes());
  return NormalizeChannels(lidar, 0);
}

torch::Tensor EnergyNet::NormalizeSat(const torch::Tensor& sat) const {
  TORCH_CHECK(sat.dim() == 4 && sat.size(1) == 3, "NormalizeSat: [B, 3, h, w] expected, got ", sat.sizes());
  return NormalizeChannels(sat, lidar_channels());
}

torch::Tensor EnergyNet::NormalizeMap(const torch::Tensor& map) const {
  if (!map_standardize_) return NormalizeSat(map);
  TORCH_CHECK(map.dim() == 4 && map.size(0) == 1 && map.size(1) == 3, "NormalizeMap: [1, 3, h, w] expected, got ",
              map.sizes());
  const auto x = map.to(device_, torch::kFloat);
  // The pixels with data: map loading leaves no-data black in every channel.
  const auto has_data = (x.sum(1, /*keepdim=*/true) > 0).to(torch::kFloat);  // [1, 1, H, W]
  const auto n = has_data.sum().clamp_min(1.0);
  const auto mean = (x * has_data).sum({0, 2, 3}, /*keepdim=*/true) / n;
  const auto var = ((x - mean).square() * has_data).sum({0, 2, 3}, /*keepdim=*/true) / n;
  return (x - mean) / var.sqrt().clamp_min(1e-3);
}

torch::Tensor EnergyNet::GeometryLogits(const torch::Tensor& map) {
  if (!has_geometry_head()) Fail("model '", spec_.arch, "': no geometry head (arch_options.geometry_head)");
  TORCH_CHECK(map.dim() == 3 && map.size(0) == 3, "GeometryLogits: map [3, H, W] expected, got ", map.sizes());
  return siamese_->GeometryLogits(NormalizeSat(map.unsqueeze(0)))[0][0];
}

torch::Tensor EnergyNet::MapFeatures(const torch::Tensor& map) {
  if (!dense()) return EnergyModel::MapFeatures(map);
  TORCH_CHECK(map.dim() == 3 && map.size(0) == 3, "MapFeatures: map [3, H, W] expected, got ", map.sizes());
  Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
  if (rsl_) return rsl_->Generate(NormalizeMap(map.unsqueeze(0)))[0];
  // Tiles of 256 px keep a 768-px map's features under 1 GB of peak memory (ecml bench).
  return siamese_->SatFeatures(NormalizeMap(map.unsqueeze(0)), kFeatureTilePx)[0];
}

torch::Tensor EnergyNet::ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& features) {
  if (!dense()) return EnergyModel::ScoreAllPositions(lidar, features);
  if (rsl_) return rsl_->ScoreAllPositions(NormalizeLidar(lidar), features);
  torch::Tensor templates;
  {
    Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
    templates = siamese_->LidarTemplates(NormalizeLidar(lidar));
  }
  return ScoreTemplates(templates, features);
}

void EnergyNet::set_template_turn_deg(double degrees) {
  if (!(degrees >= 0.0) || degrees > kMaxTemplateTurnDeg)
    Fail("template turn ", degrees, " deg: must be between 0 (off) and ", kMaxTemplateTurnDeg, " deg");
  template_turn_deg_ = degrees;
}

torch::Tensor EnergyNet::TurnableTemplate(const torch::Tensor& lidar) {
  if (!(template_turn_deg() > 0.0)) return EnergyModel::TurnableTemplate(lidar);
  TORCH_CHECK(lidar.dim() == 4 && lidar.size(0) == 1, "TurnableTemplate: lidar [1, Cl, D, D] expected, got ",
              lidar.sizes());
  Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
  return siamese_->LidarTemplates(NormalizeLidar(lidar)).to(torch::kFloat);
}

torch::Tensor EnergyNet::ScoreTurnedTemplate(const torch::Tensor& lidar_template, const std::vector<double>& turns_deg,
                                             const torch::Tensor& features) {
  if (!(template_turn_deg() > 0.0)) return EnergyModel::ScoreTurnedTemplate(lidar_template, turns_deg, features);
  for (double a : turns_deg)
    ECML_CHECK(std::abs(a) <= template_turn_deg_ + 1e-9, "template turn ", a, " deg beyond the set ",
               template_turn_deg_, " deg");
  return ScoreTemplates(siamese_->TurnTemplates(lidar_template, turns_deg), features);
}

torch::Tensor EnergyNet::ScoreTemplates(const torch::Tensor& templates, const torch::Tensor& features) {
  const int64_t pad = (lidar_px() - tile_px()) / 2;  // the template's context beyond the tile
  if (torch::GradMode::is_enabled() && (features.requires_grad() || templates.requires_grad()))
    return ScoreWithContext(SpectrumOf(features, pad), templates);  // training: through the features' own transform
  const auto version = static_cast<int64_t>(features._version());
  FeatureSpectrum spectrum;  // a copy (shares the tensor): the cache may change once unlocked
  {
    std::lock_guard<std::mutex> lock(spectra_mutex_);
  // Dropped: features that only this cache still holds (their map's energy is gone: nobody can
  // pass them again; keeping them across queries cost 30% of an ensemble's query time in freshly
  // mapped memory), and features changed in place since.
  spectra_.erase(std::remove_if(spectra_.begin(), spectra_.end(),
                                [&](const KeptSpectrum& k) {
                                  return k.features.use_count() == 1 ||
                                         (k.features.is_same(features) && k.version != version);
                                }),
                 spectra_.end());
  auto kept = std::find_if(spectra_.begin(), spectra_.end(), [&](const KeptSpectrum& k) {
    return k.features.is_same(features) && k.version == version;
  });
  if (kept == spectra_.end()) {
    if (spectra_.size() >= kSpectraKept) spectra_.erase(spectra_.begin());  // the least recently used
    spectra_.push_back({features, version, SpectrumOf(features, pad)});
  } else {
    std::rotate(kept, kept + 1, spectra_.end());  // now the most recently used
  }
    spectrum = spectra_.back().spectrum;
  }
  return ScoreWithContext(spectrum, templates);
}

void EnergyNet::ForgetMapFeatures(const torch::Tensor& features) {
  std::lock_guard<std::mutex> lock(spectra_mutex_);
  spectra_.erase(std::remove_if(spectra_.begin(), spectra_.end(),
                                [&](const KeptSpectrum& k) { return k.features.is_same(features); }),
                 spectra_.end());
}

torch::Tensor EnergyNet::ScoreWindowDense(const torch::Tensor& lidar, const torch::Tensor& window,
                                          const torch::Tensor& top_left) {
  auto scores = ScoreAllPositions(lidar.unsqueeze(0), MapFeatures(window))[0];  // [H - d + 1, W - d + 1]
  auto tl = top_left.to(device_, torch::kInt64);
  TORCH_CHECK(tl.dim() == 2 && tl.size(1) == 2, "ScoreWindow: top_left [N, 2] expected, got ", tl.sizes());
  if (tl.size(0) == 0) return torch::empty({0}, scores.options());
  const int64_t max_x = tl.select(1, 0).max().item<int64_t>(), max_y = tl.select(1, 1).max().item<int64_t>();
  TORCH_CHECK(tl.min().item<int64_t>() >= 0 && max_x < scores.size(1) && max_y < scores.size(0),
              "ScoreWindow: a tile leaves the ", window.size(2), " x ", window.size(1), " window");
  return scores.reshape({-1}).index_select(0, tl.select(1, 1) * scores.size(1) + tl.select(1, 0));
}

torch::Tensor EnergyNet::Normalize(const torch::Tensor& lidar, const torch::Tensor& sat) const {
  TORCH_CHECK(lidar.dim() == 4 && sat.dim() == 4 && lidar.size(0) == sat.size(0) &&
                  lidar.size(1) == lidar_channels() && sat.size(1) == 3,
              "Score: lidar [B, ", lidar_channels(), ", d, d] and sat [B, 3, d, d] expected, got ",
              lidar.sizes(), " and ", sat.sizes());
  return NormalizeChannels(torch::cat({lidar.to(device_, torch::kFloat), sat.to(device_, torch::kFloat)}, 1), 0);
}

torch::Tensor EnergyNet::Score(const torch::Tensor& lidar, const torch::Tensor& sat) {
  // A siamese with context takes BEVs larger than the tiles: the towers run on each alone.
  const bool separate = siamese_ && lidar_px() != tile_px();
  auto score = [&](const torch::Tensor& l, const torch::Tensor& s) {
    if (!separate) return Forward(Normalize(l, s));
    TORCH_CHECK(l.dim() == 4 && s.dim() == 4 && l.size(0) == s.size(0) && l.size(1) == lidar_channels() &&
                    l.size(2) == lidar_px() && l.size(3) == lidar_px() && s.size(1) == 3 &&
                    s.size(2) == tile_px() && s.size(3) == tile_px(),
                "Score: lidar [B, ", lidar_channels(), ", ", lidar_px(), ", ", lidar_px(), "] and sat [B, 3, ",
                tile_px(), ", ", tile_px(), "] expected, got ", l.sizes(), " and ", s.sizes());
    Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
    return siamese_->ScorePairs(NormalizeLidar(l), NormalizeSat(s)).to(torch::kFloat);
  };
  const int64_t n = lidar.dim() == 4 ? lidar.size(0) : 0;
  // Small batches, and mismatched shapes (for Normalize's error), go through in one forward.
  if (n <= max_chunk_ || sat.dim() != 4 || sat.size(0) != n) return score(lidar, sat);
  std::vector<torch::Tensor> parts;
  for (int64_t b = 0; b < n; b += max_chunk_) {
    const int64_t e = std::min<int64_t>(n, b + max_chunk_);
    parts.push_back(score(lidar.slice(0, b, e), sat.slice(0, b, e)));
  }
  return torch::cat(parts);
}

torch::Tensor EnergyNet::ScoreTiles(const torch::Tensor& lidar, const torch::Tensor& tiles) {
  TORCH_CHECK(lidar.dim() == 3 && tiles.dim() == 4, "ScoreTiles: lidar [Cl, d, d] and tiles [M, 3, d, d] expected, got ",
              lidar.sizes(), " and ", tiles.sizes());
  if (!siamese_) return Score(lidar.unsqueeze(0).expand({tiles.size(0), -1, -1, -1}), tiles);
  Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
  auto templates = siamese_->LidarTemplates(NormalizeLidar(lidar.unsqueeze(0)));  // [1, C, D, D]
  return CentreScores(templates, siamese_->SatFeatures(NormalizeSat(tiles)));
}

torch::Tensor EnergyNet::ScoreWindowJoint(const torch::Tensor& lidar, const torch::Tensor& window,
                                          const torch::Tensor& top_left, int batch) {
  return EnergyModel::ScoreWindow(lidar, window, top_left, batch);
}

bool EnergyNet::UsesSplitFirstConv() const {
  if (dense()) return false;
  switch (first_conv_mode_) {
    case FirstConvMode::kSplit: return true;
    case FirstConvMode::kJoint: return false;
    case FirstConvMode::kAuto: break;
  }
  return cct_ && precision_ == Precision::kFloat32 && torch::GradMode::is_enabled();
}

torch::Tensor EnergyNet::ScoreWindow(const torch::Tensor& lidar, const torch::Tensor& window,
                                     const torch::Tensor& top_left, int batch) {
  TORCH_CHECK(lidar.dim() == 3 && lidar.size(0) == lidar_channels() && window.dim() == 3 &&
                  window.size(0) == 3,
              "ScoreWindow: lidar [", lidar_channels(), ", d, d] and window [3, H, W] expected, got ",
              lidar.sizes(), " and ", window.sizes());
  TORCH_CHECK(batch > 0, "ScoreWindow: batch must be > 0");
  if (dense()) return ScoreWindowDense(lidar, window, top_left);
  if (!UsesSplitFirstConv()) return ScoreWindowJoint(lidar, window, top_left, batch);
  Bf16Autocast autocast(precision_ == Precision::kBFloat16, device_);
  return ScoreWindowSplit(lidar, window, top_left, std::min(batch, max_chunk_)).to(torch::kFloat);
}

torch::Tensor EnergyNet::ScoreWindowSplit(const torch::Tensor& lidar, const torch::Tensor& window,
                                          const torch::Tensor& top_left, int batch) {
  ECML_CHECK(pair_, "the split first conv needs a CCT or ECML-CNN, not ", spec_.arch);
  const int64_t d = tile_px(), cl = lidar_channels();
  auto lidar_n = Normalize(lidar.unsqueeze(0), torch::zeros({1, 3, d, d}, lidar.options()))
                     .narrow(1, 0, cl);                       // [1, Cl, d, d]
  auto window_n = Normalize(torch::zeros({1, cl, window.size(1), window.size(2)}, window.options()),
                            window.unsqueeze(0))
                      .narrow(1, cl, 3)[0];                   // [3, H, W]
  return SplitFirstConvScores(*pair_, lidar_n, window_n, top_left, batch);
}

}  // namespace ecml::model
