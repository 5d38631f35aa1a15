/// End to end: a small procedural world simulated with ecml's simulator (real KITTI raw drives
/// and a GeoTIFF map on disk), a tiny ECML-CT trained for a couple of minutes, localization on
/// held-out frames against random; checkpoints and exact resume.
#include "ecml/train/trainer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <optional>

#include "ecml/io/point_cloud_reader.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_file.h"
#include "ecml/model/model_spec.h"
#include "ecml/localize/localize.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"
#include "ecml/train/augment.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/dataset.h"
#include "ecml/train/evaluate.h"
#include "ecml/train/example.h"
#include "simulated_drives.h"
#include "testing.h"

namespace ecml::train {
namespace {
namespace fs = std::filesystem;

class TrainerTest : public testing::SimulatedDrivesTest {
 protected:

  /// A tiny CCT on 32-px tiles with few candidates: trains in about a minute on two cores.
  static TrainConfig TinyConfig(const std::string& out) {
    return testing::TinyCctConfig(dir_->path().string(), {"drive_0000", "drive_0001"}, out);
  }

  /// A tiny localizer of `arch` trained with `loss` for the caller's epochs (a time limit of 6
  /// minutes only guards against a hang: a run cut short by a busy machine would test luck),
  /// validated at the end only (on 8 held-out frames); the caller sets its candidates.
  static TrainConfig TinyLocalizerConfig(const std::string& arch, const std::string& arch_options,
                                         Loss loss) {
    TrainConfig c = TinyConfig(dir_->file(arch));
    c.model.arch = arch;
    c.model.arch_options = nlohmann::json::parse(arch_options);
    c.optim.loss = loss;
    c.schedule.time_limit_min = 6 * testing::kSanitizerSlowdown;  // a guard against a hang
    c.schedule.val_every = 1000000;
    c.data.max_val_frames = 8;
    return c;
  }

  /// A tiny dense siamese into DIR/`name`: a +-16 px window and 8 random tiles per frame, 3
  /// epochs, validated exhaustively; `bev_px` its BEV's side (0: the tile's).
  static TrainConfig TinySiameseConfig(const std::string& name, int bev_px) {
    TrainConfig c = TinyLocalizerConfig("siamese", R"({"hidden": 16, "embed": 8, "layers": 3})", Loss::kCe);
    c.out_dir = dir_->file(name);
    c.model.bev_px = bev_px;
    c.candidates.dense_radius_px = 16;
    c.candidates.random = 8;
    c.schedule.epochs = 3;
    c.validation.search = ValidationSearch::kExhaustive;
    return c;
  }

