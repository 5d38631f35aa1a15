#pragma once
/// Training tests' data: a procedural world's rasters (DIR/map.tif, dsm.tif, ...) and drives
/// simulated in it with a cheap 16-beam lidar (DIR/drive_NNNN).
#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "ecml/model/model_file.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"
#include "ecml/train/train_config.h"
#include "testing.h"

namespace ecml::testing {

struct SimulatedDrives {
  sim::WorldKind kind = sim::WorldKind::kSuburb;
  std::uint64_t world_seed = 5;
  double size_m = 500.0;
  int frames = 60, drives = 2;
  std::uint64_t seed = 9;
  double spacing_m = 4.0, min_leg_m = 120.0;
};

inline void WriteSimulatedDrives(const std::string& dir, const SimulatedDrives& s) {
  sim::ProceduralOptions world_options;
  world_options.kind = s.kind;
  world_options.seed = s.world_seed;
  world_options.size_m = s.size_m;
  const sim::World world = sim::GenerateProceduralWorld(world_options);
  sim::WriteWorldRasters(world, dir, "map.tif");
  sim::SimulationOptions options;
  options.frames = s.frames;
  options.drives = s.drives;
  options.seed = s.seed;
  options.route.spacing_m = s.spacing_m;
  options.route.min_leg_m = s.min_leg_m;
  options.lidar.beams = 16;
  options.lidar.azimuth_step_deg = 0.8;
  options.lidar.max_range_m = 80.0;
  options.progress = false;
  sim::Simulator(options).Run(world, dir);
}

/// A tiny CCT on 32-px tiles with few candidates, on `drives` of DIR (WriteSimulatedDrives):
/// trains in about a minute on two cores.
inline train::TrainConfig TinyCctConfig(const std::string& dir, const std::vector<std::string>& drives,
                                        const std::string& out) {
  train::TrainConfig c;
  for (const auto& d : drives) c.data.sources.push_back({dir + "/" + d, dir + "/map.tif"});
  c.data.val_fraction = 0.2;
  c.data.max_val_frames = 12;
  c.model.tile_px = 32;
  c.model.arch_options = nlohmann::json::parse(R"({"embed_dim": 32, "conv_channels": 16, "num_layers": 1, "num_heads": 2})");
  c.model.norm_frames = 16;
  c.candidates.dense_radius_px = 6;
  c.candidates.random = 24;
  c.candidates.random_min_distance_px = 16;
  c.optim.lr = 1e-3;
  c.optim.score_chunk = 256;
  c.schedule.threads = 2;
  c.schedule.checkpoint_every = 1000;
  c.validation.map_px = 64;
  c.validation.heading_noise_deg = 5.0;
  c.out_dir = out;
  return c;
}

/// TinyCctConfig without validation, checkpointing every other step (the last two kept), for
/// `steps` steps on one thread: bitwise reproducible, for the resume and fault tests.
inline train::TrainConfig ResumableTinyCctConfig(const std::string& dir, const std::string& out, std::int64_t steps) {
  train::TrainConfig c = TinyCctConfig(dir, {"drive_0000", "drive_0001"}, out);
  c.data.val_fraction = 0;
  c.candidates.dense_radius_px = 3;
  c.candidates.random = 8;
  c.schedule.steps = steps;
  c.schedule.checkpoint_every = 2;
  c.schedule.keep_checkpoints = 2;
  // Bitwise equality needs a fixed reduction order: with several intra-op threads LibTorch's CPU
  // kernels may sum in another order from run to run (last-bit differences, resumed or not).
  c.schedule.threads = 1;
  return c;
}

/// Expects the model files `a` and `b` to hold bitwise equal weights (resumed against
/// uninterrupted runs).
inline void ExpectSameWeights(const std::string& a, const std::string& b) {
  const auto pa = model::LoadModelFile(a, torch::kCPU)->parameters();
  const auto pb = model::LoadModelFile(b, torch::kCPU)->parameters();
  ASSERT_EQ(pa.size(), pb.size()) << a << " against " << b;
  for (std::size_t i = 0; i < pa.size(); ++i) EXPECT_TRUE(torch::equal(pa[i], pb[i])) << a << " parameter " << i;
}

/// A suite whose tests share one folder of default simulated drives (dir_), made once per suite.
class SimulatedDrivesTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir();
    WriteSimulatedDrives(dir_->path().string(), {});
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static inline TempDir* dir_ = nullptr;
};

}  // namespace ecml::testing
