/// Hard negatives mined from the model's own energy surface: the peak picking on hand-made
/// scores, the sampler's draw from a frame's pool, the checkpoint form, and a real training run
/// that mines, keeps its negatives in its checkpoints and resumes exactly.
#include "ecml/train/hard_negatives.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <set>

#include "ecml/geo/satellite_map.h"
#include "ecml/model/image_tensor.h"
#include "ecml/model/model_file.h"
#include "ecml/train/checkpoint.h"
#include "ecml/train/trainer.h"
#include "simulated_drives.h"
#include "testing.h"

namespace ecml::train {
namespace {
namespace fs = std::filesystem;

int Chebyshev(const CandidateSet::Centre& a, int x, int y) { return std::max(std::abs(a.cx - x), std::abs(a.cy - y)); }

TEST(PeakCentres, BestSeparatedPeaksAwayFromTheTruthBestFirst) {
  // 20 x 20 top-left positions of 8-px tiles (centre = index + 4); the truth's tile is centred at
  // (14, 14), i.e. index (10, 10), where the highest score is.
  torch::Tensor s = torch::zeros({20, 20});
  s[10][10] = 10.0;  // the truth
  s[11][12] = 9.0;   // 2 px from the truth: inside its neighbourhood (min distance 3)
  s[4][3] = 5.0;     // centre (7, 8)
  s[4][4] = 4.9;     // its neighbour (8, 8): suppressed by a separation of 3
  s[2][15] = 3.0;    // centre (19, 6)
  const auto peaks = PeakCentres(s, 8, 14, 14, 3, 3, 2);
  ASSERT_EQ(peaks.size(), 2u);
  EXPECT_EQ(peaks[0].cx, 7);
  EXPECT_EQ(peaks[0].cy, 8);
  EXPECT_EQ(peaks[1].cx, 19);
  EXPECT_EQ(peaks[1].cy, 6);
  // Without separation the neighbour comes second.
  const auto close = PeakCentres(s, 8, 14, 14, 3, 0, 2);
  ASSERT_EQ(close.size(), 2u);
  EXPECT_EQ(close[1].cx, 8);
  EXPECT_EQ(close[1].cy, 8);
  // Asking for more than there is: every position outside the truth's 5 x 5 block, once.
  const auto all = PeakCentres(s, 8, 14, 14, 3, 0, 1000);
  EXPECT_EQ(all.size(), 400u - 25u);
  std::set<std::pair<int, int>> distinct;
  for (const auto& p : all) {
    EXPECT_GE(Chebyshev(p, 14, 14), 3);
    distinct.insert({p.cx, p.cy});
  }
  EXPECT_EQ(distinct.size(), all.size());
  // With separation every pair of peaks is at least that far apart.
  const auto spread = PeakCentres(torch::rand({40, 40}), 8, 24, 24, 5, 6, 1000);
  EXPECT_GT(spread.size(), 10u);
  for (std::size_t i = 0; i < spread.size(); ++i)
    for (std::size_t j = 0; j < i; ++j) EXPECT_GE(Chebyshev(spread[i], spread[j].cx, spread[j].cy), 6);
}

TEST(MinedNegatives, RoundTripAndBadFormsNameTheirSource) {
  MinedNegatives m;
  m.step = 40;
  m.per_frame = {{{10, 12}, {30, 31}}, {}, {{5, 6}}};
  const MinedNegatives back = MinedNegatives::FromJson(m.ToJson(), 3, "ckpt");
  EXPECT_EQ(back.step, 40);
  ASSERT_EQ(back.per_frame.size(), 3u);
  EXPECT_EQ(back.per_frame[0].size(), 2u);
  EXPECT_EQ(back.per_frame[0][1].cx, 30);
  EXPECT_EQ(back.per_frame[0][1].cy, 31);
  EXPECT_TRUE(back.per_frame[1].empty());
  EXPECT_EQ(back.per_frame[2][0].cy, 6);
  const auto fails = [](const nlohmann::json& j, std::size_t frames, const std::string& expected) {
    try {
      MinedNegatives::FromJson(j, frames, "some.ckpt");
      ADD_FAILURE() << "no error for " << j.dump();
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("some.ckpt"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(expected), std::string::npos) << e.what();
    }
  };
  fails(m.ToJson(), 4, "for 3 training frames, this run has 4");
  fails(nlohmann::json::array(), 3, "expected");
  fails({{"step", 1}, {"frames", {{1, 2, 3}}}}, 1, "pairs");
  fails({{"step", 1}, {"frames", {{1.5, 2}}}}, 1, "non-integer");
  fails({{"step", -2}, {"frames", nlohmann::json::array()}}, 0, "negative");
}

TEST(CandidateSamplerMined, DrawsTheFramesPoolWithoutReplacementElseUniformTiles) {
  const geo::SatelliteMap map = geo::SatelliteMap::FromImage(Image(3, 200, 200), 1.0, geo::GeoTransform{}, "");
  CandidateOptions o;
  o.tile_px = 16;
  o.dense_radius_px = 2;
  o.random = 2;
  o.random_min_distance_px = 20;
  o.mined = 5;
  const CandidateSampler sampler(o);
  std::mt19937_64 rng(3);
  // Three far centres and one too near the truth (100, 100), which is dropped.
  const std::vector<CandidateSet::Centre> pool = {{20, 30}, {150, 40}, {60, 170}, {105, 95}};
  const CandidateSet set = sampler.Sample(map, 100, 100, rng, nullptr, &pool);
  ASSERT_EQ(set.random.size(), 7u);
  std::multiset<std::pair<int, int>> drawn;
  for (std::size_t i = 2; i < 7; ++i) drawn.insert({set.random[i].cx, set.random[i].cy});
  // A shuffled pass over the three far ones, then two more from a second pass.
  for (const auto& c : std::vector<std::pair<int, int>>{{20, 30}, {150, 40}, {60, 170}})
    EXPECT_GE(drawn.count(c), 1u) << c.first << ", " << c.second;
  EXPECT_EQ(drawn.count({105, 95}), 0u);
  std::set<std::pair<int, int>> first_pass;
  for (std::size_t i = 2; i < 5; ++i) first_pass.insert({set.random[i].cx, set.random[i].cy});
  EXPECT_EQ(first_pass.size(), 3u);
  // No pool (before the first mining pass) or none far enough: as many uniform tiles, all far.
  for (const std::vector<CandidateSet::Centre>* p :
       {static_cast<const std::vector<CandidateSet::Centre>*>(nullptr), &pool}) {
    const std::vector<CandidateSet::Centre> near = {{101, 100}};
    const CandidateSet u = sampler.Sample(map, 100, 100, rng, nullptr, p ? &near : nullptr);
    ASSERT_EQ(u.random.size(), 7u);
    for (const auto& c : u.random) EXPECT_GE(Chebyshev(c, 100, 100), 20);
  }
}

class HardNegativeTraining : public testing::SimulatedDrivesTest {
 protected:
  /// A tiny dense siamese on one thread (bitwise reproducible) that mines 4 negatives per
  /// frame from a pool of 6 every 4 steps.
  static TrainConfig Config(const std::string& out, std::int64_t steps) {
    TrainConfig c = testing::ResumableTinyCctConfig(dir_->path().string(), out, steps);
    c.model.arch = "siamese";
    c.model.arch_options = nlohmann::json::parse(R"({"hidden": 16, "embed": 8, "layers": 3})");
    c.optim.loss = Loss::kCe;
    c.candidates.dense_radius_px = 8;
    c.candidates.random = 2;
    c.candidates.mined = 4;
    c.candidates.mine_every = 4;
    c.candidates.mine_pool = 6;
    c.candidates.mine_separation_px = 4;
    return c;
  }
  static TrainSummary Run(const TrainConfig& c, bool resume) {
    TrainRunOptions o;
    o.resume = resume;
    o.progress = false;
    o.final_validation = false;
    return Train(c, o);
  }
};

TEST_F(HardNegativeTraining, MinesEveryPeriodKeepsTheNegativesInCheckpointsAndResumesExactly) {
  const TrainConfig whole = Config(dir_->file("whole"), 10);
  Run(whole, false);
  // Mining passes at steps 0, 4 and 8, each logged.
  std::vector<std::int64_t> mined_at;
  std::ifstream log(fs::path(whole.out_dir) / "train_log.jsonl");
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j["type"] == "mined") mined_at.push_back(j["step"].get<std::int64_t>());
  }
  EXPECT_EQ(mined_at, (std::vector<std::int64_t>{0, 4, 8}));
  // The last checkpoint carries the step-8 negatives: a pool per frame, far from its truth and
  // separated, and they are the peaks of the model's own dense scores.
  const LoadedCheckpoint ckpt = LoadCheckpoint(LatestCheckpoint(whole.out_dir));
  ASSERT_TRUE(ckpt.state.extra.contains("mined"));
  const TrainingData data = LoadTrainingData(whole, whole.candidates.dense_radius_px);  // the trainer's frames
  const MinedNegatives m = MinedNegatives::FromJson(ckpt.state.extra["mined"], data.train.size(), "ckpt");
  EXPECT_EQ(m.step, 8);
  std::size_t with_pool = 0;
  for (std::size_t f = 0; f < data.train.size(); ++f) {
    with_pool += m.per_frame[f].size() == 6u;
    for (const auto& c : m.per_frame[f]) EXPECT_GE(Chebyshev(c, data.train[f].cx, data.train[f].cy), 9);
    for (std::size_t i = 0; i < m.per_frame[f].size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        EXPECT_GE(Chebyshev(m.per_frame[f][i], m.per_frame[f][j].cx, m.per_frame[f][j].cy), 4);
  }
  EXPECT_GT(with_pool, data.train.size() * 9 / 10);
  // Split at step 6 (inside the second period): the resumed run draws the checkpoint's
  // negatives, mines at step 8 like the whole run, and ends with the same weights.
  Run(Config(dir_->file("split"), 6), false);
  const TrainSummary resumed = Run(Config(dir_->file("split"), 10), true);
  EXPECT_EQ(resumed.start_step, 6);
  testing::ExpectSameWeights(dir_->file("whole") + "/model.ecml", dir_->file("split") + "/model.ecml");
}

TEST_F(HardNegativeTraining, MinedPeaksAreTheModelsBestFarPositions) {
  TrainConfig c = Config(dir_->file("peaks"), 4);
  Run(c, false);
  auto net = model::LoadModelFile(c.out_dir + "/model.ecml", torch::kCPU);
  const TrainingData data = LoadTrainingData(c, c.candidates.dense_radius_px);
  const MinedNegatives m = MineHardNegatives(*net, data, c, 4, false);
  // Frame 0's first peak scores at least as high as every position at least 9 px from its truth.
  const TrainFrame& f = data.train[0];
  ASSERT_FALSE(m.per_frame[0].empty());
  torch::NoGradGuard no_grad;
  net->train(false);
  const bev::BevRenderer renderer(BevOptionsFromConfig(c));
  const torch::Tensor lidar = model::ImageToTensor(RenderFrameBev(f, renderer, 0.0));
  const torch::Tensor features = net->MapFeatures(model::ImageToTensor(data.maps[f.map_index]->rgb()));
  const torch::Tensor s = net->ScoreAllPositions(lidar.unsqueeze(0), features)[0];
  const int half = c.model.tile_px / 2;
  const auto& top = m.per_frame[0][0];
  const float at_top = s[top.cy - half][top.cx - half].item<float>();
  const torch::Tensor cx = torch::arange(s.size(1)).view({1, -1}) + half - f.cx;
  const torch::Tensor cy = torch::arange(s.size(0)).view({-1, 1}) + half - f.cy;
  const torch::Tensor far = torch::maximum(cx.abs(), cy.abs()) >= 9;
  EXPECT_FLOAT_EQ(at_top, s.masked_select(far).max().item<float>());
  // A model that is not dense cannot mine (the config refuses it too).
  TrainConfig cct = testing::ResumableTinyCctConfig(dir_->path().string(), dir_->file("cct"), 1);
  cct.candidates.mined = 2;
  try {
    ValidateTrainConfig(cct);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("candidates.mined"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace ecml::train
