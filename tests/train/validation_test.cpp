/// Training-time validation and --evaluate-only's report: the summary arithmetic on hand-made
/// outcomes, and a one-shot localization run of an untrained tiny CCT on simulated drives whose
/// report must be self-consistent and whose truth-heading scores must be the model's own score
/// of the true tile (brute force).
#include "ecml/train/validation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_spec.h"
#include "ecml/localize/localize.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"
#include "ecml/train/dataset.h"
#include "ecml/train/example.h"
#include "ecml/train/trainer.h"
#include "simulated_drives.h"
#include "testing.h"

namespace ecml::train {
namespace {

LocalizationOutcome Outcome(double ex, double ey, double error_deg, double confidence, double seconds) {
  LocalizationOutcome o;
  o.error_x_px = ex;
  o.error_y_px = ey;
  o.error_px = std::hypot(ex, ey);
  o.error_deg = error_deg;
  o.confidence = confidence;
  o.seconds = seconds;
  o.random_error_px = 40;
  return o;
}

TEST(SummarizeOutcomes, SharesMediansAndCalibrationOnHandMadeOutcomes) {
  ValidationReport r;
  r.outcomes = {Outcome(3, 4, 1, 0.9, 2.0),    // 5 px: within 5 and 10, confident
                Outcome(0, 2, 3, 0.6, 4.0),    // 2 px: within 3, 5, 10, confident
                Outcome(6, 8, 5, 0.7, 1.0),    // 10 px: within 10 only, confident
                Outcome(30, 40, 7, 0.5, 3.0),  // 50 px: confident (>= 0.5) but wrong
                Outcome(0, 0, 9, 0.1, 5.0)};   // 0 px, not confident
  SummarizeOutcomes(r);
  EXPECT_EQ(r.frames, 5);
  EXPECT_DOUBLE_EQ(r.mean_error_px, (5 + 2 + 10 + 50 + 0) / 5.0);
  EXPECT_DOUBLE_EQ(r.mean_error_x_px, (3 + 0 + 6 + 30 + 0) / 5.0);
  EXPECT_DOUBLE_EQ(r.mean_error_y_px, (4 + 2 + 8 + 40 + 0) / 5.0);
  EXPECT_DOUBLE_EQ(r.median_error_px, 5);
  EXPECT_DOUBLE_EQ(r.mean_error_deg, 5);
  EXPECT_DOUBLE_EQ(r.median_error_deg, 5);
  EXPECT_DOUBLE_EQ(r.within_3_px, 2 / 5.0);
  EXPECT_DOUBLE_EQ(r.within_5_px, 3 / 5.0);
  EXPECT_DOUBLE_EQ(r.within_10_px, 4 / 5.0);
  EXPECT_DOUBLE_EQ(r.mean_random_error_px, 40);
  EXPECT_DOUBLE_EQ(r.mean_confidence, (0.9 + 0.6 + 0.7 + 0.5 + 0.1) / 5.0);
  EXPECT_EQ(r.confident_count, 4);
  EXPECT_DOUBLE_EQ(r.confident_within_10_px, 3 / 4.0);
  EXPECT_DOUBLE_EQ(r.median_seconds_per_query, 3.0);
  // An even count takes the mean of the middle two; no confident fix leaves calibration at -1.
  r.outcomes = {Outcome(1, 0, 2, 0.2, 1.0), Outcome(3, 0, 4, 0.3, 3.0)};
  SummarizeOutcomes(r);
  EXPECT_DOUBLE_EQ(r.median_error_px, 2);
  EXPECT_DOUBLE_EQ(r.median_error_deg, 3);
  EXPECT_DOUBLE_EQ(r.median_seconds_per_query, 2.0);
  EXPECT_EQ(r.confident_count, 0);
  EXPECT_DOUBLE_EQ(r.confident_within_10_px, -1);
}

class ValidationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new testing::TempDir();
    testing::SimulatedDrives drives;
    drives.kind = sim::WorldKind::kTown;
    drives.world_seed = 7;
    drives.size_m = 400.0;
    drives.frames = 12;
    drives.drives = 1;
    drives.seed = 3;
    drives.spacing_m = 6.0;
    drives.min_leg_m = 100.0;
    testing::WriteSimulatedDrives(dir_->path().string(), drives);
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }

  /// An untrained tiny CCT on 32-px tiles; 64-px validation maps, ±4 deg, two-stage search.
  static TrainConfig TinyConfig() {
    TrainConfig c;
    c.data.sources.push_back({(dir_->path() / "drive_0000").string(), (dir_->path() / "map.tif").string()});
    c.data.val_fraction = 0;
    c.model.tile_px = 32;
    c.model.arch_options = nlohmann::json::parse(R"({"embed_dim": 16, "conv_channels": 8, "num_layers": 1, "num_heads": 2})");
    c.optim.score_chunk = 256;
    c.schedule.threads = 2;
    c.validation.map_px = 64;
    c.validation.heading_noise_deg = 4.0;
    return c;
  }

  static testing::TempDir* dir_;
};
testing::TempDir* ValidationTest::dir_ = nullptr;

