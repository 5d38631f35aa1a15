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
#include "track_args.h"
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
  AddTrackFlags(cmd, a);
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
