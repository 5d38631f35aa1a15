/// `ecml simulate`: KITTI-format drives ray cast in procedural worlds or real surface models,
/// written with the world's satellite map (OUT/map.tif) and surface model beside them.
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "command.h"
#include "simulate_args.h"
#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/sim/las_world.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/route_planner.h"
#include "ecml/sim/simulator.h"

namespace ecml::app {
namespace {


/// "a,b,c,d" (optionally prefixed "px:") -> four numbers.
std::array<double, 4> ParseBox(const std::string& text, const char* flag, bool* pixels) {
  std::string body = text;
  if (pixels) *pixels = body.rfind("px:", 0) == 0;
  if (body.rfind("px:", 0) == 0) body = body.substr(3);
  std::array<double, 4> v{};
  std::stringstream in(body);
  std::string item;
  int n = 0;
  while (std::getline(in, item, ',')) {
    if (n >= 4) Fail(flag, " '", text, "': expected four numbers xmin,ymin,xmax,ymax");
    try {
      std::size_t used = 0;
      v[static_cast<std::size_t>(n)] = std::stod(item, &used);
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      Fail(flag, " '", text, "': '", item, "' is not a number");
    }
    ++n;
  }
  if (n != 4) Fail(flag, " '", text, "': expected four numbers xmin,ymin,xmax,ymax");
  if (v[0] >= v[2] || v[1] >= v[3]) Fail(flag, " '", text, "': needs xmin < xmax and ymin < ymax");
  return v;
}

sim::World MakeWorld(const SimulateArgs& a) {
  namespace fs = std::filesystem;
  if (!a.from_las.empty() || !a.ortho.empty()) {
    if (a.from_las.empty() || a.ortho.empty()) Fail("--from-las and --ortho go together");
    sim::LasRasterOptions las;
    las.dtm_window_m = a.dtm_window_m;
    sim::World built = sim::BuildWorldFromLas(a.from_las, a.ortho, las);
    std::string dir = (fs::path(a.out) / "world").string();
    if (a.world.rfind("raster:", 0) == 0) dir = a.world.substr(7);
    else if (!a.world.empty()) Fail("--world with --from-las must be raster:DIR (where the rasters go), got '", a.world, "'");
    sim::WriteWorldRasters(built, dir, "ortho.tif");
    std::printf("world: %s + %s -> %s (%d x %d cells at %.2f m)\n", a.from_las.c_str(), a.ortho.c_str(), dir.c_str(),
                built.width(), built.height(), built.mpp);
    sim::RasterWorldOptions options;
    options.drivable = a.drivable;
    if (!a.roi.empty()) options.roi = ParseBox(a.roi, "--roi", &options.roi_in_pixels);
    return sim::LoadRasterWorld(dir, options);
  }
  if (a.world.rfind("raster:", 0) == 0) {
    sim::RasterWorldOptions options;
    options.drivable = a.drivable;
    if (!a.roi.empty()) options.roi = ParseBox(a.roi, "--roi", &options.roi_in_pixels);
    return sim::LoadRasterWorld(a.world.substr(7), options);
  }
  if (a.world.rfind("procedural:", 0) == 0) {
    if (!a.roi.empty()) Fail("--roi applies to raster worlds; size procedural worlds with --map-size-m");
    sim::ProceduralOptions options;
    options.kind = sim::ParseWorldKind(a.world.substr(11));
    options.seed = a.world_seed >= 0 ? static_cast<std::uint64_t>(a.world_seed) : a.sim.seed;
    options.size_m = a.map_size_m;
    options.mpp = a.mpp;
    options.nuisance = a.nuisance;
    if (a.no_nuisance) {
      options.nuisance = {};
      options.nuisance.misregistration_m = options.nuisance.colour_shift = options.nuisance.one_modality_cars = 0;
      options.nuisance.building_lean_m_per_m = options.nuisance.cloud_shadow = 0;
      options.nuisance.season = false;
    }
    return sim::GenerateProceduralWorld(options);
  }
  Fail("--world '", a.world, "': expected raster:DIR or procedural:suburb|town|industrial|forest|desert");
}

void Run(SimulateArgs a) {
  namespace fs = std::filesystem;
  if (a.world.empty() && a.from_las.empty()) Fail("--world (or --from-las with --ortho) is required");
  a.sim.progress = !a.quiet;
  if (a.sim.frames > 0) sim::Simulator{a.sim};  // bad route/sensor options fail before the world is built
  sim::World world = MakeWorld(a);
  for (const std::string& box : a.exclude_roi) {
    const auto b = ParseBox(box, "--exclude-roi", nullptr);
    sim::ExcludeRegion(world, b[0], b[1], b[2], b[3], a.exclude_margin_m);
  }
  fs::create_directories(a.out);
  sim::WriteWorldRasters(world, a.out, "map.tif");
  std::printf("world: %s, %d x %d cells at %.2f m, CRS %s -> %s/map.tif, dsm.tif, dtm.tif\n", world.name.c_str(),
              world.width(), world.height(), world.mpp, world.crs_wkt.size() < 24 ? world.crs_wkt.c_str() : "(WKT)",
              a.out.c_str());
  nlohmann::json summary = {{"world", world.name}, {"crs", world.crs_wkt}, {"mpp", world.mpp},
                            {"geotransform", world.transform.gt}, {"seed", a.sim.seed},
                            {"frames_per_drive", a.sim.frames}, {"spacing_m", a.sim.route.spacing_m},
                            {"lidar", {{"beams", a.sim.lidar.beams}, {"azimuth_step_deg", a.sim.lidar.azimuth_step_deg},
                                       {"max_range_m", a.sim.lidar.max_range_m}, {"sensor_height_m", a.sim.sensor_height_m}}}};
  if (a.sim.randomize.enabled) {
    const sim::SensorRandomization& r = a.sim.randomize;
    summary["lidar"]["randomized"] = {{"beams", {r.min_beams, r.max_beams}}, {"top_deg", {r.min_top_deg, r.max_top_deg}},
                                      {"bottom_deg", {r.min_bottom_deg, r.max_bottom_deg}},
                                      {"azimuth_step_deg", {r.min_azimuth_step_deg, r.max_azimuth_step_deg}},
                                      {"height_m", {r.min_height_m, r.max_height_m}},
                                      {"max_range_noise_m", r.max_range_noise_m}, {"max_dropout", r.max_dropout},
                                      {"max_occluders", r.max_occluders}};
  }
  const sim::DrivablePieces pieces = sim::RoutePlanner(a.sim.route).Pieces(world);
  std::printf("drivable ground: %.1f%% of the world in %d pieces, the largest %.0f m2; %d big enough for a route\n",
              100.0 * pieces.drivable_share, pieces.pieces, pieces.largest_m2, pieces.route_pieces);
  summary["drivable"] = {{"share", pieces.drivable_share}, {"pieces", pieces.pieces},
                         {"largest_m2", pieces.largest_m2}, {"route_pieces", pieces.route_pieces}};
  summary["drives"] = nlohmann::json::array();
  if (a.sim.frames > 0) {
    const sim::Simulator simulator(a.sim);
    const auto drives = simulator.Run(world, a.out);
    double seconds = 0;
    std::size_t frames = 0, points = 0;
    for (const auto& d : drives) {
      seconds += d.scan_seconds, frames += static_cast<std::size_t>(d.frames), points += d.points;
      summary["drives"].push_back({{"dir", fs::path(d.dir).filename().string()}, {"frames", d.frames}, {"points", d.points}});
    }
    std::printf("%zu drives, %zu frames, %.0f points/scan, ray casting %.1f scans/s -> %s/drive_NNNN\n", drives.size(),
                frames, frames ? static_cast<double>(points) / frames : 0.0, seconds > 0 ? frames / seconds : 0.0,
                a.out.c_str());
  }
  WriteFileAtomic((fs::path(a.out) / "simulation.json").string(), summary.dump(2) + "\n");
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<SimulateArgs>();
  CLI::App* cmd = root.add_subcommand(
      "simulate",
      "Simulate KITTI raw drives (velodyne_points + oxts) in a world, and write the world's satellite map "
      "(OUT/map.tif) and surface model (dsm.tif, dtm.tif) beside them.\n"
      "World kinds: raster:DIR (a folder of co-registered GeoTIFFs: ortho.tif or map.tif, dsm.tif, dtm.tif, "
      "optional intensity.tif, density.tif) or procedural:suburb|town|industrial|forest|desert (desert = off-road).");
  AddSimulateFlags(cmd, a.get());
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
