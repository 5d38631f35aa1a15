#pragma once
/// `ecml track`: a KITTI raw drive tracked on a map with the particle filter, frame by frame.
///   tracker = DriveTracker(localizer, map, options)   the map on the models' grid
///   frame = tracker.Step(kitti_frame)                   predict by odometry, weigh by the scan
/// The motion comes from each OXTS record's forward and left velocity and yaw rate, never from
/// its latitude and longitude (those give only the truth, for error_m).
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ecml/core/image.h"
#include "ecml/io/kitti_drive.h"
#include "ecml/localize/localizer.h"
#include "ecml/search/placed_pose.h"
#include "ecml/track/particle_filter.h"

namespace ecml::track {

struct DriveTrackerOptions {
  TrackerOptions filter;
  /// Also localize every frame on its own (the one-shot search over the whole map at the
  /// compass heading of the start, turned by the odometry), for its error beside the track's.
  bool one_shot = false;
  double heading_tolerance_deg = 10.0;  ///< the one-shot's headings: the dead-reckoned heading +- this
  /// The global searches that seed the belief (the cold start, a lost belief's) use the first
  /// this many of the models' pooled views (0: all); -1: as many as `global_budget` allows, at
  /// least one (a coarse search of a large map: the frames after weigh the seeded modes with
  /// every view).
  int global_views = -1;
  /// Poses times views a global search may score with global_views -1: 16 M, a 768-px map at
  /// 21 headings with one view, a 351-m map with all four views of the default pair.
  double global_budget = 16e6;
  /// The supports of a converged belief are scored at every this-many-th heading, the headings
  /// between linearly interpolated (EnsemblePoseEnergy::ScoreGrid): 1 scores every heading.
  int support_heading_step = 2;
  /// ... and its supports' headings span this weighted quantile of the particles' distance from
  /// each mode's heading (TrackerOptions::support_heading_quantile before; 1: all of them).
  double converged_support_heading_quantile = 1.0;
};

/// One frame of the drive, as tracked.
struct TrackedFrame {
  std::size_t index = 0;  ///< in the drive
  std::string scan;
  std::int64_t timestamp_ns = 0;
  Belief belief;
  search::PlacedPose estimate;              ///< the belief's main mode (valid when belief.initialized)
  std::string skipped;                      ///< why the scan did not weigh the belief (empty: it did)
  std::optional<PixelXY> truth_px;          ///< from the OXTS position, when the map is georeferenced
  std::optional<double> truth_heading_deg;  ///< the OXTS yaw
  std::optional<double> error_m, heading_error_deg;
  std::optional<double> one_shot_error_m;   ///< DriveTrackerOptions::one_shot
  bool reliable = false;
  std::vector<std::string> reasons;  ///< why not reliable
  double seconds = 0;
};

class DriveTracker {
 public:
  /// Tracks on `map` (kept alive by the caller) with `localizer`'s models, which must be dense.
  DriveTracker(localize::Localizer& localizer, const geo::SatelliteMap& map, const DriveTrackerOptions& options);
  /// Predicts from the previous frame's odometry to `frame`'s and weighs by its scan; a scan that
  /// cannot be read is skipped with a warning (the frame is dead-reckoned).
  TrackedFrame Step(const io::KittiFrame& frame);
  /// The same for a scan in memory (null: none this frame, `unreadable` saying why, if known) and
  /// the motion since the previous frame (none at the first); `name` names the frame in warnings.
  /// No truth: the frame's error fields stay empty.
  TrackedFrame Step(const PointCloud* cloud, const std::optional<Odometry>& odometry,
                    const std::string& unreadable = "", const std::string& name = "(in memory)");

 private:
  localize::Localizer& localizer_;
  const geo::SatelliteMap& map_;
  DriveTrackerOptions options_;
  ParticleFilter filter_;
  std::optional<io::KittiFrame> previous_;
  double dead_reckoned_heading_deg_ = 0;  // the one-shot's compass: the start's prior, turned by odometry
  bool converged_ = false;  // the last frame's belief: its supports may skip headings
};

/// The frame's JSON line: the estimate with the fields of `ecml localize --json` (x_px, y_px,
/// easting, northing, lat, lon, heading_deg, crs, confidence, covariance_m2, heading_std_deg,
/// hypotheses, reliable, reasons, error_m, seconds) and the belief (`belief`).
nlohmann::json FrameJson(const TrackedFrame& frame, const geo::SatelliteMap& map);

/// The errors of a tracked drive with a truth, over the frames from `from_frame` on (the first
/// frames converge): the track's and, where DriveTrackerOptions::one_shot gave them, the
/// one-shot's on the same frames, in pixels of the working grid and metres, and how `reliable`
/// sorted the wrong (> 10 px) from the good frames.
nlohmann::json TrackSummary(const std::vector<TrackedFrame>& frames, double mpp, std::size_t from_frame = 10);

/// The track as GeoJSON (WGS84 longitude, latitude): a LineString of the estimates of the frames
/// with a belief, one of the truth when known, and a Point per frame with its error. Throws
/// ecml::Error when the map is not georeferenced.
nlohmann::json TrackGeoJson(const std::vector<TrackedFrame>& frames, const geo::SatelliteMap& map);

/// The map with the track (red; converged frames solid, the others dim) and the truth (green).
Image TrackFigure(const std::vector<TrackedFrame>& frames, const geo::SatelliteMap& map);

}  // namespace ecml::track
