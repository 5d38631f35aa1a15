/// `ecml track`: localize a vehicle along a whole KITTI raw drive, fusing its scans with its
/// odometry in a particle filter (track/drive_tracker.h); one JSON line per frame, and with --out
/// the same lines, a GeoJSON track and a picture of it over the map.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "ecml/core/atomic_file.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/core/progress.h"
#include "ecml/io/image_io.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/localize/localizer.h"
#include "ecml/track/drive_tracker.h"

namespace ecml::app {
namespace {

struct TrackArgs {
  const CLI::App* command = nullptr;
  localize::LocalizerOptions localizer;
  track::DriveTrackerOptions tracker;
  std::string drive, map, out;
  std::optional<double> heading_deg;
  bool heading_unknown = false, no_progress = false;
  int start_frame = 0, max_frames = 0;
};

void Run(TrackArgs& a) {
  const io::KittiDrive drive = io::ReadKittiDrive(a.drive);
  if (a.start_frame >= static_cast<int>(drive.frames.size()))
    Fail("--start-frame ", a.start_frame, ": drive ", a.drive, " has ", drive.frames.size(), " frames");
  a.localizer.progress = !a.no_progress;
  localize::Localizer localizer(a.localizer);
  const geo::SatelliteMap& map = localizer.Map(a.map);
  // The compass at the start: --heading, or the start frame's OXTS yaw (its IMU's heading); none
  // with --heading-unknown (the full circle).
  search::HeadingRange& headings = a.tracker.filter.initial_headings;
  headings.tolerance_deg = a.tracker.heading_tolerance_deg;
  if (!a.heading_unknown) headings.prior_deg = a.heading_deg.value_or(RadToDeg(drive.frames[a.start_frame].oxts.yaw));
  track::DriveTracker tracker(localizer, map, a.tracker);
  std::size_t end = drive.frames.size();
  if (a.max_frames > 0) end = std::min(end, static_cast<std::size_t>(a.start_frame + a.max_frames));
  std::optional<std::string> jsonl_text;
  if (!a.out.empty()) {
    std::filesystem::create_directories(a.out);
    jsonl_text = std::string();
  }
  std::vector<track::TrackedFrame> frames;
  ProgressBar bar("track", end - a.start_frame, "frames", !a.no_progress);
  for (std::size_t i = a.start_frame; i < end; ++i) {
    track::TrackedFrame f = tracker.Step(drive.frames[i]);
    f.index = i;
    const std::string line = track::FrameJson(f, map).dump();
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
    if (jsonl_text) *jsonl_text += line + "\n";
    bar.Advance(1, f.error_m ? "error " + std::to_string(*f.error_m) + " m" : "");
    frames.push_back(std::move(f));
  }
  bar.Finish();
  const nlohmann::json summary = track::TrackSummary(frames, map.mpp());
  if (summary["tracked"].is_object()) {
    const nlohmann::json& t = summary["tracked"];
    std::fprintf(stderr, "track: frames 10+: %.2f px mean, %.0f%% within 5 px", t["mean_px"].get<double>(),
                 100 * t["within_5px"].get<double>());
    if (summary.contains("one_shot"))
      std::fprintf(stderr, "; one-shot on the same frames %.2f px, %.0f%% within 5 px",
                   summary["one_shot"]["mean_px"].get<double>(), 100 * summary["one_shot"]["within_5px"].get<double>());
    std::fprintf(stderr, "\n");
  }
  if (!a.out.empty()) {
    WriteFileAtomic((std::filesystem::path(a.out) / "summary.json").string(), summary.dump(2) + "\n");
    const std::filesystem::path out(a.out);
    WriteFileAtomic((out / "track.jsonl").string(), *jsonl_text);
    if (map.georeferenced())
      WriteFileAtomic((out / "track.geojson").string(), track::TrackGeoJson(frames, map).dump(1) + "\n");
    io::WriteImage((out / "track.png").string(), track::TrackFigure(frames, map));
  }
}

void Setup(CLI::App& root) {
  auto* a = new TrackArgs;  // lives as long as the CLI
  CLI::App* cmd = root.add_subcommand(
      "track",
      "localize along a KITTI raw drive: a particle filter over (x, y, heading) moved by the drive's odometry "
      "(each OXTS record's forward and left velocity and yaw rate; its latitude and longitude are never used but "
      "for error_m) and weighed by the dense models' Boltzmann distribution exp(-E/T) over poses; the first "
      "frame's one-shot posterior over the whole map seeds it, a lost belief (its scans stop agreeing) is "
      "seeded again by a global search, and once converged only the belief's support is scored. One JSON line "
      "per frame: the fields of ecml localize --json for the belief's estimate, and its `belief`");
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
                        "--max-modes", "--min-support-px", "--min-support-deg", "--support-heading-quantile", "--support-heading-step", "--seed"});
  Group(cmd, "Models", {"--model", "--ensemble-with", "--test-time-turns", "--threads", "--precision",
                        "--mount-height-m", "--map-standardize"});
  Group(cmd, "Inputs", {"--map-mpp", "--max-map-pixels"});
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
