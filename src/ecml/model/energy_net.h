#pragma once
/// EnergyNet: the trained energy model behind EnergyModel — a ModelSpec plus its torch module
/// (ECML-CT/CCT, ECML-CNN or the dense two-tower Siamese), with the input normalisation inside
/// Score and its fast paths: the split first conv in ScoreWindow, optional bf16 autocast, and for
/// the Siamese every position of a map at once (dense()).
#include <torch/torch.h>

#include <memory>
#include <mutex>
#include <vector>

#include "ecml/model/cct.h"
#include "ecml/model/cnn_energy.h"
#include "ecml/model/energy_model.h"
#include "ecml/model/model_spec.h"
#include "ecml/model/pair_network.h"
#include "ecml/model/rsl.h"
#include "ecml/model/siamese.h"

namespace ecml::model {

/// Numeric precision of Score/ScoreWindow. kBFloat16 runs under autocast (weights stay fp32,
/// convs and matmuls run in bf16; oneDNN uses AVX512-BF16/AMX where the CPU has them).
enum class Precision { kFloat32, kBFloat16 };

/// How ScoreWindow runs the first conv. Measured on the 2-core CPU (bench/model_bench.cpp): the
/// split conv speeds up ECML-CT fp32 training 1.6x (its weight gradient is computed once per
/// window) but not inference, bf16 or ECML-CNN (strided 32-channel first conv: already cheap);
/// kAuto picks accordingly.
enum class FirstConvMode {
  kAuto,   ///< split for a CCT in fp32 with gradients enabled, joint otherwise
  kSplit,  ///< always split: conv_L(L) once + conv_S(window) once, summed per tile
  kJoint,  ///< always crop each tile and Score it
};

class EnergyNet : public EnergyModel {
 public:
  /// Builds the module named by spec.arch ("ecml-ct", "cct-4", "cct-7", ..., "ecml-cnn", "classifier", "siamese", "rsl") with
  /// spec.arch_options applied; throws ecml::Error for an unknown arch or option.
  EnergyNet(ModelSpec spec, torch::Device device);

  /// lidar [B, Cl, d, d], sat [B, 3, d, d] in [0, 1] -> [B] scores (differentiable).
  torch::Tensor Score(const torch::Tensor& lidar, const torch::Tensor& sat) override;
  /// Split first conv: conv(L ⊕ S) = conv_L(L) + conv_S(S); conv_S runs once over the window,
  /// the 1-px tile borders are recomputed with the tile's own zero padding. Differentiable.
  /// Falls back to the joint path as set_first_conv_mode() says.
  torch::Tensor ScoreWindow(const torch::Tensor& lidar, const torch::Tensor& window,
                            const torch::Tensor& top_left, int batch = 256) override;
  /// One BEV [Cl, d, d] against tiles [M, 3, d, d] -> [M] (differentiable). The Siamese
  /// computes the BEV's template once; other nets score the pairs in chunks.
  torch::Tensor ScoreTiles(const torch::Tensor& lidar, const torch::Tensor& tiles);
  /// The plain path of EnergyModel (crop each tile, Score in chunks), for tests and benchmarks.
  torch::Tensor ScoreWindowJoint(const torch::Tensor& lidar, const torch::Tensor& window,
                                 const torch::Tensor& top_left, int batch = 256);

  /// Normalised network input: [B, Cl + 3, d, d] = ((L ⊕ S) - mean) / stdev.
  torch::Tensor Normalize(const torch::Tensor& lidar, const torch::Tensor& sat) const;
  /// The lidar channels alone [B, Cl, h, w], or the RGB channels alone [B, 3, h, w], normalised.
  torch::Tensor NormalizeLidar(const torch::Tensor& lidar) const;
  torch::Tensor NormalizeSat(const torch::Tensor& sat) const;

