#pragma once
/// TrainConfig: every hyper-parameter of `ecml train`, with defaults and units, grouped by stage.
/// A YAML file may set any subset (same names, same groups); CLI flags override it; the
/// effective config is written beside every checkpoint and inside it.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/core/defaults.h"
#include "ecml/core/enum_names.h"
#include "ecml/model/model_spec.h"
#include "ecml/search/search_kind.h"

namespace ecml::train {

/// How the learning rate moves over a run: constant, or a cosine from optim.lr to optim.lr_min.
enum class LrSchedule { kConstant, kCosine };

/// The training objective (train/expected_tile_loss.h): the paper's expected-tile L1, SmoothL1
/// (the authors' code), the cross-entropy of the true candidate, the classifier baseline's binary
/// cross-entropy, or RSL's generator L1 (no candidate scored).
enum class Loss { kL1, kSmoothL1, kCe, kBce, kGeneratorL1 };

/// The search of validation and of `--evaluate-only`: the paper's two stages, every pose, or the
/// cascade (a dense proposal model's poses refined by the evaluated model; evaluation only): the
/// searches `ecml localize` offers, by the same names.
using ValidationSearch = search::SearchKind;

/// One source of frames: a KITTI raw drive and the georeferenced map it drives on, or a route in
/// the ECML authors' layout (io/ecml_route.h) and the map it carries.
struct DriveSource {
  std::string drive;  ///< KITTI raw drive folder (velodyne_points/, oxts/) or ECML route folder
  std::string map;    ///< satellite map (any raster GDAL opens; georeferenced for a KITTI drive)
};

struct TrainConfig {
  /// Data: which frames, how they are rendered.
  struct Data {
    std::vector<DriveSource> sources;
    int frame_stride = 1;            ///< use every n-th frame of each drive
    double val_fraction = 0.1;       ///< share of each drive's frames held out (contiguous block at the end)
    int max_val_frames = 20;         ///< at most this many validation frames in total
    double heading_noise_deg = 0.0;  ///< uniform ±noise added to the OXTS yaw when rendering training BEVs
  } data;

  /// Model: the network and its input (model::NetworkSpec, the model file's own terms: they go
  /// into the model spec as they are; bev_px equal to tile_px means 0), and how training fits
  /// the input's normalisation. In the YAML file arch_options is a mapping, or a JSON object
  /// written as a string.
  struct Model : model::NetworkSpec {
    int norm_frames = 64;            ///< training frames used for the normalisation statistics
  } model;

  /// Candidates: the N_S tiles scored per frame (paper Sec. III-B).
  struct Candidates {
    int dense_radius_px = 16;        ///< dense 1-px grid of (2r+1)^2 tiles around the truth
    int random = 330;                ///< plus this many random tiles elsewhere on the map
    int random_min_distance_px = 32; ///< random tiles are at least this far (Chebyshev) from the truth
    int on_route = 0;                ///< plus this many distant tiles centred on other training frames
    /// Plus this many distant tiles drawn from the frame's hard negatives: the places of its map
    /// that the current model scores highest (train/hard_negatives.h; dense models only), mined
    /// again every mine_every steps, mine_pool peaks per frame, mine_separation_px apart.
    int mined = 0;
    int mine_every = 500;
    int mine_pool = 16;
    int mine_separation_px = 8;
    /// The dense window may reach past the map's border: its tiles that leave the map are masked
    /// out of the loss, and frames need only their own tile on the map (a wide window keeps the
    /// frames near borders instead of dropping them).
    bool mask_off_map = false;
  } candidates;

  /// Augmentation of the lidar-satellite pair (all seeded).
  struct Augment {
    bool rotate90 = true;            ///< joint rotation of BEV and window by k * 90 deg
    bool flip = true;                ///< joint horizontal flip of BEV and window
    double brightness = 0.1;         ///< colour jitter on tiles: ±brightness added
    double contrast = 0.1;           ///< ±contrast relative scale about the tile mean
    double saturation = 0.1;         ///< ±saturation relative scale about the grey value
    // Map randomization: the imagery of another season, camera or processing chain.
    double gamma = 0;                ///< image^g with log g uniform in ±log(1 + gamma)
    double channel_gain = 0;         ///< per-channel gain 1 ± channel_gain (colour cast)
    double blur_px = 0;              ///< Gaussian blur, sigma uniform in 0..blur_px pixels
    double noise = 0;                ///< additive Gaussian noise, sigma uniform in 0..noise
  } augment;

