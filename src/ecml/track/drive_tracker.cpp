#include "ecml/track/drive_tracker.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "ecml/core/error.h"
#include "ecml/core/log.h"
#include "ecml/core/pose.h"
#include "ecml/io/point_cloud_reader.h"
#include "ecml/localize/ensemble.h"
#include "ecml/localize/report.h"

namespace ecml::track {

using nlohmann::json;

DriveTracker::DriveTracker(localize::Localizer& localizer, const geo::SatelliteMap& map,
                           const DriveTrackerOptions& options)
    : localizer_(localizer),
      map_(map),
      options_(options),
      filter_(options.filter, map.width(), map.height(), localizer.tile_px(), map.mpp()) {
  localizer.CheckDense();
  if (!(options.converged_support_heading_quantile > 0 && options.converged_support_heading_quantile <= 1))
    Fail("`converged_support_heading_quantile` must be within (0, 1], got ", options.converged_support_heading_quantile);
  if (options.support_heading_step < 1 || options.support_heading_step > 10)
    Fail("`support_heading_step` must be within 1..10 degrees, got ", options.support_heading_step);
  dead_reckoned_heading_deg_ = options.filter.initial_headings.prior_deg.value_or(0.0);
}

TrackedFrame DriveTracker::Step(const io::KittiFrame& k) {
  const auto start = std::chrono::steady_clock::now();
  std::optional<Odometry> odometry;
  if (previous_) {
    const double dt = 1e-9 * static_cast<double>(k.timestamp_ns - previous_->timestamp_ns);
    const io::OxtsRecord& a = previous_->oxts;
    odometry = OdometryFromVelocities(a.vf, a.vl, a.wz, k.oxts.vf, k.oxts.vl, k.oxts.wz, dt);
  }
  previous_ = k;
  std::optional<PointCloud> cloud;
  std::string unreadable;
  try {
    cloud = io::ReadPointCloud(k.scan_path);
  } catch (const Error& e) {
    unreadable = e.what();
  }
  TrackedFrame f = Step(cloud ? &*cloud : nullptr, odometry, unreadable, k.scan_path);
  f.scan = k.scan_path;
  f.timestamp_ns = k.timestamp_ns;
  if (map_.georeferenced()) {
    f.truth_px = map_.LatLonToPixel({k.oxts.lat, k.oxts.lon});
    f.truth_heading_deg = RadToDeg(k.oxts.yaw);
    if (f.belief.initialized) {
      f.error_m = search::PositionErrorM(map_, {f.belief.x_px, f.belief.y_px}, map_.PixelToCrs(*f.truth_px));
      f.heading_error_deg = std::abs(WrapDeg(f.belief.heading_deg - *f.truth_heading_deg));
    }
  }
  if (options_.one_shot && cloud) {
    try {
      const search::SearchResult r = localizer_.Search(
          *cloud, map_, search::HeadingRange{dead_reckoned_heading_deg_, options_.heading_tolerance_deg});
      if (f.truth_px)
        f.one_shot_error_m = search::PositionErrorM(map_, {double(r.best.x_px), double(r.best.y_px)},
                                                    map_.PixelToCrs(*f.truth_px));
    } catch (const Error&) {
      // the one-shot is only a comparison; its failure is the scan's, reported above
    }
  }
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return f;
}

TrackedFrame DriveTracker::Step(const PointCloud* cloud, const std::optional<Odometry>& odometry,
                                const std::string& unreadable, const std::string& name) {
  const auto start = std::chrono::steady_clock::now();
  TrackedFrame f;
  f.skipped = unreadable;
  if (odometry) dead_reckoned_heading_deg_ += odometry->turn_deg;
  ParticleFilter::ScoreFn score;
  ParticleFilter::GlobalSearchFn global;
  std::unique_ptr<localize::EnsemblePoseEnergy> energy;  // the frame's: its templates serve every support
  if (cloud) {
    score = [&](const search::PoseGrid& grid) {
      if (!energy) energy = localizer_.Energy(*cloud, map_);
      return energy->ScoreGrid(grid, {}, converged_ ? options_.support_heading_step : 1);
    };
    global = [&](const search::HeadingRange& headings) {
      int views = options_.global_views;
      if (views < 0) {
        const search::PoseGrid grid(map_.width(), map_.height(), localizer_.tile_px(), headings);
        views = std::clamp(static_cast<int>(options_.global_budget / static_cast<double>(grid.size())), 1,
                           localizer_.views());
      }
      return localizer_.Search(*cloud, map_, headings, views);
    };
  }
  filter_.set_support_heading_quantile(converged_ ? options_.converged_support_heading_quantile
                                                 : options_.filter.support_heading_quantile);
  try {
    f.belief = filter_.Step(odometry, score, global);
  } catch (const Error& e) {
    // A scan the models cannot use (no point above the height threshold, say): motion only.
    f.skipped = e.what();
    f.belief = filter_.Step(std::nullopt, {}, {});
  }
  converged_ = f.belief.converged;
  if (!f.skipped.empty()) log::Warn("track: frame ", name, " skipped: ", f.skipped);
  if (f.belief.initialized)
    f.estimate = search::PlacePose(map_, f.belief.x_px, f.belief.y_px, f.belief.heading_deg);
  // Reliable: the belief has one tight mode, and this frame's scan agreed with it.
  const Belief& b = f.belief;
  if (!b.initialized) f.reasons.push_back("no-belief");
  if (!b.measured) f.reasons.push_back("no-scan");
  if (b.initialized && !b.converged) f.reasons.push_back(b.modes.size() > 1 ? "multi-modal" : "not-converged");
  if (b.reseeded || b.lost) f.reasons.push_back("lost");
  f.reliable = f.reasons.empty();
  f.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return f;
}

json FrameJson(const TrackedFrame& f, const geo::SatelliteMap& map) {
  json j = json::object();
  j["frame"] = f.index;
  j["scan"] = f.scan;
  const Belief& b = f.belief;
  if (b.initialized) {
    j.update(localize::PoseJson(f.estimate));
    if (map.georeferenced()) j["crs"] = map.crs_name();
    j["confidence"] = b.modes.front().probability;
    j["covariance_m2"] = {{b.covariance_m2[0], b.covariance_m2[1]}, {b.covariance_m2[2], b.covariance_m2[3]}};
    j["heading_std_deg"] = b.heading_std_deg;
    j["hypotheses"] = json::array();
    for (const BeliefMode& m : b.modes) {
      if (j["hypotheses"].size() >= 5) break;
      json h = localize::PoseJson(search::PlacePose(map, m.x_px, m.y_px, m.heading_deg));
      h["probability"] = m.probability;
      j["hypotheses"].push_back(h);
    }
  }
  j["reliable"] = f.reliable;
  j["reasons"] = f.reasons;
  if (f.error_m) j["error_m"] = *f.error_m;
  if (f.heading_error_deg) j["heading_error_deg"] = *f.heading_error_deg;
  if (f.one_shot_error_m) j["one_shot_error_m"] = *f.one_shot_error_m;
  if (f.truth_heading_deg) j["truth_heading_deg"] = *f.truth_heading_deg;
  if (!f.skipped.empty()) j["skipped"] = f.skipped;
  j["seconds"] = f.seconds;
  json belief = {{"initialized", b.initialized},
                 {"converged", b.converged},
                 {"modes", b.modes.size()},
                 {"measured", b.measured},
                 {"global_search", b.global_search},
                 {"reseeded", b.reseeded},
                 {"lost", b.lost},
                 {"global_confidence", b.global_confidence},
                 {"agreement", b.agreement},
                 {"agreement_fast", b.agreement_fast},
                 {"agreement_slow", b.agreement_slow},
                 {"effective_particles", b.effective_particles},
                 {"poses_scored", b.poses_scored}};
  if (b.initialized) {
    belief["mean"] = localize::PoseJson(f.estimate);
    belief["main_mode_std_m"] = b.modes.front().std_m;
  }
  j["belief"] = belief;
  return j;
}

namespace {

json ErrorStats(std::vector<double> px) {
  if (px.empty()) return nullptr;
  std::sort(px.begin(), px.end());
  double sum = 0;
  std::size_t within5 = 0, within10 = 0;
  for (double e : px) sum += e, within5 += e <= 5.0, within10 += e <= 10.0;
  const double n = static_cast<double>(px.size());
  return {{"frames", px.size()}, {"mean_px", sum / n}, {"median_px", px[px.size() / 2]},
          {"within_5px", within5 / n}, {"within_10px", within10 / n}};
}

}  // namespace

json TrackSummary(const std::vector<TrackedFrame>& frames, double mpp, std::size_t from_frame) {
  std::vector<double> tracked, one_shot, tracked_paired;
  std::size_t wrong = 0, wrong_flagged = 0, good = 0, good_flagged = 0, converged = 0, counted = 0;
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const TrackedFrame& f = frames[k];
    if (k < from_frame || !f.error_m) continue;
    ++counted;
    converged += f.belief.converged;
    const double e = *f.error_m / mpp;
    tracked.push_back(e);
    if (e > 10.0) {
      ++wrong, wrong_flagged += !f.reliable;
    } else {
      ++good, good_flagged += !f.reliable;
    }
    if (f.one_shot_error_m) {
      one_shot.push_back(*f.one_shot_error_m / mpp);
      tracked_paired.push_back(e);
    }
  }
  json j = {{"from_frame", from_frame}, {"frames", counted}, {"tracked", ErrorStats(tracked)},
            {"converged_share", counted ? double(converged) / counted : 0.0},
            {"wrong_frames", wrong}, {"wrong_flagged", wrong_flagged}, {"good_frames", good}, {"good_flagged", good_flagged}};
  if (!one_shot.empty()) {
    j["one_shot"] = ErrorStats(one_shot);
    j["tracked_on_one_shot_frames"] = ErrorStats(tracked_paired);
  }
  return j;
}

