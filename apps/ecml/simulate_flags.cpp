/// `ecml simulate`'s flags: the world, the drives and their sensor, the nuisances of procedural
/// worlds, the output.
#include "command.h"
#include "simulate_args.h"

namespace ecml::app {

void AddSimulateFlags(CLI::App* cmd, SimulateArgs* a) {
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
}

}  // namespace ecml::app