  /// Trains `c` quietly and prints what its held-out validation found.
  static ValidationReport TrainTinyAndReport(const TrainConfig& c) {
    TrainRunOptions options;
    options.progress = false;
    const TrainSummary s = Train(c, options);
    const ValidationReport& v = s.final_validation;
    EXPECT_FALSE(s.stopped_by_time_limit) << "the guard cut the run: the machine is too slow for this test";
    std::printf("tiny %s: %lld steps, %.1f pairs/s; held-out error %.2f px (median %.2f), heading %.2f deg; "
                "random %.2f px; T %.3g\n",
                c.model.arch.c_str(), static_cast<long long>(s.steps_done), s.pairs_per_second, v.mean_error_px,
                v.median_error_px, v.mean_error_deg, v.mean_random_error_px, s.temperature);
    EXPECT_GT(v.frames, 5);
    return v;
  }

};

TEST_F(TrainerTest, DataHasTheTruthOnTheMapAndHoldsOutTheEndOfEachDrive) {
  const TrainConfig c = TinyConfig(dir_->file("unused"));
  const TrainingData data = LoadTrainingData(c, 6);
  ASSERT_EQ(data.maps.size(), 1u);  // one map shared by both drives
  EXPECT_GT(data.train.size(), 60u);
  EXPECT_GT(data.val.size(), 10u);
  for (const auto& f : data.train) {
    EXPECT_LE(std::abs(f.truth_px.x - f.cx), 0.5);
    EXPECT_LE(std::abs(f.truth_px.y - f.cy), 0.5);
    EXPECT_TRUE(data.maps[0]->TileFits(f.cx, f.cy, 32 + 12));
  }
  // A BEV renders and holds points; a bad drive is an error naming it.
  const bev::BevRenderer renderer(BevOptionsFromConfig(c));
  const Image bev = RenderFrameBev(data.train[0], renderer, 0.0);
  double on = 0;
  for (float v : bev.data) on += v;
  EXPECT_GT(on, 10.0);
  TrainConfig bad = c;
  bad.data.sources = {{dir_->file("no_such_drive"), (dir_->path() / "map.tif").string()}};
  try {
    LoadTrainingData(bad, 6);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_drive"), std::string::npos) << e.what();
  }
  // A margin no frame can keep: the drives are skipped (with a warning), then it is an error.
  try {
    LoadTrainingData(c, 1000);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("every drive's frames lie within 1000 px"), std::string::npos) << e.what();
  }
}

TEST_F(TrainerTest, TinyModelBeatsRandomLocalizationOnHeldOutFrames) {
  TrainConfig c = TinyConfig(dir_->file("run"));
  // A fixed number of steps, not a time budget: cut by a time limit on a busy machine (CI runs
  // two tests at once) the run ended after 119 steps at 14 px. Over seeds 1, 5 and 6 (measured
  // with the test's own data), 110 constant-lr steps gave up to 11.6 px, 180 steps 1.4-6.0 px,
  // and 4 epochs (192 steps) with a cosine decay to lr/10 2.3-3.6 px against random's 17-18.
  c.schedule.epochs = 4;
  c.optim.lr_schedule = LrSchedule::kCosine;
  c.optim.lr_min = 1e-4;
  c.schedule.time_limit_min = 8 * testing::kSanitizerSlowdown;  // only a guard against a hang; the epochs end first
  c.schedule.val_every = 1000000;   // validate once, after training
  c.data.max_val_frames = 8;
  TrainRunOptions options;
  options.progress = false;
  const TrainSummary s = Train(c, options);
  EXPECT_GT(s.pairs_per_second, 0.0);
  EXPECT_FALSE(s.stopped_by_time_limit) << "the guard cut the run: the machine is too slow for this test";
  ASSERT_GT(s.final_validation.frames, 5);
  const auto& v = s.final_validation;
  std::printf("tiny model: %lld steps, %.1f pairs/s, %.1f s/epoch; held-out error %.2f px (median %.2f), "
              "heading %.2f deg; random %.2f px; SSIM %.3f PSNR %.2f; T %.3g\n",
              static_cast<long long>(s.steps_done), s.pairs_per_second, s.seconds_per_epoch, v.mean_error_px,
              v.median_error_px, v.mean_error_deg, v.mean_random_error_px, v.ssim, v.psnr_db, s.temperature);
  EXPECT_LT(v.mean_error_px, 0.5 * v.mean_random_error_px);
  EXPECT_GT(s.temperature, 0.0);
  // The outputs: model (with normalisation and temperature), best, checkpoints, log, config.
  for (const char* name : {"model.ecml", "best.ecml", "train_log.jsonl", "config.yaml"})
    EXPECT_TRUE(fs::exists(fs::path(c.out_dir) / name)) << name;
  EXPECT_FALSE(LatestCheckpoint(c.out_dir).empty());
  const auto spec = model::ReadModelSpec((fs::path(c.out_dir) / "model.ecml").string());
  EXPECT_EQ(spec.tile_px, 32);
  ASSERT_EQ(spec.mean.size(), 4u);
  EXPECT_GT(spec.stdev[0], 0.0f);
  EXPECT_DOUBLE_EQ(spec.temperature, s.temperature);
  // With the trained model, the two-stage search returns the exhaustive optimum on held-out
  // frames up to near-ties: the same pose, or one whose energy is within 0.1 T of the
  // optimum (a posterior weight ratio of at least e^-0.1 = 0.9, i.e. indistinguishable). A
  // trained energy need not have one clear peak, so a tie elsewhere is an honest answer; a
  // two-stage result that is clearly worse than the exhaustive one is a miss. One miss in six
  // frames is tolerated (the coarse stage can step over a one-pixel-wide peak).
  {
    const auto net = model::LoadModelFile((fs::path(c.out_dir) / "model.ecml").string(), torch::kCPU);
    const bev::BevRenderer renderer(model::BevOptionsFor(net->spec()));
    const TrainingData data = LoadTrainingData(c, 12);
    const float tie = static_cast<float>(0.1 * s.temperature);
    int frames = 0, agree = 0;
    for (std::size_t i = 0; i < data.val.size() && frames < 6; ++i, ++frames) {
      const TrainFrame& f = data.val[i];
      const PointCloud cloud = io::ReadPointCloud(f.scan_path);
      search::SearchOptions so;
      so.roi = search::RegionPx{f.cx - 12, f.cy - 12, f.cx + 12, f.cy + 12};
      so.headings.prior_deg = RadToDeg(f.yaw_rad) + 2.0;
      so.headings.tolerance_deg = 5.0;
      so.method = search::SearchMethod::kExhaustive;
      const auto& map = *data.maps[static_cast<std::size_t>(f.map_index)];
      const auto exhaustive = localize::Localize(*net, renderer, cloud, map, so);
      so.method = search::SearchMethod::kTwoStage;
      const auto two_stage = localize::Localize(*net, renderer, cloud, map, so);
      EXPECT_LT(two_stage.pairs_scored, exhaustive.pairs_scored);
      // The two-stage search scores a subset of the exhaustive poses: it can never do better
      // (up to the last bits: a pose scored in another batch may round differently).
      const float ulp = 1e-5f * (1.0f + std::abs(exhaustive.energy));
      EXPECT_GE(two_stage.energy, exhaustive.energy - ulp) << "frame " << i;
      const bool same = two_stage.best.x_px == exhaustive.best.x_px && two_stage.best.y_px == exhaustive.best.y_px &&
                        std::abs(two_stage.best.heading_rad - exhaustive.best.heading_rad) < 1e-9;
      const bool ok = same || two_stage.energy - exhaustive.energy <= tie;
      std::printf("frame %zu: exhaustive (%.0f, %.0f, %.1f deg) E %.4f, two-stage (%.0f, %.0f, %.1f deg) E %.4f: %s\n", i,
                  exhaustive.best.x_px, exhaustive.best.y_px, RadToDeg(exhaustive.best.heading_rad), exhaustive.energy,
                  two_stage.best.x_px, two_stage.best.y_px, RadToDeg(two_stage.best.heading_rad), two_stage.energy,
                  same ? "same pose" : (ok ? "near-tie" : "MISS"));
      if (same) {
        EXPECT_NEAR(two_stage.energy, exhaustive.energy, ulp) << "frame " << i;
      }
      agree += ok ? 1 : 0;
    }
    ASSERT_GE(frames, 5);
    EXPECT_GE(agree, frames - 1) << "the two-stage search missed the exhaustive optimum on " << frames - agree
                                 << " of " << frames << " held-out frames";
  }
  // --evaluate-only on the held-out drive ends.
  TrainConfig e = c;
  EvaluateOptions eo;
  eo.model_path = (fs::path(c.out_dir) / "model.ecml").string();
  eo.waypoints = 4;
  eo.progress = false;
  const nlohmann::json j = EvaluateModel(e, eo);
  EXPECT_EQ(j["waypoints"].get<int>(), 4);
  EXPECT_EQ(j["frames"].size(), 4u);
}

TEST_F(TrainerTest, TinyDenseSiameseBeatsRandomLocalizationOnHeldOutFrames) {
  // The dense two-tower energy: every position of a 64-px window is a candidate (the softmax
  // runs over the whole correlation volume), validation searches exhaustively.
  const TrainConfig c = TinySiameseConfig("siamese", 0);
  const ValidationReport v = TrainTinyAndReport(c);
  EXPECT_LT(v.mean_error_px, 0.5 * v.mean_random_error_px);
  const auto net = model::LoadModelFile((fs::path(c.out_dir) / "model.ecml").string(), torch::kCPU);
  EXPECT_TRUE(net->dense());

  // An ensemble pools the members' energies over their temperatures and reads the posterior at
  // temperature 1: a model pooled with itself finds the same poses with the same confidences.
  EvaluateOptions eo;
  eo.model_path = (fs::path(c.out_dir) / "model.ecml").string();
  eo.waypoints = 6;
  eo.progress = false;
  const nlohmann::json alone = EvaluateModel(c, eo);
  eo.ensemble_paths = {eo.model_path};
  const nlohmann::json pooled = EvaluateModel(c, eo);
  EXPECT_EQ(pooled["ensemble_with"], nlohmann::json::array({eo.model_path}));
  ASSERT_EQ(alone["frames"].size(), pooled["frames"].size());
  for (std::size_t i = 0; i < alone["frames"].size(); ++i) {
    EXPECT_EQ(alone["frames"][i]["x_px"], pooled["frames"][i]["x_px"]) << i;
    EXPECT_EQ(alone["frames"][i]["y_px"], pooled["frames"][i]["y_px"]) << i;
    EXPECT_NEAR(alone["frames"][i]["confidence"].get<double>(), pooled["frames"][i]["confidence"].get<double>(), 1e-5)
        << i;
  }
  // Test-time turns: the trained model seen from four turned views still localizes (its training
  // turned windows too), and the report says how it was searched.
  TrainConfig turned = c;
  turned.validation.test_time_turns = 4;
  turned.validation.test_time_mirror = true;
  eo.ensemble_paths.clear();
  const nlohmann::json views = EvaluateModel(turned, eo);
  EXPECT_EQ(views["test_time_turns"], 4);
  EXPECT_EQ(views["test_time_mirror"], true);
  EXPECT_EQ(alone["test_time_turns"], 1);
  EXPECT_LT(views["mean_error_px"].get<double>(), 0.5 * views["mean_random_error_px"].get<double>());
  // A member that reads other tiles is refused, naming its file.
  model::ModelSpec other = net->spec();
  other.tile_px = 40;
  auto wrong = model::CreateEnergyNet(other, torch::kCPU);
  const std::string wrong_path = dir_->file("ensemble-40px.ecml");
  model::SaveModelFile(wrong_path, *wrong);
  eo.ensemble_paths = {wrong_path};
  try {
    EvaluateModel(c, eo);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("`ensemble_paths` " + wrong_path), std::string::npos) << e.what();
  }
}

