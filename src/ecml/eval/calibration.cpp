#include "ecml/eval/calibration.h"

#include <cmath>

namespace ecml::eval {

search::ReliabilityEvidence RecordedEvidence(const WaypointResult& r, double heading_tolerance_deg) {
  search::ReliabilityEvidence e;
  e.confidence = r.confidence;
  e.rival_ratio = r.rival_ratio;
  e.bev_pixels = r.bev_pixels;
  e.map_texture = r.map_texture;
  e.heading_offset_deg = std::remainder(r.heading_deg - r.prior_deg, 360.0);
  e.heading_tolerance_deg = heading_tolerance_deg;
  return e;
}

FlagShares ReplayReliability(const std::vector<WaypointResult>& results, const search::ReliabilityThresholds& t,
                             double heading_tolerance_deg) {
  FlagShares s;
  int wrong_flagged = 0, good_flagged = 0;
  for (const WaypointResult& r : results) {
    if (r.skipped || !r.assessed) continue;
    const bool flagged = !search::AssessReliability(RecordedEvidence(r, heading_tolerance_deg), t).reliable;
    if (r.error_px > kWrongFixPx) {
      ++s.wrong;
      wrong_flagged += flagged;
    } else {
      ++s.good;
      good_flagged += flagged;
    }
  }
  if (s.wrong > 0) s.wrong_flagged = static_cast<double>(wrong_flagged) / s.wrong;
  if (s.good > 0) s.good_flagged = static_cast<double>(good_flagged) / s.good;
  return s;
}

search::ReliabilityThresholds CalibrateReliability(const std::vector<WaypointResult>& results, double heading_tolerance_deg,
                                                   const search::ReliabilityThresholds& base, double max_good_flagged) {
  search::ReliabilityThresholds best = base;
  FlagShares best_shares;
  bool found = false;
  auto better = [&](const FlagShares& s) {
    if (s.good_flagged > max_good_flagged) return false;
    if (!found) return true;
    if (s.wrong_flagged != best_shares.wrong_flagged) return s.wrong_flagged > best_shares.wrong_flagged;
    return s.good_flagged < best_shares.good_flagged;
  };
  // From the least strict setting up, so that a tie keeps the less strict one.
  for (int pixels : {0, 30, 60, 90, 120, 160, 200})
    for (double ratio = 1.0; ratio >= 0.099; ratio -= 0.1)
      for (double confidence = 0.0; confidence <= 0.951; confidence += 0.05) {
        search::ReliabilityThresholds t = base;
        t.min_confidence = confidence;
        t.max_rival_ratio = ratio;
        t.min_bev_pixels = pixels;
        const FlagShares s = ReplayReliability(results, t, heading_tolerance_deg);
        if (better(s)) best = t, best_shares = s, found = true;
      }
  return best;
}

}  // namespace ecml::eval
