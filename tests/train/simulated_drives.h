#pragma once
/// Training tests' data: a procedural world's rasters (DIR/map.tif, dsm.tif, ...) and drives
/// simulated in it with a cheap 16-beam lidar (DIR/drive_NNNN).
#include <cstdint>
#include <string>

#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"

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

}  // namespace ecml::testing