  /// The Siamese and RSL are dense: MapFeatures once per map, ScoreAllPositions per heading.
  bool dense() const override { return siamese_ || rsl_; }
  /// RSL's map features are a generated lidar BEV [Cl, H, W] in (0, 1) (optim.loss generator-l1).
  bool generative() const { return static_cast<bool>(rsl_); }
  /// map [3, H, W] -> features [C, H, W] (dense models only; differentiable).
  torch::Tensor MapFeatures(const torch::Tensor& map) override;
  /// A Siamese with arch_options.geometry_head predicts above-ground occupancy from the map.
  bool has_geometry_head() const { return siamese_ && siamese_->options.geometry_head() > 0; }
  /// map [3, H, W] -> [H, W] occupancy logits (has_geometry_head() only; differentiable).
  torch::Tensor GeometryLogits(const torch::Tensor& map);
  /// lidar [T, Cl, d, d], features [C, H, W] -> [T, H - d + 1, W - d + 1] (dense models only).
  /// Without gradients the Siamese keeps the spectra of the last kSpectraKept features it
  /// correlated (and holds those features, so that the same tensor at the same version is the
  /// same map) while their caller still holds them too: the many headings of one map, and of the
  /// turned and mirrored views that an ensemble interleaves heading by heading, transform each
  /// map once. Not for concurrent calls.
  torch::Tensor ScoreAllPositions(const torch::Tensor& lidar, const torch::Tensor& features) override;
  /// Drops the spectrum kept for `features` (and the hold on them): a finished query's map.
  void ForgetMapFeatures(const torch::Tensor& features) override;
  /// The Siamese's towers are convolutions: its features see SiameseImpl::ReceptiveRadius() px.
  /// RSL's U-Net is not shift-equivariant (-1).
  int map_feature_radius() const override { return siamese_ ? static_cast<int>(siamese_->ReceptiveRadius()) : -1; }
  /// The Siamese turns one heading's template (SiameseImpl::TurnTemplates) when
  /// set_template_turn_deg gave a positive angle; other nets report 0.
  double template_turn_deg() const override { return siamese_ ? template_turn_deg_ : 0.0; }
  torch::Tensor TurnableTemplate(const torch::Tensor& lidar) override;
  torch::Tensor ScoreTurnedTemplate(const torch::Tensor& lidar_template, const std::vector<double>& turns_deg,
                                    const torch::Tensor& features) override;
  /// The largest template turn searches may use (0: none, the exact scores; at most
  /// kMaxTemplateTurnDeg, core/defaults.h); throws ecml::Error otherwise. Only the Siamese turns templates.
  void set_template_turn_deg(double degrees);
  /// The module's forward on an already normalised input [B, Cl + 3, d, d] -> [B].
  torch::Tensor Forward(const torch::Tensor& input);

  int tile_px() const override { return spec_.tile_px; }
  int lidar_px() const override { return spec_.lidar_px(); }
  int lidar_channels() const override { return spec_.lidar_channels(); }
  torch::Device device() const override { return device_; }

  torch::nn::Module& module() { return *module_; }
  std::vector<torch::Tensor> parameters() const { return module_->parameters(); }
  int64_t parameter_count() const;
  /// Parameters whose exact gradient is zero because a softmax is blind to a constant added to
  /// all its inputs: the CCT's sequence-pooling bias (a softmax over tokens), and with
  /// `candidate_softmax` (losses over a softmax of the candidates' scores) its score bias and
  /// final norm's bias (both add the same constant to every candidate's score). What
  /// backward leaves in their gradients is rounding noise of cancelling sums, which Adam (dividing
  /// by its own running magnitude) turns into a random walk of the size of the learning rate;
  /// training zeroes them, so that the result does not depend on the order of the sums (threads,
  /// ranks).
  std::vector<torch::Tensor> ShiftInvariantParameters(bool candidate_softmax) const;
  void train(bool on = true) { module_->train(on); }
  bool is_training() const { return module_->is_training(); }
  void to(torch::Device device);

  void set_first_conv_mode(FirstConvMode mode) { first_conv_mode_ = mode; }
  /// Whether the next ScoreWindow call takes the split path (mode, precision, grad mode).
  bool UsesSplitFirstConv() const;

  /// Most pairs one module forward takes; larger Score/ScoreWindow calls run in chunks of it
  /// (same result). Measured with `ecml_bench_model --benchmark_filter=BM_Chunk` on the 2-core
  /// CPU: ECML-CT bf16 scores 2.3x more pairs/s (inference) and 1.8x (training) in chunks of 32
  /// than of 128, whose activations (128 x 64 x 64 x 64 floats = 134 MB) fall out of the caches.
  /// Default: kCpuChunk on a CPU, kGpuChunk on an accelerator.
  void set_max_chunk(int pairs);
  int max_chunk() const { return max_chunk_; }
  static constexpr int kCpuChunk = 32;
  /// Dense models compute a map's features in tiles of this side (SiameseImpl::SatFeatures).
  static constexpr int64_t kFeatureTilePx = 256;
  static constexpr int kGpuChunk = 1024;

  void set_precision(Precision precision) { precision_ = precision; }
  Precision precision() const { return precision_; }

