#include "ecml/train/validation.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <random>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/core/progress.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/model_spec.h"
#include "ecml/search/search.h"
#include "ecml/search/temperature.h"
#include "ecml/train/example.h"
#include "ecml/train/expected_tile_loss.h"
#include "ecml/train/tile_metrics.h"

namespace ecml::train {
namespace {

/// Scores of `positions` (tile centres on the window) for the BEV at `heading_deg`.
torch::Tensor ScorePositions(model::EnergyNet& net, const bev::BevRenderer& renderer, const PointCloud& cloud,
                             const torch::Tensor& window, double heading_deg, const std::vector<std::array<int, 2>>& positions,
                             int chunk) {
  const int half = net.tile_px() / 2;
  auto lidar = ImageToTensor(renderer.Render(cloud, DegToRad(heading_deg)));
  auto top_left = torch::empty({static_cast<int64_t>(positions.size()), 2}, torch::kInt64);
  auto acc = top_left.accessor<int64_t, 2>();
  for (std::size_t i = 0; i < positions.size(); ++i) {
    acc[static_cast<int64_t>(i)][0] = positions[i][0] - half;
    acc[static_cast<int64_t>(i)][1] = positions[i][1] - half;
  }
  return net.ScoreWindow(lidar, window, top_left, chunk).to(torch::kFloat32).cpu();
}

}  // namespace

LocalizationOutcome LocalizeOneShot(model::EnergyNet& net, const TrainingData& data, const TrainFrame& frame,
                                    const TrainConfig& config, std::uint64_t index, bool with_truth_scores) {
  torch::NoGradGuard no_grad;
  const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(frame.map_index)];
  const int d = net.tile_px(), m = std::min({config.validation.map_px, map.width(), map.height()}) / 2 * 2;
  std::mt19937_64 rng(MixSeed(config.schedule.seed, 3, index));
  // Crop an m x m map that holds the truth tile centre at a random searchable position.
  std::uniform_int_distribution<int> offset(d / 2, m - d / 2);
  int x0 = frame.cx - offset(rng), y0 = frame.cy - offset(rng);
  x0 = std::clamp(x0, std::max(0, frame.cx + d / 2 - m), std::min(map.width() - m, frame.cx - d / 2));
  y0 = std::clamp(y0, std::max(0, frame.cy + d / 2 - m), std::min(map.height() - m, frame.cy - d / 2));
  auto window = ImageToTensor(map.Crop(x0 + m / 2, y0 + m / 2, m));
  const double noise = std::uniform_real_distribution<double>(-1.0, 1.0)(rng) * config.validation.heading_noise_deg;
  const double yaw_deg = RadToDeg(frame.yaw_rad);

  search::HeadingRange headings;
  headings.prior_deg = yaw_deg + noise;
  headings.tolerance_deg = config.validation.heading_noise_deg;
  const search::PoseGrid grid(m, m, d, headings);
  search::SearchOptions options;
  options.method = search::ParseSearchMethod(config.validation.search);
  options.headings = headings;
  options.stride_px = config.validation.stride_px;
  options.stride_deg = config.validation.stride_deg;
  options.top_k = config.validation.top_k;
  options.batch_size = config.optim.score_chunk;

  const bev::BevRenderer renderer(BevOptionsFor(net.spec()));
  const PointCloud cloud = io::ReadPointCloud(frame.scan_path);
  auto energy = [&](const std::vector<search::GridPose>& poses) {
    std::vector<float> energies(poses.size());
    std::map<int, std::vector<std::size_t>> by_heading;
    for (std::size_t i = 0; i < poses.size(); ++i) by_heading[poses[i].heading_index].push_back(i);
    for (const auto& [h, members] : by_heading) {
      std::vector<std::array<int, 2>> positions;
      for (auto i : members) positions.push_back({poses[i].x_px, poses[i].y_px});
      auto s = ScorePositions(net, renderer, cloud, window, poses[members[0]].heading_deg, positions, config.optim.score_chunk);
      auto acc = s.accessor<float, 1>();
      for (std::size_t k = 0; k < members.size(); ++k) energies[members[k]] = -acc[static_cast<int64_t>(k)];
    }
    return energies;
  };
  const search::SearchResult result = search::SearchEnergies(energy, grid, options);