  /// Optimisation.
  struct Optim {
    double lr = 5e-4;                ///< Adam learning rate
    double weight_decay = 0.0;       ///< Adam weight decay
    Loss loss = Loss::kL1;           ///< l1 (paper) | smoothl1 (authors' code) | ce | bce (the classifier baseline) | generator-l1 (rsl)
    int batch_frames = 2;            ///< frames per optimiser step
    int score_chunk = 32;            ///< candidates per forward/backward chunk (memory bound)
    /// An example with at most this many candidates is scored and back-propagated in one graph
    /// (one forward per candidate); more take two passes (scores without a graph, then each chunk
    /// recomputed with its graph: memory bounded by score_chunk, a second forward). 0 = always two.
    int graph_pairs = 256;
    bool bf16 = false;               ///< bf16 autocast (oneDNN) for the candidate passes
    LrSchedule lr_schedule = LrSchedule::kConstant;  ///< constant | cosine (lr to lr_min over the run's total steps)
    double lr_min = 0.0;             ///< cosine: the learning rate at the last step
    /// Exponential moving average of the weights (0 = off; e.g. 0.999, about the last 1,000
    /// steps): validation, best.ecml and model.ecml use the average, model-raw.ecml the last
    /// weights. Its warm-up decay min(ema_decay, (1 + n) / (10 + n)) after n updates lets it
    /// start anywhere.
    double ema_decay = 0.0;
    /// Weight of the geometry loss: the map tower's occupancy head (model.arch_options
    /// geometry_head: 1) against the above-ground occupancy beside each map (occupancy.tif, what
    /// `ecml simulate` writes), binary cross-entropy over the candidate window. 0 = off.
    double geometry_weight = 0.0;
  } optim;

  /// Schedule: how long, how often.
  struct Schedule {
    int epochs = 10;                 ///< passes over the training frames (unless steps > 0)
    std::int64_t steps = 0;          ///< optimiser steps in total; > 0 overrides epochs
    double time_limit_min = 0.0;     ///< stop (with a checkpoint) after this many minutes; 0 = none
    int checkpoint_every = 50;       ///< steps between checkpoints (and one at every epoch end)
    int keep_checkpoints = 3;        ///< most recent checkpoints kept
    int log_every = 1;               ///< steps between train_log.jsonl lines
    int val_every = 0;               ///< steps between validations; 0 = at the end of each epoch
    std::uint64_t seed = 1;          ///< seeds data order, candidates, augmentation, init, dropout
    int threads = 2;                 ///< torch intra-op threads
    std::string device = "cpu";      ///< cpu | cuda | cuda:N
  } schedule;

  /// Validation: one-shot localization on held-out frames (paper protocol, small maps allowed).
  struct Validation {
    int map_px = 192;                ///< side of the map cropped around the truth at a random offset
    double heading_noise_deg = 10.0; ///< uniform ±noise on the prior heading
    ValidationSearch search = ValidationSearch::kTwoStage;  ///< two-stage | exhaustive | cascade (paper Sec. III-D)
    int stride_px = 3;               ///< two-stage: coarse stride over positions, pixels
    int stride_deg = 2;              ///< two-stage: coarse stride over headings, degrees
    int top_k = 10;                  ///< two-stage: coarse poses refined
    int frames = 0;                  ///< validation frames used per evaluation; 0 = all held out
    /// Test-time views: each model also scores the map and scan turned by quarter turns and the
    /// energies are pooled (localize/ensemble.h): 1 (none), 2 (also the half turn) or 4.
    int test_time_turns = 1;
    /// ... and also mirrored (map flipped east-west, scan left-right): twice the views.
    bool test_time_mirror = false;
    /// Dense models score each heading from the BEV at the nearest multiple of twice this angle,
    /// its lidar template turned by the difference (EnergyNet::set_template_turn_deg); 0: exact.
    double template_turn_deg = 0.0;
  } validation;

  /// Output.
  std::string out_dir;
};

/// Reads a YAML config; keys not present keep `base`'s values. Unknown keys are errors (they
/// are usually typos). Throws ecml::Error naming the file and the key.
TrainConfig LoadTrainConfig(const std::string& path, const TrainConfig& base = {});
/// Parses YAML text (same rules; `source` names it in errors).
TrainConfig ParseTrainConfig(const std::string& yaml, const std::string& source, const TrainConfig& base = {});
/// The config as YAML text that LoadTrainConfig reads back to an equal config.
std::string TrainConfigToYaml(const TrainConfig& config);
nlohmann::json TrainConfigToJson(const TrainConfig& config);
/// Checks ranges and choices; throws ecml::Error naming the bad field.
void ValidateTrainConfig(const TrainConfig& config);
/// The spec of a new model for `config` (no normalisation yet): the model section's network and
/// input. Throws ecml::Error naming the field for one that no model file may hold.
model::ModelSpec SpecFromConfig(const TrainConfig& config);

}  // namespace ecml::train

namespace ecml {

template <>
struct EnumNames<train::LrSchedule> {
  static const std::vector<std::pair<train::LrSchedule, std::string>>& Table() {
    static const std::vector<std::pair<train::LrSchedule, std::string>> table{{train::LrSchedule::kConstant, "constant"},
                                                                               {train::LrSchedule::kCosine, "cosine"}};
    return table;
  }
};

template <>
struct EnumNames<train::Loss> {
  static const std::vector<std::pair<train::Loss, std::string>>& Table() {
    static const std::vector<std::pair<train::Loss, std::string>> table{
        {train::Loss::kL1, "l1"}, {train::Loss::kSmoothL1, "smoothl1"}, {train::Loss::kCe, "ce"},
        {train::Loss::kBce, "bce"}, {train::Loss::kGeneratorL1, "generator-l1"}};
    return table;
  }
};

}  // namespace ecml

