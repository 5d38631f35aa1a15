#include "bench_track.h"

#include <algorithm>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/core/cpu.h"
#include "ecml/core/error.h"
#include "ecml/core/pose.h"
#include "ecml/sim/procedural_world.h"
#include "ecml/sim/raster_world.h"
#include "ecml/sim/simulator.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/localize/localizer.h"
#include "ecml/track/drive_tracker.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}


struct BenchRow {
  std::string place, heading;
  int map_px = 0;
  double cold_s = 0, converged_s = 0, median_error_m = 0;
  std::size_t converged_frames = 0;
};

/// Tracks the first `frames` of `drive_dir` on `map_path` from a cold start.
BenchRow TrackOnce(localize::Localizer& localizer, const std::string& drive_dir, const std::string& map_path,
                   int frames, bool unknown, bool progress) {
  const io::KittiDrive drive = io::ReadKittiDrive(drive_dir);
  if (drive.frames.empty()) Fail("drive ", drive_dir, ": no frames");
  const geo::SatelliteMap& map = localizer.Map(map_path);
  if (!map.georeferenced()) Fail("--track: map ", map_path, " has no georeference (the bench needs the drive's truth)");
  track::DriveTrackerOptions options;
  if (!unknown) options.filter.initial_headings.prior_deg = RadToDeg(drive.frames.front().oxts.yaw);
  track::DriveTracker tracker(localizer, map, options);
  BenchRow row;
  row.map_px = std::max(map.width(), map.height());
  row.heading = unknown ? "unknown" : "compass +-10 deg";
  std::vector<double> converged, errors;
  const int n = std::min<int>(frames, static_cast<int>(drive.frames.size()));
  for (int i = 0; i < n; ++i) {
    const track::TrackedFrame f = tracker.Step(drive.frames[i]);
    if (i == 0) row.cold_s = f.seconds;
    // Converged frames: those that weighed one mode's support, no global search.
    if (f.belief.converged && f.belief.modes.size() == 1 && !f.belief.global_search) converged.push_back(f.seconds);
    if (i >= 5 && f.error_m) errors.push_back(*f.error_m);
    if (progress) std::fprintf(stderr, "\rtrack bench: %d px, frame %d/%d ", row.map_px, i + 1, n);
  }
  if (progress) std::fprintf(stderr, "\n");
  row.converged_frames = converged.size();
  row.converged_s = Median(converged);
  row.median_error_m = Median(errors);
  return row;
}

}  // namespace

void RunTrackBench(const TrackBenchArgs& a) {
  if (a.drive.empty() != a.map.empty()) Fail("--drive and --map go together");
  if (a.frames < 6) Fail("--track-frames must be >= 6, got ", a.frames);
  localize::LocalizerOptions lo;
  lo.threads = a.threads;
  lo.test_time_turns = a.test_time_turns;
  lo.progress = false;
  localize::Localizer localizer(lo);
  const fs::path tmp = fs::temp_directory_path() / ("ecml-bench-track-" + std::to_string(::getpid()));
  std::vector<BenchRow> rows;
  for (const int side : a.map_px) {
    if (side < 128) Fail("--track-map-px: ", side, " is below 128");
    // A procedural suburb of that side at the models' resolution, and one drive through it.
    sim::ProceduralOptions world_options;
    world_options.seed = a.seed;
    world_options.size_m = side * localizer.mpp();
    world_options.mpp = side > 1000 ? 1.0 : 0.5;
    const sim::World world = sim::GenerateProceduralWorld(world_options);
    const fs::path dir = tmp / std::to_string(side);
    fs::create_directories(dir);
    sim::WriteWorldRasters(world, dir.string(), "map.tif");
    sim::SimulationOptions drive_options;
    drive_options.frames = a.frames;
    drive_options.seed = a.seed;
    drive_options.progress = false;
    const auto drives = sim::Simulator(drive_options).Run(world, dir.string());
    if (drives.empty()) Fail("--track: the procedural world of ", side, " px has no drivable route");
    for (const bool unknown : {false, true}) {
      if (unknown && !a.heading_unknown) continue;
      BenchRow row = TrackOnce(localizer, drives.front().dir, (dir / "map.tif").string(), a.frames, unknown, a.progress);
      row.place = "procedural suburb";
      rows.push_back(row);
    }
    fs::remove_all(dir);
  }
  fs::remove_all(tmp);
  if (!a.drive.empty()) {
    BenchRow row = TrackOnce(localizer, a.drive, a.map, a.frames, false, a.progress);
    row.place = a.drive;
    rows.push_back(row);
  }
  json out = json::array();
  for (const BenchRow& r : rows) {
    out.push_back({{"place", r.place}, {"map_px", r.map_px}, {"heading", r.heading}, {"cold_start_s", r.cold_s},
                   {"converged_frames", r.converged_frames}, {"converged_s_per_frame", r.converged_s},
                   {"median_error_m", r.median_error_m}});
    if (!a.json)
      std::printf("%-18s map %5d px  %-16s  cold start %7.2f s  converged %.3f s/frame (median of %zu)  median error "
                  "%.2f m (frames 5+)\n",
                  r.place.c_str(), r.map_px, r.heading.c_str(), r.cold_s, r.converged_s, r.converged_frames,
                  r.median_error_m);
  }
  if (a.json)
    std::printf("%s\n", json({{"cpu", ThisCpu().Describe()}, {"threads", a.threads}, {"test_time_turns", a.test_time_turns}, {"frames", a.frames}, {"track", out}})
                            .dump()
                            .c_str());
}

}  // namespace ecml::app