  /// Dense models: standardize each map's colours to the training distribution before its
  /// features are computed, i.e. normalise its RGB by the map's own per-channel mean and
  /// standard deviation (over the pixels with data) instead of the training set's (the input
  /// normalisation re-estimated on the user's map). A remedy for imagery unlike the training
  /// imagery; it makes the features blind to a per-channel gain and offset of the map. No effect
  /// on models that score tiles (CCT, CNN, classifier).
  void set_map_standardize(bool on) { map_standardize_ = on; }
  bool map_standardize() const { return map_standardize_; }

  const ModelSpec& spec() const { return spec_; }
  /// Replaces the spec (normalisation, temperature, info) after ValidateModelSpec; throws
  /// ecml::Error naming `source` when it describes another network or input (NetworkDifference:
  /// those need a new net). Takes effect at the next Score.
  void set_spec(const ModelSpec& spec, const std::string& source);

  Cct cct() const { return cct_; }        ///< null unless a CCT
  CnnEnergy cnn() const { return cnn_; }  ///< null unless ECML-CNN
  Siamese siamese() const { return siamese_; }  ///< null unless the Siamese
  Rsl rsl() const { return rsl_; }              ///< null unless RSL

 private:
  torch::Tensor NormalizeChannels(const torch::Tensor& x, int64_t first_channel) const;
  /// A whole map [1, 3, H, W], normalised for a dense model's satellite tower (map_standardize).
  torch::Tensor NormalizeMap(const torch::Tensor& map) const;
  torch::Tensor ScoreWindowDense(const torch::Tensor& lidar, const torch::Tensor& window,
                                 const torch::Tensor& top_left);
  torch::Tensor ScoreWindowSplit(const torch::Tensor& lidar, const torch::Tensor& window,
                                 const torch::Tensor& top_left, int batch);

  /// Templates [T, C, D, D] against a map's features (the spectrum cached as ScoreAllPositions says).
  torch::Tensor ScoreTemplates(const torch::Tensor& templates, const torch::Tensor& features);

  ModelSpec spec_;
  torch::Device device_;
  Precision precision_ = Precision::kFloat32;
  double template_turn_deg_ = 0.0;
  bool map_standardize_ = false;
  FirstConvMode first_conv_mode_ = FirstConvMode::kAuto;
  int max_chunk_ = kCpuChunk;
  Cct cct_{nullptr};
  CnnEnergy cnn_{nullptr};
  PairNetwork* pair_ = nullptr;  ///< cct_ or cnn_: the pair networks, reached through one interface
  Siamese siamese_{nullptr};
  Rsl rsl_{nullptr};
  std::shared_ptr<torch::nn::Module> module_;
  struct KeptSpectrum {
    torch::Tensor features;  ///< held: its TensorImpl cannot be reused while it is kept
    int64_t version = 0;     ///< its version counter when transformed (in-place changes bump it)
    FeatureSpectrum spectrum;
  };
  std::vector<KeptSpectrum> spectra_;  ///< most recently used last
  /// Guards spectra_: the views of an ensemble may score through one net from several threads
  /// (localize/ensemble.h); everything else a dense query touches here is read-only.
  std::mutex spectra_mutex_;
 public:
  /// Spectra kept: the eight views (four turns, mirrored) of one map.
  static constexpr std::size_t kSpectraKept = 8;
  /// How many are kept now (for tests).
  std::size_t kept_spectra() {
    std::lock_guard<std::mutex> lock(spectra_mutex_);
    return spectra_.size();
  }
 private:
};

std::shared_ptr<EnergyNet> CreateEnergyNet(const ModelSpec& spec, torch::Device device);

/// `net`'s BEVs for a sensor mounted at any height (ModelSpec::mount_height_m; 0: the sensor
/// frame). Throws ecml::Error naming `source` for a value out of range.
void SetMountHeight(EnergyNet& net, double mount_height_m, const std::string& source);

/// Checks spec.arch_options against the typed options of spec's kind (CctOptions, CnnEnergyOptions,
/// SiameseOptions, RslOptions): unknown names, wrong types, values out of range; throws
/// ecml::Error naming the option. Builds no network.
void CheckArchOptions(const ModelSpec& spec);
/// The options of spec.arch with spec.arch_options applied (ecml::Error for unknown keys).
CctOptions CctOptionsForSpec(const ModelSpec& spec);
CnnEnergyOptions CnnOptionsForSpec(const ModelSpec& spec);
SiameseOptions SiameseOptionsForSpec(const ModelSpec& spec);
RslOptions RslOptionsForSpec(const ModelSpec& spec);

}  // namespace ecml::model