TEST_F(TrainerTest, TinyDenseSiameseWithAGeometryHeadLearnsWhatStandsAboveTheGroundFromColourAlone) {
  // The geometry loss: the map tower's occupancy head against the occupancy.tif that every
  // simulated world writes beside its map. Trained, the head tells built and tree pixels from
  // ground over the whole map (most of it never in a training window) far better than chance,
  // and the energy still localizes.
  TrainConfig c = TinySiameseConfig("siamese-geometry", 0);
  c.model.arch_options["geometry_head"] = 1;
  c.optim.geometry_weight = 1.0;
  const ValidationReport v = TrainTinyAndReport(c);
  EXPECT_LT(v.mean_error_px, 0.5 * v.mean_random_error_px);
  const auto net = model::LoadModelFile((fs::path(c.out_dir) / "model.ecml").string(), torch::kCPU);
  ASSERT_TRUE(net->has_geometry_head());
  const auto map = geo::SatelliteMap::Load(dir_->file("map.tif"));
  const auto truth = geo::SatelliteMap::Load(dir_->file(kOccupancyFile));
  torch::NoGradGuard no_grad;
  const torch::Tensor logits = net->GeometryLogits(model::ImageToTensor(map.rgb()));
  const torch::Tensor occupied = model::ImageToTensor(truth.rgb())[0] > 0.5;
  const double tall = occupied.sum().item<double>(), ground = occupied.logical_not().sum().item<double>();
  ASSERT_GT(tall, 100);
  ASSERT_GT(ground, 100);
  // The area under the ROC curve (Mann-Whitney): how often a tall pixel's logit exceeds a ground
  // pixel's. Chance is 0.5; the same run with geometry_weight 0 leaves the head at 0.63 (its
  // random features of colour), with the loss it reaches 0.76.
  const torch::Tensor flat = logits.flatten(), truth_flat = occupied.flatten();
  const torch::Tensor ranks = flat.argsort().argsort().to(torch::kDouble) + 1;
  const double auc = (ranks.masked_select(truth_flat).sum().item<double>() - tall * (tall + 1) / 2) / (tall * ground);
  std::printf("geometry head: %.0f tall and %.0f ground pixels, AUC %.3f, mean logit %.2f tall / %.2f ground\n", tall,
              ground, auc, flat.masked_select(truth_flat).mean().item<double>(),
              flat.masked_select(truth_flat.logical_not()).mean().item<double>());
  EXPECT_GT(auc, 0.7);
  // Without the head the weight is refused, naming the field.
  TrainConfig headless = TinySiameseConfig("siamese-headless", 0);
  headless.optim.geometry_weight = 1.0;
  EXPECT_NE(testing::ErrorOf([&] { ValidateTrainConfig(headless); }).find("optim.geometry_weight"), std::string::npos);
}

