#pragma once
/// Calibrating the lost detection (search/reliability.h) on recorded fixes: every waypoint result
/// keeps the evidence `ecml localize` judges a fix by (confidence, rival ratio, BEV pixels, map
/// texture, heading offset), so any thresholds can be replayed on it without searching again.
/// Thresholds are chosen on one set of fixes (validation folds) and measured on another (test
/// folds), as the protocol's roles say.
#include <vector>

#include "ecml/eval/summary.h"
#include "ecml/search/reliability.h"

namespace ecml::eval {

/// A fix is wrong when it is more than this far from the truth, pixels (the report's column).
inline constexpr double kWrongFixPx = 10.0;

/// What `thresholds` flag among `results` (assessed, localized ones): wrong fixes and good ones.
struct FlagShares {
  int wrong = 0, good = 0;
  double wrong_flagged = -1, good_flagged = -1;  ///< -1: none of that kind
};

/// The recorded evidence of a result; `heading_tolerance_deg` is the protocol's searched half range.
search::ReliabilityEvidence RecordedEvidence(const WaypointResult& r, double heading_tolerance_deg);

FlagShares ReplayReliability(const std::vector<WaypointResult>& results, const search::ReliabilityThresholds& thresholds,
                             double heading_tolerance_deg);

/// The thresholds (a grid of min_confidence, max_rival_ratio and min_bev_pixels; `base`'s other
/// fields kept) that flag the most wrong fixes of `results` while flagging at most
/// `max_good_flagged` of the good ones; ties: fewer good ones flagged, then the less strict.
search::ReliabilityThresholds CalibrateReliability(const std::vector<WaypointResult>& results, double heading_tolerance_deg,
                                                   const search::ReliabilityThresholds& base, double max_good_flagged = 0.3);

}  // namespace ecml::eval