json TrackGeoJson(const std::vector<TrackedFrame>& frames, const geo::SatelliteMap& map) {
  if (!map.georeferenced()) Fail("track: a GeoJSON track needs a georeferenced map");
  json features = json::array();
  json line = json::array(), truth = json::array();
  for (const TrackedFrame& f : frames) {
    if (f.belief.initialized) {
      const LatLon ll = map.PixelToLatLon({f.belief.x_px, f.belief.y_px});
      line.push_back({ll.lon, ll.lat});
      json props = {{"frame", f.index}, {"converged", f.belief.converged}, {"reliable", f.reliable},
                    {"heading_deg", f.estimate.heading_deg}};
      if (f.error_m) props["error_m"] = *f.error_m;
      features.push_back({{"type", "Feature"},
                          {"geometry", {{"type", "Point"}, {"coordinates", {ll.lon, ll.lat}}}},
                          {"properties", props}});
    }
    if (f.truth_px) {
      const LatLon ll = map.PixelToLatLon(*f.truth_px);
      truth.push_back({ll.lon, ll.lat});
    }
  }
  if (line.size() >= 2)
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "LineString"}, {"coordinates", line}}},
                        {"properties", {{"name", "track"}}}});
  if (truth.size() >= 2)
    features.push_back({{"type", "Feature"},
                        {"geometry", {{"type", "LineString"}, {"coordinates", truth}}},
                        {"properties", {{"name", "truth"}}}});
  return {{"type", "FeatureCollection"}, {"features", features}};
}