TEST_F(TrainerTest, TinyDenseSiameseWithALargerBevBeatsRandomAndInitialisesAModelOfAnotherBevSide) {
  // model.bev_px: the lidar template is 40 px around 32-px tiles; the window's positions, the
  // random tiles (cropped with their context) and validation's search are the tiles' as before.
  // Measured here (BEVPX-style sweep of this test): held-out 1.84 / 1.81 / 1.84 px at 40 / 48 / 56
  // against 3.27 px at 32, the tile-sized BEV. Before the examples grew their window by the
  // context (Example::context_window), 48 and 56 gave 9.58 and 10.89 px: the template cut to the
  // window's size had learnt the window's border, which only the truth meets exactly.
  const TrainConfig c = TinySiameseConfig("siamese-context", 40);
  const ValidationReport v = TrainTinyAndReport(c);
  EXPECT_LT(v.mean_error_px, 0.5 * v.mean_random_error_px);
  const std::string trained = (fs::path(c.out_dir) / "model.ecml").string();
  const auto net = model::LoadModelFile(trained, torch::kCPU);
  EXPECT_EQ(net->lidar_px(), 40);
  EXPECT_EQ(net->tile_px(), 32);
  // Its towers' weights start a model of another BEV side (`--init-from`): here the tile's own.
  TrainConfig plain = c;
  plain.out_dir = dir_->file("siamese-from-context");
  plain.model.bev_px = 0;
  plain.schedule.steps = 1;
  plain.optim.lr = 1e-4;
  TrainRunOptions o;
  o.progress = false;
  o.final_validation = false;
  o.init_from = trained;
  Train(plain, o);
  const auto from = model::LoadModelFile(plain.out_dir + "/model.ecml", torch::kCPU);
  EXPECT_EQ(from->lidar_px(), 32);
  EXPECT_EQ(from->spec().info["init_from"]["bev_px"].get<int>(), 40);
  EXPECT_EQ(from->spec().mean, net->spec().mean);
  EXPECT_LE((from->parameters()[0] - net->parameters()[0]).abs().max().item<double>(), 1.5e-4);
  // Any other architecture refuses a BEV larger than its tiles.
  TrainConfig cct = TinyConfig(dir_->file("cct-context"));
  cct.model.bev_px = 40;
  try {
    Train(cct, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.bev_px larger than model.tile_px needs model.arch siamese"),
              std::string::npos) << e.what();
  }
}

