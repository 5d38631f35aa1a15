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
#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/sim/las_world.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/route_planner.h"
#include "ecml/sim/simulator.h"

namespace ecml::app {
namespace {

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
  cmd->add_option("--world", a->world, "raster:DIR | procedural:suburb|town|industrial|forest|desert");
  cmd->add_option("--from-las", a->from_las, "build a raster world from this airborne LAS (with --ortho); "
                  "its rasters go to OUT/world/ (or DIR of --world raster:DIR)")->check(CLI::ExistingFile);
  cmd->add_option("--ortho", a->ortho, "orthophoto GeoTIFF (projected CRS in metres) whose grid the LAS is rasterized on")
      ->check(CLI::ExistingFile);
  cmd->add_option("--dtm-window-m", a->dtm_window_m, "LAS ground: morphological opening window, metres")->capture_default_str();
  cmd->add_option("--frames", a->sim.frames, "frames per drive (0: only write the world)")->capture_default_str()->check(CLI::Range(0, 1000000));
  cmd->add_option("--drives", a->sim.drives, "number of drives (routes), OUT/drive_0000 ...")->capture_default_str()->check(CLI::Range(1, 10000));
  cmd->add_option("--seed", a->sim.seed, "seed of routes, sensor noise and timestamps (and of the procedural world)")->capture_default_str();
  cmd->add_option("--world-seed", a->world_seed, "seed of the procedural world if it should differ from --seed "
                  "(hold out whole worlds by seed)");
  cmd->add_option("--out", a->out, "output folder")->required();
  // Route.
  cmd->add_option("--spacing-m", a->sim.route.spacing_m, "route: metres between frames")->capture_default_str()->check(Positive());
  cmd->add_option("--speed-mps", a->sim.route.speed_mps, "route: vehicle speed, m/s (frame times = spacing / speed)")
      ->capture_default_str()
      ->check(Positive());
  cmd->add_option("--min-leg-m", a->sim.route.min_leg_m, "route: goals at least this far apart, metres")->capture_default_str();
  cmd->add_option("--roi", a->roi, "raster worlds: keep only xmin,ymin,xmax,ymax in CRS metres "
                  "(or px:col0,row0,col1,row1 in the files' pixels)");
  cmd->add_option("--exclude-roi", a->exclude_roi, "xmin,ymin,xmax,ymax in CRS metres that routes never enter "
                  "(e.g. a held-out test block); repeatable");
  cmd->add_option("--max-above-ground-m", a->drivable.max_above_ground_m,
                  "raster worlds: ground whose surface model is more than this above the ground model is an obstacle, metres")
      ->capture_default_str();
  cmd->add_option("--max-roughness-m", a->drivable.max_roughness_m,
                  "raster worlds: a surface-model step to a neighbouring cell above this is an obstacle, metres")
      ->capture_default_str();
  cmd->add_option("--no-return-window-m", a->drivable.no_return_window_m,
                  "raster worlds: a cell without lidar returns is water only when most of this window around it has none, metres (0: every such cell)")
      ->capture_default_str();
  cmd->add_option("--exclude-margin-m", a->exclude_margin_m, "grow each --exclude-roi by this many metres")->capture_default_str();
  // Sensor.
  auto& l = a->sim.lidar;
  cmd->add_option("--beams", l.beams, "lidar: number of beams")->capture_default_str()->check(CLI::Range(1, 512));
  cmd->add_option("--max-elevation-deg", l.max_elevation_deg, "lidar: top beam, degrees above the horizon")->capture_default_str();
  cmd->add_option("--min-elevation-deg", l.min_elevation_deg, "lidar: bottom beam, degrees (negative = below)")->capture_default_str();
  cmd->add_option("--azimuth-step-deg", l.azimuth_step_deg, "lidar: azimuth step, degrees")
      ->capture_default_str()
      ->check(Within(0.001, 90));
  cmd->add_option("--max-range-m", l.max_range_m, "lidar: maximum range, metres")->capture_default_str()->check(Positive());
  cmd->add_option("--min-range-m", l.min_range_m, "lidar: returns nearer than this are dropped (ego vehicle), metres")
      ->capture_default_str()
      ->check(Within(0));
  cmd->add_option("--range-noise-m", l.range_noise_m, "lidar: Gaussian range noise sigma, metres")
      ->capture_default_str()
      ->check(Within(0));
  cmd->add_option("--dropout", l.dropout, "lidar: probability a return is lost, 0..1")->capture_default_str()->check(Within(0, 1));  // 1 itself: the library refuses
  cmd->add_option("--sensor-height-m", a->sim.sensor_height_m, "lidar height above the ground model, metres")
      ->capture_default_str()
      ->check(Positive());
  sim::SensorRandomization& r = a->sim.randomize;
  cmd->add_flag("--randomize-sensor", r.enabled,
                "every frame draws its own sensor: beams, vertical field of view, azimuth step, mounting height, "
                "range noise, dropout and occluded sectors, uniformly within the --rand-* ranges (written to "
                "drive_NNNN/sensors.csv); the other lidar options stay fixed");
  cmd->add_option("--rand-min-beams", r.min_beams, "randomized sensor: fewest beams")->capture_default_str();
  cmd->add_option("--rand-max-beams", r.max_beams, "randomized sensor: most beams")->capture_default_str();
  cmd->add_option("--rand-min-height-m", r.min_height_m, "randomized sensor: lowest mounting, metres")->capture_default_str();
  cmd->add_option("--rand-max-height-m", r.max_height_m, "randomized sensor: highest mounting, metres")->capture_default_str();
  cmd->add_option("--rand-min-azimuth-step-deg", r.min_azimuth_step_deg, "randomized sensor: finest azimuth step, degrees")
      ->capture_default_str();
  cmd->add_option("--rand-max-azimuth-step-deg", r.max_azimuth_step_deg, "randomized sensor: coarsest azimuth step, degrees")
      ->capture_default_str();
  cmd->add_option("--rand-max-dropout", r.max_dropout, "randomized sensor: highest dropout, 0..1")->capture_default_str();
  cmd->add_option("--rand-max-occluders", r.max_occluders, "randomized sensor: most occluded sectors per scan")
      ->capture_default_str();

  // Procedural worlds.
  cmd->add_option("--map-size-m", a->map_size_m, "procedural: side of the square world, metres")
      ->capture_default_str()
      ->check(Within(100, 5000));
  cmd->add_option("--mpp", a->mpp, "procedural: metres per cell of the world's rasters")->capture_default_str()->check(Within(0.1, 5));
  cmd->add_option("--misregistration-m", a->nuisance.misregistration_m, "procedural: image shift against the surface model, up to metres")->capture_default_str();
  cmd->add_option("--building-lean", a->nuisance.building_lean_m_per_m, "procedural: image roof offset per metre of height (off-nadir view), m/m")->capture_default_str();
  cmd->add_option("--cloud-shadow", a->nuisance.cloud_shadow, "procedural: darkening of cloud shadows, 0..1 (0 = none)")->capture_default_str();
  cmd->add_option("--colour-shift", a->nuisance.colour_shift, "procedural: per-channel gain/offset jitter of the image, 0..1")->capture_default_str();
  cmd->add_option("--one-modality-cars", a->nuisance.one_modality_cars, "procedural: fraction of cars only in the image or only in the surface model")->capture_default_str();
  cmd->add_flag("--no-nuisance", a->no_nuisance, "procedural: image and surface model agree exactly (no shifts, lean, clouds, seasons)");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