  LocalizationOutcome out;
  const double tx = frame.truth_px.x - x0, ty = frame.truth_px.y - y0;
  out.error_px = std::hypot(result.best.x_px - tx, result.best.y_px - ty);
  out.map_px = m;
  out.x_px = result.best.x_px;
  out.y_px = result.best.y_px;
  out.truth_x_px = tx;
  out.truth_y_px = ty;
  out.error_deg = std::abs(WrapDeg(RadToDeg(result.best.heading_rad) - yaw_deg));
  double sum = 0;
  for (int y = grid.y_min(); y <= grid.y_max(); ++y)
    for (int x = grid.x_min(); x <= grid.x_max(); ++x) sum += std::hypot(x - tx, y - ty);
  out.random_error_px = sum / static_cast<double>(grid.num_x() * grid.num_y());
  if (with_truth_scores) {
    std::vector<std::array<int, 2>> positions;
    for (int y = grid.y_min(); y <= grid.y_max(); ++y)
      for (int x = grid.x_min(); x <= grid.x_max(); ++x) positions.push_back({x, y});
    auto s = ScorePositions(net, renderer, cloud, window, yaw_deg, positions, config.optim.score_chunk);
    out.truth_heading_scores.assign(s.data_ptr<float>(), s.data_ptr<float>() + s.numel());
    out.truth_index = (frame.cy - y0 - grid.y_min()) * grid.num_x() + (frame.cx - x0 - grid.x_min());
  }
  return out;
}

ValidationReport Validate(model::EnergyNet& net, const TrainingData& data, const std::vector<TrainFrame>& frames,
                          const TrainConfig& config, bool with_truth_scores, bool progress,
                          bool with_objective) {
  const auto start = std::chrono::steady_clock::now();
  const bool was_training = net.is_training();
  net.train(false);
  ValidationReport report;
  TrainConfig plain = config;  // the objective on held-out frames: no augmentation, no noise
  plain.augment.rotate90 = plain.augment.flip = false;
  plain.augment.brightness = plain.augment.contrast = plain.augment.saturation = 0;
  plain.data.heading_noise_deg = 0;
  TrainingData view;
  view.maps = data.maps;
  const ExampleFactory factory(view, plain);
  const LossOptions loss_options{config.optim.loss, config.optim.score_chunk, config.optim.bf16};
  std::vector<double> errors;
  ProgressBar bar("validate", frames.size(), "frames", progress);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    LocalizationOutcome o = LocalizeOneShot(net, data, frames[i], config, i, with_truth_scores);
    if (with_objective) {
      std::mt19937_64 rng(MixSeed(config.schedule.seed, 4, i));
      const Example ex = factory.MakeExample(frames[i], rng);
      torch::Tensor predicted;
      report.loss += ExampleLossValue(net, ex, loss_options, &predicted);
      report.ssim += Ssim(predicted, ex.true_tile());
      report.psnr_db += Psnr(predicted, ex.true_tile());
    }
    report.mean_error_px += o.error_px;
    report.mean_error_deg += o.error_deg;
    report.mean_random_error_px += o.random_error_px;
    errors.push_back(o.error_px);
    report.outcomes.push_back(std::move(o));
    bar.Advance(1);
  }
  bar.Finish();
  net.train(was_training);
  report.frames = static_cast<int>(frames.size());
  if (report.frames > 0) {
    const double n = report.frames;
    report.mean_error_px /= n;
    report.mean_error_deg /= n;
    report.mean_random_error_px /= n;
    report.loss /= n;
    report.ssim /= n;
    report.psnr_db /= n;
    std::sort(errors.begin(), errors.end());
    report.median_error_px = errors.size() % 2 ? errors[errors.size() / 2]
                                               : 0.5 * (errors[errors.size() / 2 - 1] + errors[errors.size() / 2]);
  }
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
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
