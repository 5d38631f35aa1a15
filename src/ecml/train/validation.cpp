#include "ecml/train/validation.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <optional>
#include <random>

#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/core/progress.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_spec.h"
#include "ecml/localize/ensemble.h"
#include "ecml/localize/localize.h"
#include "ecml/search/posterior.h"
#include "ecml/search/search.h"
#include "ecml/search/temperature.h"
#include "ecml/train/example.h"
#include "ecml/train/expected_tile_loss.h"
#include "ecml/train/tile_metrics.h"

namespace ecml::train {
namespace {

/// The search of config.validation around `headings`, in batches of the score chunk.
search::SearchOptions ValidationSearchOptions(const TrainConfig& config, const search::HeadingRange& headings) {
  search::SearchOptions options;
  // The cascade scores every pose with the proposal model (exhaustively), then refines.
  options.method = config.validation.search == ValidationSearch::kTwoStage ? search::SearchMethod::kTwoStage
                                                                          : search::SearchMethod::kExhaustive;
  options.headings = headings;
  options.stride_px = config.validation.stride_px;
  options.stride_deg = config.validation.stride_deg;
  options.top_k = config.validation.top_k;
  options.batch_size = config.optim.score_chunk;
  return options;
}

/// Every position of `grid` (row-major) at `heading_deg`, as one heading group of
/// ModelPoseEnergy (which caches its BEV, and a dense model's scores, by heading value).
std::vector<search::GridPose> AllPositionsAt(const search::PoseGrid& grid, double heading_deg) {
  std::vector<search::GridPose> poses;
  for (int y = grid.y_min(); y <= grid.y_max(); ++y)
    for (int x = grid.x_min(); x <= grid.x_max(); ++x) poses.push_back({x, y, /*heading_index=*/-1, heading_deg});
  return poses;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

ProtocolDraw DrawProtocolMap(const geo::SatelliteMap& map, const TrainFrame& frame, int tile_px, int map_px,
                             double heading_noise_deg, std::uint64_t seed, std::uint64_t index) {
  const int d = tile_px, m = std::min({map_px, map.width(), map.height()}) / 2 * 2;
  std::mt19937_64 rng(MixSeed(seed, 3, index));
  std::uniform_int_distribution<int> offset(d / 2, m - d / 2);
  ProtocolDraw draw;
  draw.side_px = m;
  draw.x0 = std::clamp(frame.cx - offset(rng), std::max(0, frame.cx + d / 2 - m), std::min(map.width() - m, frame.cx - d / 2));
  draw.y0 = std::clamp(frame.cy - offset(rng), std::max(0, frame.cy + d / 2 - m), std::min(map.height() - m, frame.cy - d / 2));
  draw.heading_noise_deg = std::uniform_real_distribution<double>(-1.0, 1.0)(rng) * heading_noise_deg;
  return draw;
}

double RandomErrorPx(const search::PoseGrid& grid, double truth_x_px, double truth_y_px) {
  double sum = 0;
  for (int y = grid.y_min(); y <= grid.y_max(); ++y)
    for (int x = grid.x_min(); x <= grid.x_max(); ++x) sum += std::hypot(x - truth_x_px, y - truth_y_px);
  return sum / static_cast<double>(grid.num_x() * grid.num_y());
}

LocalizationOutcome LocalizeOneShot(model::EnergyNet& net, const TrainingData& data, const TrainFrame& frame,
                                    const TrainConfig& config, std::uint64_t index, bool with_truth_scores,
                                    const CascadeProposal* proposal, const EnsembleMembers* ensemble) {
  torch::NoGradGuard no_grad;
  const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(frame.map_index)];
  const int d = net.tile_px();
  const ProtocolDraw crop = DrawProtocolMap(map, frame, d, config.validation.map_px, config.validation.heading_noise_deg,
                                            config.schedule.seed, index);
  const int m = crop.side_px;
  const double noise = crop.heading_noise_deg;
  const torch::Tensor crop_rgb = model::ImageToTensor(map.Crop(crop.x0 + m / 2, crop.y0 + m / 2, m));
  const double yaw_deg = RadToDeg(frame.yaw_rad);
  search::HeadingRange headings;
  headings.prior_deg = yaw_deg + noise;
  headings.tolerance_deg = config.validation.heading_noise_deg;
  const search::PoseGrid grid(m, m, d, headings);
  const search::SearchOptions options = ValidationSearchOptions(config, headings);
  const bev::BevRenderer renderer(BevOptionsFor(net.spec()));
  const PointCloud cloud = io::ReadPointCloud(frame.scan_path);

  const auto start = std::chrono::steady_clock::now();
  // The evaluated model alone, or pooled with the ensemble's other models (localize/ensemble.h).
  std::optional<localize::ModelPoseEnergy> single;
  localize::Ensemble models;  // owns the renderers `pooled` reads through: declared first, destroyed last
  std::optional<localize::EnsemblePoseEnergy> pooled;
  // Test-time turns pool the views of each model like an ensemble's members.
  const int turns = config.validation.test_time_turns;
  const bool mirror = config.validation.test_time_mirror;
  const bool is_ensemble = (ensemble && !ensemble->empty()) || turns > 1 || mirror;
  if (is_ensemble) {
    models.Add(net, "the evaluated model");
    for (std::size_t k = 0; ensemble && k < ensemble->size(); ++k)
      models.Add(*(*ensemble)[k], "ensemble member " + std::to_string(k + 1));
    pooled.emplace(models.Views(turns, mirror), cloud, crop_rgb, options.batch_size);
  } else {
    single.emplace(net, renderer, cloud, crop_rgb, options.batch_size);
  }
  const auto energy_fn = [&](const std::vector<search::GridPose>& poses) {
    return pooled ? (*pooled)(poses) : (*single)(poses);
  };
  const double temperature = is_ensemble ? 1.0 : net.spec().temperature;
  search::SearchResult result;
  std::optional<double> cascade_confidence;  // the proposal posterior's mass near the cascade's pose
  if (config.validation.search == ValidationSearch::kCascade) {
    if (is_ensemble)
      Fail("validation: an ensemble or test-time turns cannot be the cascade's scorer (search exhaustive or two-stage)");
    if (!proposal || !proposal->net) Fail("`validation.search` cascade needs a proposal model (`proposal_model`)");
    // The proposal models' views, each over its own temperature: the pooled posterior is at 1.
    localize::Ensemble proposal_models;
    proposal_models.Add(*proposal->net, "the proposal model");
    for (std::size_t k = 0; k < proposal->pooled_with.size(); ++k)
      proposal_models.Add(*proposal->pooled_with[k], "proposal ensemble member " + std::to_string(k + 1));
    localize::EnsemblePoseEnergy proposal_energy(proposal_models.Views(proposal->test_time_turns, false), cloud,
                                               crop_rgb, options.batch_size);
    const search::CascadeOptions c = search::WithPooledProposals(proposal->options, net.spec().temperature);
    search::CascadeResult cr = localize::CascadeEnsemble(proposal_energy, energy_fn, grid, options, c);
    cascade_confidence = search::CascadeConfidence(cr, net.spec().mpp, c.proposal_temperature);
    result = std::move(cr.result);
  } else {
    result = pooled ? localize::SearchEnsemble(*pooled, grid, options) : search::SearchEnergies(energy_fn, grid, options);
  }
  LocalizationOutcome out;
  out.scan_path = frame.scan_path;
  out.seconds = Seconds(start);
  out.confidence = cascade_confidence ? *cascade_confidence
                                      : search::ComputePosterior(result, net.spec().mpp, temperature).confidence;

  const double tx = frame.truth_px.x - crop.x0, ty = frame.truth_px.y - crop.y0;
  out.error_x_px = std::abs(result.best.x_px - tx);
  out.error_y_px = std::abs(result.best.y_px - ty);
  out.error_px = std::hypot(out.error_x_px, out.error_y_px);
  out.error_deg = std::abs(WrapDeg(RadToDeg(result.best.heading_rad) - yaw_deg));
  out.random_error_px = RandomErrorPx(grid, tx, ty);
  out.map_px = m;
  out.x_px = result.best.x_px;
  out.y_px = result.best.y_px;
  out.truth_x_px = tx;
  out.truth_y_px = ty;
  if (with_truth_scores) {
    const std::vector<float> energies = energy_fn(AllPositionsAt(grid, yaw_deg));
    for (float e : energies) out.truth_heading_scores.push_back(-e);
    out.truth_index = (frame.cy - crop.y0 - grid.y_min()) * grid.num_x() + (frame.cx - crop.x0 - grid.x_min());
  }
  return out;
}

void SummarizeOutcomes(ValidationReport& report) {
  const auto& outcomes = report.outcomes;
  report.frames = static_cast<int>(outcomes.size());
  if (outcomes.empty()) return;
  const double n = static_cast<double>(outcomes.size());
  std::vector<double> errors, errors_deg, seconds;
  double sum_px = 0, sum_x = 0, sum_y = 0, sum_deg = 0, sum_random = 0, sum_confidence = 0;
  int within_3 = 0, within_5 = 0, within_10 = 0, confident_within_10 = 0;
  report.confident_count = 0;
  for (const auto& o : outcomes) {
    sum_px += o.error_px, sum_x += o.error_x_px, sum_y += o.error_y_px, sum_deg += o.error_deg;
    sum_random += o.random_error_px, sum_confidence += o.confidence;
    within_3 += o.error_px <= 3, within_5 += o.error_px <= 5, within_10 += o.error_px <= 10;
    if (o.confidence >= kConfidentAt) ++report.confident_count, confident_within_10 += o.error_px <= 10;
    errors.push_back(o.error_px), errors_deg.push_back(o.error_deg), seconds.push_back(o.seconds);
  }
  report.mean_error_px = sum_px / n;
  report.mean_error_x_px = sum_x / n;
  report.mean_error_y_px = sum_y / n;
  report.mean_error_deg = sum_deg / n;
  report.mean_random_error_px = sum_random / n;
  report.mean_confidence = sum_confidence / n;
  report.median_error_px = Median(errors);
  report.median_error_deg = Median(errors_deg);
  report.median_seconds_per_query = Median(seconds);
  report.within_3_px = within_3 / n;
  report.within_5_px = within_5 / n;
  report.within_10_px = within_10 / n;
  report.confident_within_10_px =
      report.confident_count > 0 ? confident_within_10 / static_cast<double>(report.confident_count) : -1.0;
}

ValidationReport Validate(model::EnergyNet& net, const TrainingData& data, const std::vector<TrainFrame>& frames,
                          const TrainConfig& config, bool with_truth_scores, bool progress,
                          bool with_objective, const CascadeProposal* proposal, const EnsembleMembers* ensemble) {
  const auto start = std::chrono::steady_clock::now();
  const bool was_training = net.is_training();
  net.train(false);
  // Template turns for this validation only (validation.template_turn_deg), on every dense net it searches with.
  std::vector<model::EnergyNet*> nets{&net};
  if (proposal && proposal->net) nets.push_back(proposal->net);
  if (proposal) nets.insert(nets.end(), proposal->pooled_with.begin(), proposal->pooled_with.end());
  if (ensemble) nets.insert(nets.end(), ensemble->begin(), ensemble->end());
  struct TurnScope {
    std::vector<std::pair<model::EnergyNet*, double>> saved;
    ~TurnScope() {
      for (auto& [n, deg] : saved) n->set_template_turn_deg(deg);
    }
  } turn_scope;
  for (model::EnergyNet* n : nets) {
    turn_scope.saved.emplace_back(n, n->template_turn_deg());
    n->set_template_turn_deg(config.validation.template_turn_deg);
  }
  ValidationReport report;
  TrainConfig plain = config;  // the objective on held-out frames: no augmentation, no noise
  plain.augment.rotate90 = plain.augment.flip = false;
  plain.augment.brightness = plain.augment.contrast = plain.augment.saturation = 0;
  plain.augment.gamma = plain.augment.channel_gain = plain.augment.blur_px = plain.augment.noise = 0;
  plain.data.heading_noise_deg = 0;
  TrainingData view;
  view.maps = data.maps;
  const ExampleFactory factory(view, plain);
  const LossOptions loss_options{config.optim.loss, config.optim.score_chunk, config.optim.bf16,
                                 config.optim.graph_pairs};
  ProgressBar bar("validate", frames.size(), "frames", progress);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    // A frame that cannot be localized (its scan has no point above the BEV's height threshold)
    // is skipped with a warning and counted; the statistics are over the others.
    try {
      report.outcomes.push_back(LocalizeOneShot(net, data, frames[i], config, i, with_truth_scores, proposal, ensemble));
    } catch (const Error& e) {
      log::Warn(frames[i].scan_path, ": skipped in validation: ", e.what());
      ++report.skipped;
      bar.Advance(1);
      continue;
    }
    if (with_objective) {
      std::mt19937_64 rng(MixSeed(config.schedule.seed, 4, i));
      const Example ex = factory.MakeExample(frames[i], rng);
      torch::Tensor predicted;
      report.loss += ExampleLossValue(net, ex, loss_options, &predicted);
      report.ssim += Ssim(predicted, ex.true_tile());
      report.psnr_db += Psnr(predicted, ex.true_tile());
    }
    bar.Advance(1);
  }
  bar.Finish();
  net.train(was_training);
  SummarizeOutcomes(report);
  if (report.frames > 0) {
    const double n = report.frames;
    report.loss /= n;
    report.ssim /= n;
    report.psnr_db /= n;
  }
  report.seconds = Seconds(start);
  return report;
}

double FitTemperatureMl(const std::vector<LocalizationOutcome>& outcomes) {
  std::vector<search::ValidationFrame> frames;
  for (const auto& o : outcomes) {
    if (o.truth_index < 0 || o.truth_heading_scores.empty()) continue;
    search::ValidationFrame f;
    for (float s : o.truth_heading_scores) f.energies.push_back(-s);
    f.weights.assign(f.energies.size(), 1.0f);
    f.truth_index = static_cast<std::size_t>(o.truth_index);
    frames.push_back(std::move(f));
  }
  if (frames.empty()) return 1.0;
  return search::FitTemperature(frames);
}

}  // namespace ecml::train