TEST_F(TrainerTest, TinyClassifierBeatsRandomLocalizationOnHeldOutFrames) {
  // The paper's classifier baseline: a ResNet scores each pair as match / no match (binary
  // cross-entropy, the true tile against random distant ones); its logit ranks the poses.
  TrainConfig c =
      TinyLocalizerConfig("classifier", R"({"base_channels": 16, "num_blocks": 2, "final_relu": false})", Loss::kBce);
  c.candidates.dense_radius_px = 0;
  c.candidates.random = 31;
  c.optim.batch_frames = 2;
  // At the CCT's lr 1e-3 and 4 epochs the tiny classifier was at chance on one seed in three
  // (measured over seeds 1-3); at 3e-4 for 16 epochs every seed beat both bars with room
  // (mean 2.3-8.1 px, median 1.8-4.7 px, random 17-19 px), validated on 12 frames, not 8.
  c.optim.lr = 3e-4;
  c.schedule.epochs = 16;
  c.data.max_val_frames = 12;
  const ValidationReport v = TrainTinyAndReport(c);
  // A classifier never saw a near miss as a negative, so it ranks the neighbours of the truth
  // poorly (the paper's classifier: 36.9 px against random's 43): a clear but smaller margin.
  EXPECT_LT(v.mean_error_px, 0.85 * v.mean_random_error_px);
  EXPECT_LT(v.median_error_px, 0.6 * v.mean_random_error_px);
  EXPECT_EQ(model::ReadModelSpec((fs::path(c.out_dir) / "model.ecml").string()).arch, "classifier");
}

