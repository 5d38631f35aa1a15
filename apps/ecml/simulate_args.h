#pragma once
/// `ecml simulate`'s arguments, and the flags that bind to them (simulate_flags.cpp).
#include <CLI/CLI.hpp>

#include <string>
#include <vector>

#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"

namespace ecml::app {

/// What `ecml simulate` was asked: the world, its nuisances, the sensor, the routes, the output.
struct SimulateArgs {
  std::string world, from_las, ortho, out, roi;
  std::vector<std::string> exclude_roi;
  double exclude_margin_m = 0;
  long long world_seed = -1;
  double map_size_m = 1000, mpp = 0.5, dtm_window_m = 40;
  bool no_nuisance = false, quiet = false;
  sim::NuisanceOptions nuisance;
  sim::SimulationOptions sim;
  sim::DrivableOptions drivable;  ///< raster worlds: how drivable ground is recognised
};

/// Registers every flag of `ecml simulate` on `cmd`, bound to `a`.
void AddSimulateFlags(CLI::App* cmd, SimulateArgs* a);

}  // namespace ecml::app
