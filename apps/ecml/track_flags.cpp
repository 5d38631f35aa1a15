/// `ecml track`'s flags: the drive and its start, the filter, the models, the inputs.
#include "command.h"
#include "track_args.h"

namespace ecml::app {

void AddTrackFlags(CLI::App* cmd, TrackArgs* a) {
  track::TrackerOptions& t = a->tracker.filter;
  localize::LocalizerOptions& l = a->localizer;
  cmd->add_option("--drive", a->drive, "KITTI raw drive folder (velodyne_points/, oxts/)")->required()->check(CLI::ExistingDirectory);
  cmd->add_option("--map", a->map, "map raster (GeoTIFF or any GDAL raster)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--heading", a->heading_deg,
                  "compass heading at the start frame, degrees counter-clockwise from east; default: the start "
                  "frame's OXTS yaw")
      ->check(Within(-360, 360));
  cmd->add_flag("--heading-unknown", a->heading_unknown, "no heading at all: the cold start searches the full circle")
      ->excludes("--heading");
  cmd->add_option("--heading-tolerance", a->tracker.heading_tolerance_deg, "the compass prior ± this many degrees")
      ->capture_default_str()
      ->check(Within(0, 180));
  cmd->add_option("--start-frame", a->start_frame, "track from this frame of the drive")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--max-frames", a->max_frames, "track at most this many frames (0: to the end)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", a->out, "also write DIR/track.jsonl, DIR/track.geojson (georeferenced maps), DIR/track.png and DIR/summary.json "
                  "(with a truth: the errors from frame 10 on, the one-shot's beside them with --one-shot)");
  cmd->add_option("--particles", t.particles, "particles of the filter")->capture_default_str()->check(CLI::Range(10, 1000000));
  cmd->add_option("--temperature", t.temperature,
                  "temperature T of the measurement likelihood exp(-E/T) (1: the pooled models' own calibration)")
      ->capture_default_str()
      ->check(Positive());
  cmd->add_option("--noise-position-m", t.noise.position_m, "motion noise: metres per frame, along and across")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--noise-position-fraction", t.noise.position_fraction, "motion noise: share of the distance moved")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--noise-heading-deg", t.noise.heading_deg, "motion noise: degrees per frame")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--noise-heading-fraction", t.noise.heading_fraction, "motion noise: share of the turn")->capture_default_str()->check(CLI::NonNegativeNumber);
  cmd->add_option("--global-views", a->tracker.global_views,
                  "the global searches that seed the belief (cold start, relocalisation) use the first N of the models' "
                  "pooled views (0: all; -1: as many as --global-budget allows, at least one: coarse on a large map, "
                  "since the frames after weigh every mode with all of them)")
      ->capture_default_str()
      ->check(CLI::Range(-1, 1000));
  cmd->add_option("--global-budget", a->tracker.global_budget,
                  "poses times views a global search may score with --global-views -1")
      ->capture_default_str()
      ->check(Positive());
  cmd->add_option("--max-modes", t.max_modes, "modes of the belief weighed apart at most (the heaviest; the others dropped)")
      ->capture_default_str()
      ->check(CLI::Range(1, 10000));
  cmd->add_option("--min-support-px", t.min_support_px,
                  "once converged, each frame scores the positions within this many pixels of the mode (at least; "
                  "more when its particles spread wider)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--min-support-deg", t.min_support_deg,
                  "... and the headings within this many degrees of the mode's (at least)")
      ->capture_default_str()
      ->check(CLI::Range(0, 180));
  cmd->add_option("--support-heading-quantile", t.support_heading_quantile,
                  "a mode's headings span this weighted quantile of its particles' distance from its heading "
                  "(1: all of them)")
      ->capture_default_str()
      ->check(CLI::Range(0.5, 1.0));
  cmd->add_option("--support-heading-quantile-converged", a->tracker.converged_support_heading_quantile,
                  "once converged, --support-heading-quantile is this instead")->capture_default_str()->check(CLI::Range(0.5, 1.0));
  cmd->add_option("--support-heading-step", a->tracker.support_heading_step,
                  "once converged, score every N-th heading of a support, those between interpolated (1: all)")
      ->capture_default_str()->check(CLI::Range(1, 10));
  cmd->add_option("--seed", t.seed, "seed of the filter's noise and resampling")->capture_default_str();
  cmd->add_flag("--one-shot", a->tracker.one_shot,
                "also localize each frame on its own (at the dead-reckoned compass ± --heading-tolerance) and report "
                "its one_shot_error_m beside error_m (the cost of one search a frame)");
  cmd->add_option("--model", l.model,
                  "dense model file (.ecml, siamese or rsl); default: the shipped pair models/siamese.ecml and "
                  "models/siamese-context96-v2.ecml at two views each");
  cmd->add_option("--ensemble-with", l.ensemble_with, "dense models pooled with --model (repeatable; folders: their .ecml files)")
      ->check(CLI::ExistingPath);
  cmd->add_option("--test-time-turns", l.test_time_turns, "views per model: 1, 2 or 4 quarter turns (0: the default's)")
      ->capture_default_str()
      ->check(CLI::IsMember({0, 1, 2, 4}));
  cmd->add_option("--threads", l.threads, "CPU threads for the models (0: LibTorch's default)")->capture_default_str();
  EnumNamesOf(cmd->add_option("--precision", l.precision, "auto, fp32 or bf16"), l.precision);
  cmd->add_option("--mount-height-m", l.mount_height_m, "BEV: points this high above the scan's fitted ground plane (default: each model's)")
      ->check(CLI::Range(0.0, 10.0));
  cmd->add_flag("--map-standardize", l.map_standardize, "dense models normalise the map by its own colour statistics");
  cmd->add_option("--map-mpp", l.map_mpp, "metres per pixel of a map without georeference (plain image)");
  cmd->add_option("--max-map-pixels", l.max_map_pixels, "refuse a map whose working grid would have more pixels than this")
      ->capture_default_str()
      ->check(Within(1, 1e12));
  cmd->add_flag("--no-progress", a->no_progress, "no progress bars on stderr");
  a->command = cmd;
  NameFields(cmd, {{"source_mpp", "--map-mpp"},
                   {"max_pixels", "--max-map-pixels"},
                   {"model", "--model"},
                   {"ensemble_with", "--ensemble-with"},
                   {"particles", "--particles"},
                   {"temperature", "--temperature"}});
  Group(cmd, "Filter", {"--particles", "--temperature", "--noise-position-m", "--noise-position-fraction",
                        "--noise-heading-deg", "--noise-heading-fraction", "--global-views", "--global-budget",
                        "--max-modes", "--min-support-px", "--min-support-deg", "--support-heading-quantile", "--support-heading-quantile-converged", "--support-heading-step", "--seed"});
  Group(cmd, "Models", {"--model", "--ensemble-with", "--test-time-turns", "--threads", "--precision",
                        "--mount-height-m", "--map-standardize"});
  Group(cmd, "Inputs", {"--map-mpp", "--max-map-pixels"});
}

}  // namespace ecml::app