TEST_F(TrainerTest, TinyRslBeatsRandomLocalizationOnHeldOutFrames) {
  // The paper's RSL-Net baseline: a U-Net learns to draw the lidar BEV from the map (L1 on the
  // true tile only, no candidate scored); the normalised correlation of the real BEV with the
  // generated one localizes.
  TrainConfig c = TinyLocalizerConfig("rsl", R"({"base_channels": 8, "levels": 2})", Loss::kGeneratorL1);
  c.candidates.dense_radius_px = 8;
  c.candidates.random = 0;
  c.schedule.epochs = 6;
  c.validation.search = ValidationSearch::kExhaustive;
  const ValidationReport v = TrainTinyAndReport(c);
  // The paper's RSL: 22.2 px against random's 43.
  EXPECT_LT(v.mean_error_px, 0.7 * v.mean_random_error_px);
  const auto net = model::LoadModelFile((fs::path(c.out_dir) / "model.ecml").string(), torch::kCPU);
  EXPECT_TRUE(net->generative());
}

TEST_F(TrainerTest, ResumeGivesTheSameWeightsAsAnUninterruptedRun) {
  auto run = [&](const std::string& name, std::int64_t steps, bool resume) {
    const TrainConfig c = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file(name), steps);
    TrainRunOptions o;
    o.resume = resume;
    o.progress = false;
    o.final_validation = false;
    return Train(c, o);
  };
  run("whole", 6, false);
  run("split", 3, false);
  const TrainSummary resumed = run("split", 6, true);
  EXPECT_EQ(resumed.start_step, 3);
  EXPECT_EQ(resumed.steps_done, 3);
  testing::ExpectSameWeights(dir_->file("whole") + "/model.ecml", dir_->file("split") + "/model.ecml");
  // (Equal weights after 3 more Adam steps also show that the Adam moments were restored; the
  // optimizer archives themselves differ in torch's per-process type-name mangling.)
  // Only the last keep_checkpoints remain.
  int count = 0;
  for (const auto& e : fs::directory_iterator(dir_->file("split"))) count += e.path().extension() == ".ckpt";
  EXPECT_EQ(count, 2);
  // --resume without a checkpoint is an error naming the folder.
  TrainConfig c = TinyConfig(dir_->file("empty"));
  TrainRunOptions o;
  o.resume = true;
  o.progress = false;
  try {
    Train(c, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no checkpoint"), std::string::npos) << e.what();
  }
}

TEST_F(TrainerTest, InitFromStartsFromAModelFilesWeightsAndNormalisation) {
  TrainRunOptions o;
  o.progress = false;
  o.final_validation = false;
  Train(testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file("first"), 3), o);
  const std::string first = dir_->file("first") + "/model.ecml";
  // One more step from the first run's weights: Adam's first step moves each weight by at most
  // about lr, so the second model is the first one nudged, not a fresh initialisation.
  TrainConfig c = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file("second"), 1);
  c.optim.lr = 1e-4;
  o.init_from = first;
  Train(c, o);
  auto a = model::LoadModelFile(first, torch::kCPU);
  auto b = model::LoadModelFile(dir_->file("second") + "/model.ecml", torch::kCPU);
  EXPECT_EQ(a->spec().mean, b->spec().mean);
  EXPECT_EQ(a->spec().stdev, b->spec().stdev);
  EXPECT_EQ(b->spec().info["init_from"]["trained_steps"].get<std::int64_t>(), 3);
  EXPECT_EQ(b->spec().info["trained_steps"].get<std::int64_t>(), 1);
  const auto pa = a->parameters(), pb = b->parameters();
  ASSERT_EQ(pa.size(), pb.size());
  double moved = 0, spread = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    moved = std::max(moved, (pa[i] - pb[i]).abs().max().item<double>());
    spread = std::max(spread, pa[i].abs().max().item<double>());
  }
  EXPECT_LE(moved, 1.5e-4);
  EXPECT_GT(spread, 1e-2);  // the weights are not all (near) zero, so "moved" means something
  // Another BEV height threshold keeps the weights and takes the config's threshold (fine-tuning
  // to the new input), and the model file says where it came from.
  TrainConfig ground = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file("ground"), 1);
  ground.optim.lr = 1e-4;
  ground.model.height_reference = "ground";
  ground.model.min_height_m = 1.5;
  Train(ground, o);
  auto g = model::LoadModelFile(dir_->file("ground") + "/model.ecml", torch::kCPU);
  EXPECT_EQ(g->spec().height_reference, "ground");
  EXPECT_DOUBLE_EQ(g->spec().min_height_m, 1.5);
  EXPECT_EQ(g->spec().mean, a->spec().mean);
  EXPECT_EQ(g->spec().info["init_from"]["height_reference"].get<std::string>(), a->spec().height_reference);
  EXPECT_LE((g->parameters()[0] - pa[0]).abs().max().item<double>(), 1.5e-4);
  // Another architecture or input is an error naming the file and the difference.
  TrainConfig other = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file("third"), 1);
  other.model.tile_px = 40;
  try {
    Train(other, o);
    FAIL() << "no error";
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(first), std::string::npos) << what;
    EXPECT_NE(what.find("differ in tile_px: 32 vs 40"), std::string::npos) << what;
  }
}