TEST_F(ValidationTest, ReportIsConsistentAndTruthScoresAreTheModelsScoreOfTheTrueTile) {
  const TrainConfig c = TinyConfig();
  torch::manual_seed(1);
  const auto net = model::CreateEnergyNet(SpecFromConfig(c), torch::kCPU);
  const TrainingData data = LoadTrainingData(c, (c.validation.map_px - c.model.tile_px) / 2);
  ASSERT_GE(data.train.size(), 3u);
  const std::vector<TrainFrame> frames(data.train.begin(), data.train.begin() + 3);
  const ValidationReport r = Validate(*net, data, frames, c, /*with_truth_scores=*/true, false, /*with_objective=*/false);

  ASSERT_EQ(r.frames, 3);
  for (double share : {r.within_3_px, r.within_5_px, r.within_10_px}) {
    EXPECT_GE(share, 0.0);
    EXPECT_LE(share, 1.0);
  }
  EXPECT_LE(r.within_3_px, r.within_5_px);
  EXPECT_LE(r.within_5_px, r.within_10_px);
  EXPECT_LE(r.mean_error_x_px, r.mean_error_px + 1e-9);
  EXPECT_LE(r.mean_error_y_px, r.mean_error_px + 1e-9);
  EXPECT_GE(r.mean_confidence, 0.0);
  EXPECT_LE(r.mean_confidence, 1.0);
  EXPECT_GE(r.confident_count, 0);
  EXPECT_LE(r.confident_count, r.frames);
  if (r.confident_count == 0) {
    EXPECT_EQ(r.confident_within_10_px, -1);
  }
  EXPECT_GT(r.median_seconds_per_query, 0.0);
  EXPECT_GE(r.mean_random_error_px, 0.0);

  const bev::BevRenderer renderer(model::BevOptionsFor(net->spec()));
  const int d = c.model.tile_px, positions = (c.validation.map_px - d + 1) * (c.validation.map_px - d + 1);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const LocalizationOutcome& o = r.outcomes[i];
    EXPECT_NEAR(std::hypot(o.error_x_px, o.error_y_px), o.error_px, 1e-9);
    EXPECT_NEAR(std::abs(o.x_px - o.truth_x_px), o.error_x_px, 1e-9);
    EXPECT_NEAR(std::abs(o.y_px - o.truth_y_px), o.error_y_px, 1e-9);
    EXPECT_LE(o.error_deg, 2 * c.validation.heading_noise_deg + 1);
    EXPECT_GE(o.confidence, 0.0);
    EXPECT_LE(o.confidence, 1.0 + 1e-9);
    // Every position at the true heading was scored, and the truth's entry is net.Score of the
    // BEV at the true yaw against the true tile.
    ASSERT_EQ(o.truth_heading_scores.size(), static_cast<std::size_t>(positions));
    ASSERT_GE(o.truth_index, 0);
    ASSERT_LT(o.truth_index, positions);
    const TrainFrame& f = frames[i];
    const auto& map = *data.maps[static_cast<std::size_t>(f.map_index)];
    torch::NoGradGuard no_grad;
    net->train(false);
    const auto lidar = model::ImageToTensor(renderer.Render(io::ReadPointCloud(f.scan_path), f.yaw_rad)).unsqueeze(0);
    const auto tile = model::ImageToTensor(map.Crop(f.cx, f.cy, d)).unsqueeze(0);
    const float direct = net->Score(lidar, tile).item<float>();
    EXPECT_NEAR(o.truth_heading_scores[static_cast<std::size_t>(o.truth_index)], direct, 1e-4f * (1 + std::abs(direct)))
        << "frame " << i;
  }
  const double t = FitTemperatureMl(r.outcomes);
  EXPECT_TRUE(std::isfinite(t));
  EXPECT_GT(t, 0.0);
}

// A frame whose scan has no point above the BEV's height threshold (open ground seen from the
// roof) cannot be localized: validation skips and counts it instead of stopping, and the
// training batches replace it by the next frame of the epoch.
TEST_F(ValidationTest, FramesWithoutBevPointsAreSkippedNotFatal) {
  TrainConfig c = TinyConfig();
  torch::manual_seed(1);
  const auto net = model::CreateEnergyNet(SpecFromConfig(c), torch::kCPU);
  TrainingData data = LoadTrainingData(c, (c.validation.map_px - c.model.tile_px) / 2);
  ASSERT_GE(data.train.size(), 3u);
  const std::string ground = (dir_->path() / "ground.bin").string();
  {
    std::ofstream out(ground, std::ios::binary);
    for (int i = 0; i < 500; ++i) {
      const float p[4] = {static_cast<float>(i % 50) - 25.0f, static_cast<float>(i / 50) - 5.0f, -1.7f, 0.3f};
      out.write(reinterpret_cast<const char*>(p), sizeof p);
    }
  }
  std::vector<TrainFrame> frames(data.train.begin(), data.train.begin() + 3);
  frames[1].scan_path = ground;
  const ValidationReport r = Validate(*net, data, frames, c, false, false, /*with_objective=*/true);
  EXPECT_EQ(r.frames, 2);
  EXPECT_EQ(r.skipped, 1);
  ASSERT_EQ(r.outcomes.size(), 2u);
  EXPECT_EQ(r.outcomes[0].scan_path, frames[0].scan_path);
  EXPECT_EQ(r.outcomes[1].scan_path, frames[2].scan_path);

  data.train = {data.train[0], data.train[1]};
  data.train[0].scan_path = ground;
  c.optim.batch_frames = 2;
  const ExampleFactory factory(data, c);
  for (std::int64_t step = 0; step < 2; ++step) {
    const Batch b = factory.MakeBatch(step);
    EXPECT_EQ(b.examples.size(), 2u) << "step " << step;
  }
  data.train = {data.train[0]};
  c.optim.batch_frames = 1;
  const ExampleFactory hopeless(data, c);
  EXPECT_THROW(hopeless.MakeBatch(0), Error);  // no frame at all can make an example
}

}  // namespace
}  // namespace ecml::train
