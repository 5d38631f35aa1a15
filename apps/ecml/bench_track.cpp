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
#include "ecml/geo/geotiff_writer.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/localize/localizer.h"
#include "ecml/track/drive_tracker.h"

namespace ecml::app {
namespace {
namespace fs = std::filesystem;
using nlohmann::json;

/// Index `i` of a mirror-tiled axis of length n (..., n-1, n-1, ..., 0, 0, ..., n-1, ...).
int Mirror(int i, int n) {
  const int period = 2 * n, k = i % period;
  return k < n ? k : period - 1 - k;
}

/// `base` on an s x s grid: its own pixels at the top-left, mirrored copies beyond.
Image Tiled(const Image& base, int s) {
  Image out(3, s, s);
  for (int c = 0; c < 3; ++c)
    for (int y = 0; y < s; ++y)
      for (int x = 0; x < s; ++x) out.at(c, y, x) = base.at(c, Mirror(y, base.height), Mirror(x, base.width));
  return out;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

void RunTrackBench(const TrackBenchArgs& a) {
  if (a.drive.empty() || a.map.empty()) Fail("--track needs --drive and --map");
  if (a.frames < 6) Fail("--track-frames must be >= 6, got ", a.frames);
  const io::KittiDrive drive = io::ReadKittiDrive(a.drive);
  localize::LocalizerOptions lo;
  lo.threads = a.threads;
  lo.progress = false;
  localize::Localizer localizer(lo);
  const geo::SatelliteMap base = localizer.Map(a.map);
  if (!base.georeferenced()) Fail("--track: map ", a.map, " has no georeference (the bench needs the drive's truth)");
  const fs::path tmp = fs::temp_directory_path() / ("ecml-bench-track-" + std::to_string(::getpid()));
  fs::create_directories(tmp);
  json rows = json::array();
  for (const int side : a.map_px) {
    if (side < 128) Fail("--track-map-px: ", side, " is below 128");
    const std::string path = (tmp / ("map-" + std::to_string(side) + ".tif")).string();
    geo::WriteGeoTiff(path, Tiled(base.rgb(), side), base.transform(), base.crs_wkt(), geo::GeoTiffType::kByte);
    for (const bool unknown : {false, true}) {
      if (unknown && !a.heading_unknown) continue;
      const geo::SatelliteMap& map = localizer.Map(path);
      track::DriveTrackerOptions options;
      options.filter.initial_headings.tolerance_deg = 10.0;
      if (!unknown) options.filter.initial_headings.prior_deg = RadToDeg(drive.frames.front().oxts.yaw);
      track::DriveTracker tracker(localizer, map, options);
      double cold = 0;
      std::vector<double> converged, errors;
      const int n = std::min<int>(a.frames, static_cast<int>(drive.frames.size()));
      for (int i = 0; i < n; ++i) {
        const track::TrackedFrame f = tracker.Step(drive.frames[i]);
        if (i == 0) cold = f.seconds;
        if (i >= 5 && f.belief.converged && !f.belief.global_search) converged.push_back(f.seconds);
        if (i >= 5 && f.error_m) errors.push_back(*f.error_m);
        if (a.progress) std::fprintf(stderr, "\rtrack bench: %d px%s, frame %d/%d", side, unknown ? " (heading unknown)" : "", i + 1, n);
      }
      if (a.progress) std::fprintf(stderr, "\n");
      json row = {{"map_px", side},
                  {"heading", unknown ? "unknown" : "compass +-10 deg"},
                  {"cold_start_s", cold},
                  {"converged_frames", converged.size()},
                  {"converged_s_per_frame", Median(converged)},
                  {"median_error_m", Median(errors)}};
      rows.push_back(row);
      if (!a.json)
        std::printf("map %5d px  %-16s  cold start %7.2f s  converged %.3f s/frame (median of %zu)  median error %.2f m\n",
                    side, unknown ? "heading unknown" : "compass +-10 deg", cold, Median(converged), converged.size(),
                    Median(errors));
    }
    fs::remove(path);
  }
  fs::remove_all(tmp);
  if (a.json) {
    const CpuInfo& cpu = ThisCpu();
    std::printf("%s\n", json({{"cpu", cpu.Describe()}, {"threads", a.threads}, {"frames", a.frames}, {"track", rows}}).dump().c_str());
  }
}

}  // namespace ecml::app