TEST_F(TrainerTest, WeightAverageIsTheShippedModelAndResumesExactlyWithTheCosineSchedule) {
  auto run = [&](const std::string& name, std::int64_t steps, bool resume) {
    TrainConfig c = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file(name), steps);
    c.schedule.steps = 6;  // the schedule runs over 6 steps; the split run is cut off after `steps`
    c.optim.ema_decay = 0.9;
    c.optim.lr_schedule = LrSchedule::kCosine;
    c.optim.lr_min = c.optim.lr / 10;
    TrainRunOptions o;
    o.resume = resume;
    o.progress = false;
    o.final_validation = false;
    if (steps < 6) o.loss_hook = [steps](std::int64_t step, double) {
      if (step >= steps) throw Error("cut off here");
    };
    return Train(c, o);
  };
  run("avg-whole", 6, false);
  EXPECT_THROW(run("avg-split", 3, false), Error);
  const TrainSummary resumed = run("avg-split", 6, true);
  EXPECT_EQ(resumed.start_step, 2);  // the last checkpoint before the cut (checkpoint_every 2)
  auto load = [&](const std::string& run_name, const std::string& file) {
    return model::LoadModelFile(dir_->file(run_name) + "/" + file, torch::kCPU);
  };
  for (const std::string file : {"model.ecml", "model-raw.ecml"})
    testing::ExpectSameWeights(dir_->file("avg-whole") + "/" + file, dir_->file("avg-split") + "/" + file);
  auto average = load("avg-whole", "model.ecml"), raw = load("avg-whole", "model-raw.ecml");
  EXPECT_EQ(average->spec().info["weights"], "average");
  EXPECT_EQ(average->spec().info["weight_average"]["updates"].get<std::int64_t>(), 6);
  EXPECT_EQ(raw->spec().info["weights"], "last");
  double differ = 0;
  for (std::size_t i = 0; i < raw->parameters().size(); ++i)
    differ = std::max(differ, (raw->parameters()[i] - average->parameters()[i]).abs().max().item<double>());
  EXPECT_GT(differ, 0.0);
  // The log's learning rate falls from lr at the first step to lr_min at the last.
  std::vector<double> lrs;
  std::ifstream log(dir_->file("avg-whole") + "/train_log.jsonl");
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j["type"] == "step") lrs.push_back(j["lr"].get<double>());
  }
  ASSERT_EQ(lrs.size(), 6u);
  const double lr = testing::ResumableTinyCctConfig(dir_->path().string(), "unused", 1).optim.lr;
  EXPECT_DOUBLE_EQ(lrs.front(), lr);
  EXPECT_NEAR(lrs.back(), lr / 10, 1e-12);
  for (std::size_t i = 1; i < lrs.size(); ++i) EXPECT_LT(lrs[i], lrs[i - 1]);
}

