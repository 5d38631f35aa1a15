#pragma once
/// ModelSpec: everything besides the weights that a model file must carry so that `ecml localize`
/// needs nothing else: the architecture, the input (tile size, resolution, BEV channels) and the
/// normalisation and temperature fitted by training.
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "ecml/bev/bev_renderer.h"
#include "ecml/core/defaults.h"

namespace ecml::model {

/// Ceilings checked before a network is allocated (a hostile or broken model file must not make
/// ecml allocate gigabytes): the tile side (ecml::kMaxTilePx, core/defaults.h), any width
/// (channels, embedding) and any depth.
inline constexpr std::int64_t kMaxWidth = 4096;
inline constexpr std::int64_t kMaxDepth = 64;

/// The families of energy networks. An architecture name (ModelSpec::arch) belongs to one:
/// "ecml-ct" and the "cct-N" variants are CCTs; "classifier" is ECML-CNN's network trained as the
/// paper's match / no-match classifier. One name table (model_spec.cpp), converted where names
/// come in (model files, configs, flags).
enum class ModelKind { kCct, kCnn, kClassifier, kSiamese, kRsl };

/// The kind of an architecture name; throws ecml::Error naming `source` for a name of no kind.
/// (Whether a "cct-N" name is a CCT variant that exists is checked where the network is built.)
ModelKind KindOfArch(const std::string& arch, const std::string& source = "model spec");
/// The dense kinds score every position of a map at once (MapFeatures, ScoreAllPositions).
constexpr bool IsDense(ModelKind kind) { return kind == ModelKind::kSiamese || kind == ModelKind::kRsl; }

/// The network and its input: what a training config chooses (train::TrainConfig::Model is one),
/// and all that must agree for weights to fit (NetworkDifference).
struct NetworkSpec {
  std::string arch = "ecml-ct";  ///< "ecml-ct" (= cct-2/3x2), "cct-4", "cct-7", ..., "ecml-cnn", "classifier", "siamese", "rsl"
  nlohmann::json arch_options = nlohmann::json::object();  ///< overrides of the arch's options (a JSON object)
  int tile_px = kDefaultTilePx;  ///< d: BEV and satellite tiles are d x d
  /// The BEV's side when it is larger than the tile (the siamese only): the lidar template then
  /// sees (bev_px - tile_px) / 2 px of context beyond the tile on each side, scored against the
  /// map around the tile. 0: the BEV is the tile's size.
  int bev_px = 0;
  double mpp = kDefaultMpp;      ///< metres per pixel of both
  std::vector<std::string> bev_channels{"occupancy"};  ///< occupancy, max_height, intensity, density
  std::string height_reference = "sensor";             ///< "sensor" (paper: z > 0) or "ground"
  double min_height_m = 0.0;     ///< BEV keeps points strictly above this height
  /// With height_reference "sensor": the height above the ground of the sensor the model is meant
  /// for (its training sensor's; KITTI's by default, which every shipped model was trained at, and
  /// which model files written before this field was added mean). When > 0, BEVs keep the points
  /// higher than mount_height_m + min_height_m above the scan's fitted ground plane: what
  /// z > min_height_m keeps for that sensor on flat ground, from a sensor mounted at any height
  /// (a 2 m roof mount, a 0.95 m bumper mount). 0: the paper's z > min_height_m in the sensor
  /// frame. It changes which points a BEV holds, not the network (NetworkDifference).
  double mount_height_m = kDefaultMountHeightM;

  /// The architecture's kind (ecml::Error for an unknown name).
  ModelKind kind() const { return KindOfArch(arch); }
  int lidar_channels() const { return static_cast<int>(bev_channels.size()); }
  int input_channels() const { return lidar_channels() + 3; }
  /// The BEV's side: bev_px when set, else tile_px.
  int lidar_px() const { return bev_px > 0 ? bev_px : tile_px; }
};

/// A trained model's spec: its network and input, and what training fitted to them.
struct ModelSpec : NetworkSpec {
  /// Per input channel (lidar channels, then R, G, B): x' = (x - mean) / stdev. Empty = identity.
  std::vector<float> mean, stdev;
  double temperature = 1.0;      ///< Boltzmann temperature: beta = softmax(score / temperature)
  nlohmann::json info = nlohmann::json::object();  ///< provenance: data, command, metrics
};

nlohmann::json ToJson(const ModelSpec& spec);
/// Throws ecml::Error naming `source` for a missing or ill-typed field or an unknown value.
ModelSpec ModelSpecFromJson(const nlohmann::json& json, const std::string& source = "model spec");
/// Checks names, sizes and values; throws ecml::Error naming `source`.
void ValidateModelSpec(const ModelSpec& spec, const std::string& source = "model spec");

/// "" when `a` and `b` describe the same network and input (architecture and its options, tile,
/// resolution, BEV channels and heights), else the first difference, as "tile_px: 32 vs 40".
std::string NetworkDifference(const NetworkSpec& a, const NetworkSpec& b);

/// The BEV the model was trained on: size (lidar_px()), resolution, channels, height threshold.
bev::BevOptions BevOptionsFor(const ModelSpec& spec);

}  // namespace ecml::model
