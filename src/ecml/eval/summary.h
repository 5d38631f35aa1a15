#pragma once
/// One method's numbers over the waypoints (Table I and the report's figures): errors with mean,
/// median and standard deviation, shares within 3 / 5 / 10 px, the random baseline of the same
/// maps, confidence and its calibration (reliability bins), time per query, tile similarity.
#include <string>
#include <vector>

namespace ecml::eval {

/// One waypoint's outcome for one method.
struct WaypointResult {
  int index = 0;
  std::string scan;
  double x_px = 0, y_px = 0, heading_deg = 0;             ///< the estimate on the cropped map
  double truth_x_px = 0, truth_y_px = 0, truth_deg = 0;   ///< the truth
  double prior_deg = 0;                                   ///< the compass prior given
  double error_px = 0, error_x_px = 0, error_y_px = 0, error_deg = 0;
  double random_error_px = 0;  ///< mean error of a uniformly random position on the same map
  double confidence = 0;
  double seconds = 0;          ///< BEVs, scores and search (the scan read excluded)
  long long pairs = 0;         ///< poses scored
  double ssim = -1, psnr_db = -1;  ///< predicted tile vs true tile; -1 when the method has none
  bool skipped = false;        ///< the scan could not be localized (no BEV point)
  std::string skip_reason;
  /// search::AssessReliability of the fix; `assessed` false in runs written before it.
  bool assessed = false, reliable = true;
  std::vector<std::string> reasons;
  double rival_ratio = 0, map_texture = 0;
  int bev_pixels = 0;
};

struct Stats {
  double mean = 0, median = 0, std = 0;  ///< std: population standard deviation
};
Stats ComputeStats(const std::vector<double>& values);

/// Fixes with confidence in [lo, hi): how many, their mean confidence, the share within 10 px.
struct ReliabilityBin {
  double lo = 0, hi = 0;
  int count = 0;
  double mean_confidence = 0, within_10_px = 0;
};

inline constexpr double kConfidentAt = 0.5;  ///< a fix "is confident" from this confidence on

struct MethodSummary {
  int waypoints = 0;  ///< localized (skipped ones excluded)
  int skipped = 0;
  Stats error_px, error_x_px, error_y_px, error_deg;
  double within_3_px = 0, within_5_px = 0, within_10_px = 0;
  double random_error_px = 0;
  double mean_confidence = 0;
  int confident_count = 0;
  double confident_within_10_px = -1;  ///< -1: no confident fix
  double median_seconds = 0, mean_seconds = 0;
  double mean_pairs = 0;
  double ssim = -1, psnr_db = -1;      ///< means; -1 when no waypoint has them
  std::vector<ReliabilityBin> reliability;  ///< `bins` equal bins over [0, 1]
  /// Lost detection over the assessed waypoints: how many fixes are wrong (> 10 px) and the share
  /// of them flagged unreliable; how many are good (<= 10 px) and the share of them flagged.
  int assessed = 0, wrong = 0, good = 0;
  double wrong_flagged = -1, good_flagged = -1;  ///< -1: none of that kind
};

MethodSummary Summarize(const std::vector<WaypointResult>& results, int bins = 10);

}  // namespace ecml::eval