TEST_F(TrainerTest, ALargerBevGrowsTheWindowAndTheRandomTilesByItsContextAroundTheSameCentre) {
  TrainConfig c = TinyConfig(dir_->file("unused"));
  c.model.arch = "siamese";
  c.model.arch_options = nlohmann::json::object();
  c.model.bev_px = 40;
  c.augment.brightness = c.augment.contrast = c.augment.saturation = 0;  // the crop's pixels (to rounding)
  const int r = c.candidates.dense_radius_px, d = c.model.tile_px, p = 4;
  const TrainingData data = LoadTrainingData(c, r);
  const ExampleFactory factory(data, c);
  const Batch batch = factory.MakeBatch(0);
  ASSERT_FALSE(batch.examples.empty());
  for (const Example& ex : batch.examples) {
    EXPECT_EQ(ex.tile_px(), d);
    EXPECT_EQ(ex.lidar.size(-1), 40);
    ASSERT_TRUE(ex.context_window.defined());
    EXPECT_EQ(ex.window.size(-1), d + 2 * r);
    EXPECT_EQ(ex.context_window.size(-1), d + 2 * r + 2 * p);
    // The same place, turned and flipped alike: the grown window's centre is the window.
    EXPECT_TRUE(torch::allclose(ex.context_window.slice(1, p, p + d + 2 * r).slice(2, p, p + d + 2 * r), ex.window, 0, 1e-6));
    EXPECT_EQ(ex.random_tiles.size(-1), 40);
    EXPECT_EQ(ex.random_tile_centres().size(-1), d);
  }
  c.model.bev_px = 0;  // without context: no grown window, tiles of the tile's size
  const Example plain = ExampleFactory(data, c).MakeBatch(0).examples.front();
  EXPECT_FALSE(plain.context_window.defined());
  EXPECT_EQ(plain.random_tiles.size(-1), d);
}

TEST_F(TrainerTest, MaskOffMapKeepsBorderFramesAndMasksExactlyTheDenseTilesThatLeaveTheMap) {
  TrainConfig c = TinyConfig(dir_->file("unused"));
  const int r = 24;
  c.candidates.dense_radius_px = r;
  c.augment.brightness = c.augment.contrast = c.augment.saturation = 0;  // the crop's pixels (to rounding)
  const TrainingData whole_windows = LoadTrainingData(c, r);
  c.candidates.mask_off_map = true;
  const TrainingData data = LoadTrainingData(c, 0);
  ASSERT_GT(data.train.size(), whole_windows.train.size());
  const ExampleFactory factory(data, c);
  const int d = c.model.tile_px, window = d + 2 * r, side = 2 * r + 1;
  int checked = 0;
  std::mt19937_64 rng(7);
  for (const TrainFrame& frame : data.train) {
    const geo::SatelliteMap& map = *data.maps[static_cast<std::size_t>(frame.map_index)];
    if (map.TileFits(frame.cx, frame.cy, window) || checked >= 12) continue;
    Example ex;
    try {
      ex = factory.MakeExample(frame, rng);
    } catch (const Error&) {
      continue;  // a scan with no point above the sensor
    }
    ASSERT_TRUE(ex.dense_valid.defined());
    ASSERT_EQ(ex.dense_valid.size(0), side * side);
    // Which of the 8 joint transforms the example drew: the one that turns the plain crop into its window.
    const torch::Tensor plain = model::ImageToTensor(map.CropPadded(frame.cx, frame.cy, window));
    torch::Tensor on_map = torch::zeros({1, window, window});
    const int x0 = frame.cx - window / 2, y0 = frame.cy - window / 2;
    for (int y = 0; y < window; ++y)
      for (int x = 0; x < window; ++x)
        if (x0 + x >= 0 && x0 + x < map.width() && y0 + y >= 0 && y0 + y < map.height()) on_map[0][y][x] = 1.0f;
    std::optional<JointTransform> drawn;
    for (int k = 0; k < 4; ++k)
      for (const bool flip : {false, true})
        if (!drawn && torch::allclose(JointTransform{k, flip}.Apply(plain), ex.window, 0, 1e-6))
          drawn = JointTransform{k, flip};
    ASSERT_TRUE(drawn.has_value());
    const torch::Tensor turned = drawn->Apply(on_map);
    int invalid = 0;
    for (int i = 0; i < side * side; ++i) {
      const int x = i % side, y = i / side;  // the dense tile's top-left in the window
      const bool whole = turned.slice(1, y, y + d).slice(2, x, x + d).min().item<float>() > 0.5f;
      EXPECT_EQ(ex.dense_valid[i].item<bool>(), whole) << frame.scan_path << " tile " << i;
      invalid += !whole;
    }
    EXPECT_GT(invalid, 0);
    EXPECT_TRUE(ex.dense_valid[r * side + r].item<bool>());  // the truth is always a candidate
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

}  // namespace
}  // namespace ecml::train