namespace {

void Dot(Image& img, double x, double y, float r, float g, float b, int radius) {
  const int cx = static_cast<int>(std::lround(x)), cy = static_cast<int>(std::lround(y));
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const int px = cx + dx, py = cy + dy;
      if (px < 0 || py < 0 || px >= img.width || py >= img.height || dx * dx + dy * dy > radius * radius) continue;
      img.at(0, py, px) = r, img.at(1, py, px) = g, img.at(2, py, px) = b;
    }
}

void Line(Image& img, PixelXY a, PixelXY b, float r, float g, float bl) {
  const int steps = std::max(1, static_cast<int>(std::ceil(std::hypot(b.x - a.x, b.y - a.y) * 2)));
  for (int s = 0; s <= steps; ++s) {
    const double t = static_cast<double>(s) / steps;
    Dot(img, a.x + t * (b.x - a.x), a.y + t * (b.y - a.y), r, g, bl, 0);
  }
}

}  // namespace

Image TrackFigure(const std::vector<TrackedFrame>& frames, const geo::SatelliteMap& map) {
  Image img = map.rgb();
  for (float& v : img.data) v *= 0.7f;  // dim the map so the lines stand out
  std::optional<PixelXY> last_truth, last;
  for (const TrackedFrame& f : frames) {
    if (f.truth_px) {
      if (last_truth) Line(img, *last_truth, *f.truth_px, 0.1f, 1.0f, 0.1f);
      last_truth = f.truth_px;
    }
  }
  for (const TrackedFrame& f : frames) {
    if (!f.belief.initialized) continue;
    const PixelXY p{f.belief.x_px, f.belief.y_px};
    const float strength = f.belief.converged ? 1.0f : 0.5f;
    if (last) Line(img, *last, p, strength, 0.15f, 0.15f);
    Dot(img, p.x, p.y, strength, 0.15f, 0.15f, f.belief.converged ? 1 : 0);
    if (f.belief.reseeded) Dot(img, p.x, p.y, 1.0f, 1.0f, 0.2f, 3);
    last = p;
  }
  return img;
}

}  // namespace ecml::track
