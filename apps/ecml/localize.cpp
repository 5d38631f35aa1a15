/// `ecml localize`: where is the vehicle on the satellite map, and how sure is ecml.
/// The command only: its flags bind to localize::LocalizerOptions, the frames come from --scan,
/// a --batch manifest or a --drive, and localize::Localizer (localize/localizer.h) answers each;
/// batch modes load the models once and write one JSON line per frame.
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "localize_args.h"
#include "map_figures.h"
#include "search_bars.h"
#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/progress.h"
#include "ecml/io/image_io.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/io/manifest.h"
#include "ecml/io/oxts.h"
#include "ecml/localize/localizer.h"

namespace ecml::app {
namespace {
using nlohmann::json;

// The default is dense (localize::kDefaultModel pooled with kDefaultPartner): on the held-out
// protocol it localizes unseen places, and the shipped ECML-CT's refinement made the cascade worse
// there (the model notes in CHANGELOG.md). A CCT given with --model refines, in the cascade, the proposals of the
// shipped pair at its views (localize::ResolvePool, as the dense search alone pools them); pooled
// with their energy (--proposal-pool-weight 1) it is even with the pair alone on the held-out
// protocol (the model notes in CHANGELOG.md).

/// The exit status of --require-reliable when a fix is unreliable (an answer, not an error: 0 otherwise).
constexpr int kUnreliableExit = 3;


/// One scan to localize, and the fields echoed into its JSON line.
struct Frame {
  localize::LocalizeQuery query;
  json extra = json::object();
};

void CheckHeading(double deg, const std::string& what) {
  if (!std::isfinite(deg) || std::abs(deg) > 360.0) Fail(what, " must be within ±360 degrees, got ", deg);
}

/// The frames of a --batch manifest (io/manifest.h).
std::vector<Frame> ManifestFrames(const std::string& path) {
  std::vector<Frame> frames;
  for (const io::ManifestEntry& e : io::ReadManifest(path)) {
    Frame f;
    f.query.map = e.map;
    f.query.scan = e.scan;
    f.query.heading_deg = e.heading_deg;
    f.extra["line"] = e.line;
    frames.push_back(std::move(f));
  }
  return frames;
}

std::vector<Frame> DriveFrames(const LocalizeArgs& a) {
  const io::KittiDrive drive = io::ReadKittiDrive(a.drive);
  if (drive.frames.empty()) Fail("drive ", a.drive, ": no frames");
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> noise(-a.heading_noise_deg, a.heading_noise_deg);
  std::vector<Frame> frames;
  for (std::size_t i = 0; i < drive.frames.size(); ++i) {
    if (a.max_frames > 0 && frames.size() >= static_cast<std::size_t>(a.max_frames)) break;
    const io::KittiFrame& k = drive.frames[i];
    Frame f;
    f.query.map = a.map;
    f.query.scan = k.scan_path;
    const double yaw_deg = RadToDeg(k.oxts.yaw);
    f.query.heading_deg = yaw_deg + (a.heading_noise_deg > 0 ? noise(rng) : 0.0);
    f.query.truth_lat_lon = LatLon{k.oxts.lat, k.oxts.lon};
    f.extra["frame"] = i;
    f.extra["truth_heading_deg"] = yaw_deg;
    frames.push_back(std::move(f));
  }
  return frames;
}

/// What CLI11's validators (Setup) cannot say: which inputs each mode needs, and the search
/// library's own option checks.
void CheckArgs(const LocalizeArgs& a) {
  const bool many = !a.batch.empty() || !a.drive.empty();
  if (a.batch.empty() && a.map.empty()) Fail("--map is required (except with --batch)");
  if (!many && a.scan.empty()) Fail("--scan is required (or use --batch / --drive)");
  localize::ValidateLocalizerOptions(a.localizer);
}

/// Localizes every frame, one JSON line each; returns how many fixes were unreliable.
std::size_t RunMany(localize::Localizer& localizer, const std::vector<Frame>& frames, bool progress,
                    const CLI::App* command) {
  ProgressBar bar("localize", frames.size(), "frames", progress);
  std::size_t failed = 0, unreliable = 0;
  for (const Frame& f : frames) {
    json j;
    try {
      j = localize::ToJson(localizer.Run(f.query).report);
    } catch (const Error& e) {
      j = json::object();
      j["error"] = UserMessage(command, e.what());
      ++failed;
    }
    json line = {{"map", f.query.map}, {"scan", f.query.scan}};
    line.update(f.extra);
    if (f.query.heading_deg) line["heading_prior_deg"] = *f.query.heading_deg;
    line.update(j);
    if (j.contains("reliable") && !j["reliable"].get<bool>()) ++unreliable;
    std::printf("%s\n", line.dump().c_str());
    std::fflush(stdout);
    bar.Advance(1, j.contains("error_m") ? "error " + std::to_string(j["error_m"].get<double>()) + " m" : "");
  }
  bar.Finish();
  if (failed > 0) Fail(failed, " of ", frames.size(), " frames failed (see their \"error\" fields)");
  return unreliable;
}

/// Localizes the one scan of --scan, with its images; returns whether the fix is reliable.
bool RunOne(localize::Localizer& localizer, const LocalizeArgs& a, localize::LocalizeQuery query) {
  if (!a.no_progress) query.progress = SearchBars();
  query.heatmap = !a.heatmap.empty();
  query.overlay = !a.overlay.empty();
  const localize::Localization fix = localizer.Run(query);
  // Nothing is written unless the whole fix succeeded; io::WriteImage writes each image atomically.
  const bool truth = query.truth_crs || query.truth_lat_lon;
  if (fix.heatmap) io::WriteImage(a.heatmap, HeatmapFigure(*fix.heatmap, fix.report, localizer.mpp()));
  if (fix.overlay) io::WriteImage(a.overlay, OverlayFigure(*fix.overlay, truth, localizer.mpp()));
  if (a.json)
    std::printf("%s\n", localize::ToJson(fix.report).dump().c_str());
  else
    std::printf("%s", localize::Summary(query.scan, query.map, fix.report).c_str());
  return fix.report.reliability.reliable;
}

void Run(const LocalizeArgs& a) {
  CheckArgs(a);
  std::vector<Frame> frames;
  if (!a.batch.empty()) {
    frames = ManifestFrames(a.batch);
  } else if (!a.drive.empty()) {
    frames = DriveFrames(a);
  } else {
    Frame f;
    f.query.map = a.map;
    f.query.scan = a.scan;
    f.query.heading_deg = a.heading_deg;
    if (a.heading_deg && *a.heading_deg != 0 && std::abs(*a.heading_deg) <= 2 * kPi &&
        *a.heading_deg != std::round(*a.heading_deg))
      log::Warn("--heading ", *a.heading_deg, " is read in degrees; if it is radians (an OXTS yaw), give --heading ",
                RadToDeg(*a.heading_deg), ", or --oxts FILE");
    if (!a.oxts.empty()) {
      f.query.heading_deg = RadToDeg(io::ReadOxts(a.oxts).yaw);  // the position is ignored: no GPS
      CheckHeading(*f.query.heading_deg, "--oxts " + a.oxts + ": yaw");
    }
    if (!a.truth.empty()) f.query.truth_crs = EastNorth{a.truth[0], a.truth[1]};
    if (!a.truth_latlon.empty()) f.query.truth_lat_lon = LatLon{a.truth_latlon[0], a.truth_latlon[1]};
    if (!a.truth_oxts.empty()) {
      const io::OxtsRecord r = io::ReadOxts(a.truth_oxts);
      f.query.truth_lat_lon = LatLon{r.lat, r.lon};
    }
    frames.push_back(f);
  }
  localize::LocalizerOptions options = a.localizer;
  options.progress = !a.no_progress;
  localize::Localizer localizer(options);
  std::size_t unreliable = 0;
  if (frames.size() > 1 || !a.batch.empty() || !a.drive.empty())
    unreliable = RunMany(localizer, frames, !a.no_progress, a.command);
  else
    unreliable = RunOne(localizer, a, frames[0].query) ? 0 : 1;
  std::fflush(stdout);
  if (a.require_reliable && unreliable > 0) throw ExitStatus{kUnreliableExit};
}

void Setup(CLI::App& root) {
  auto a = std::make_shared<LocalizeArgs>();
  CLI::App* cmd = root.add_subcommand(
      "localize",
      "Find the vehicle's pose on a satellite map from one lidar scan (no GPS), with a posterior.\n\n"
      "Examples:\n"
      "  ecml localize --map my_area.tif --scan scan.bin --heading 87 --json\n"
      "  ecml localize --batch frames.csv > fixes.jsonl      (map,scan,heading_deg per line)\n\n"
      "The options most runs need come first; the groups after them tune the models and the search.");
  AddLocalizeFlags(cmd, a.get());
  cmd->callback([a] { Run(*a); });
}

}  // namespace

ECML_COMMAND(Setup);

}  // namespace ecml::app
